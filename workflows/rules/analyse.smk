# analyse.smk -- one pass of the post-processor over the dumps, then figures from the tables.


# one rule per set of tables (rule `analyse` for the largest): its outputs name every table,
# so that `snakemake results/demo/tables/crowns.parquet` or a user's rule can ask for one
for _suffix, _tables, _runs in table_groups(live=False):

    rule:
        name:
            f"analyse{_suffix}"
        input:
            run="results/{run}/impact/run.json",
        output:
            **table_outputs(_tables),
            # summary.json is written last: the tables of the scene's analyses are beside it
            summary=report(
                "results/{run}/tables/summary.json",
                caption="../report/summary.rst",
                category="Summary",
                subcategory="{run}",
            ),
        log:
            "results/{run}/tables/analyse.log",
        wildcard_constraints:
            run=_runs,
        conda:
            "../envs/postproc.yaml"
        params:
            run_dir=input_dir,
            out=output_dir,
            analyses=analyses_arg,
            crown_width=crown_width,
            settings=analysis_settings,
        shell:
            "postproc analyse {params.run_dir:q} --out {params.out:q} --analyses {params.analyses:q}"
            " --crown-width-rm {params.crown_width:q} --settings {params.settings:q} > {log:q} 2>&1"


rule figures:
    input:
        summary="results/{run}/tables/summary.json",
        crowns="results/{run}/tables/crowns.parquet",
        sample="results/{run}/tables/sample.parquet",
    output:
        **{
            name: report(
                f"results/{{run}}/figures/{name}.png",
                caption="../report/figures.rst",
                category="Figures",
                subcategory="{run}",
            )
            for name in FIGURES
        },
        pdf=[f"results/{{run}}/figures/{name}.pdf" for name in FIGURES],
    log:
        "results/{run}/figures.log",
    conda:
        "../envs/postproc.yaml"
    params:
        tables=input_dir,
        out=output_dir,
    shell:
        "postproc figures {params.tables:q} --out {params.out:q} --every > {log:q} 2>&1"


rule sweep_table:
    input:
        sweep_summaries,
    output:
        table="results/{scene}/sweep/summary.csv",
        units="results/{scene}/sweep/summary.units.json",
    log:
        "results/{scene}/sweep/collect.log",
    conda:
        "../envs/postproc.yaml"
    params:
        runs=sweep_items,
    shell:
        "postproc collect {params.runs:q} --out {output.table:q} > {log:q} 2>&1"


# the reproduction report (scripts/reproduction.py): the paper's statements against one run's
# tables; docs/reproduction.md is this file for the paper scene
rule reproduction:
    input:
        "results/{run}/tables/summary.json",
    output:
        "results/{run}/reproduction.md",
    log:
        "results/{run}/reproduction.log",
    conda:
        "../envs/postproc.yaml"
    params:
        tables=lambda wildcards, input: str(Path(input[0]).parent),
        script=own("scripts/reproduction.py"),
    shell:
        "python {params.script:q} {params.tables:q} --out {output:q} > {log:q} 2>&1"

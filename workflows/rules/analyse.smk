# analyse.smk -- one pass of the post-processor over the dumps, then figures from the tables.


rule analyse:
    input:
        run=rules.impact.output.run,
    output:
        # summary.json is written last: the tables of the scene's analyses are beside it
        summary="results/{run}/tables/summary.json",
    log:
        "results/{run}/tables/analyse.log",
    wildcard_constraints:
        run=FILES_PATTERN,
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
        " --crown-width-rm {params.crown_width:q} --settings {params.settings:q} -q > {log:q} 2>&1"


rule figures:
    input:
        summary=rules.analyse.output.summary,
    output:
        report(
            directory("results/{run}/figures"),
            patterns=["{name}.png"],
            caption="../report/figures.rst",
            category="Figures",
            subcategory="{run}",
        ),
    log:
        "results/{run}/figures.log",
    conda:
        "../envs/postproc.yaml"
    params:
        tables=input_dir,
    shell:
        "postproc figures {params.tables:q} --out {output:q} > {log:q} 2>&1"


rule sweep_table:
    input:
        sweep_summaries,
    output:
        "results/{scene}/sweep/summary.csv",
    log:
        "results/{scene}/sweep/collect.log",
    conda:
        "../envs/postproc.yaml"
    params:
        runs=sweep_items,
    shell:
        "postproc collect {params.runs} --out {output:q} > {log:q} 2>&1"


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
    shell:
        "python scripts/reproduction.py {params.tables:q} --out {output:q} > {log:q} 2>&1"

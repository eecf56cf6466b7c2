# ensemble.smk -- statistics over the realisations of an ensemble scene (its `ensemble:` key,
# postproc/realisations.py): results/{ens}/ensemble/ from every realisation's tables.


rule ensemble:
    input:
        ensemble_summaries,
    output:
        summary="results/{ens}/ensemble/summary.json",
        realisations="results/{ens}/ensemble/realisations.csv",
        figures=[
            report(
                f"results/{{ens}}/ensemble/figures/{name}.png",
                caption="../report/figures.rst",
                category="Ensembles",
                subcategory="{ens}",
            )
            for name in ENSEMBLE_FIGURES
        ],
    log:
        "results/{ens}/ensemble/ensemble.log",
    conda:
        "../envs/postproc.yaml"
    params:
        tables=ensemble_tables,
        out=lambda wildcards, output: str(Path(output.summary).parent),
        figures=lambda wildcards, output: str(Path(output.figures[0]).parent),
    shell:
        "postproc ensemble {params.tables:q} --out {params.out:q} --figures {params.figures:q} > {log:q} 2>&1"


# the reproduction report over the realisations (scripts/reproduction.py): how many hold each
# statement of the paper; docs/reproduction_ensemble.md is this file for paper-ensemble
rule ensemble_reproduction:
    input:
        ensemble="results/{ens}/ensemble/summary.json",
        realisations=ensemble_summaries,
    output:
        "results/{ens}/ensemble/reproduction.md",
    log:
        "results/{ens}/ensemble/reproduction.log",
    conda:
        "../envs/postproc.yaml"
    params:
        tables=ensemble_tables,
        ensemble=lambda wildcards, input: str(Path(input.ensemble).parent),
        script=own("scripts/reproduction.py"),
    shell:
        "python {params.script:q} {params.tables:q} --ensemble {params.ensemble:q} --out {output:q} > {log:q} 2>&1"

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

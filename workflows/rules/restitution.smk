# restitution.smk -- rebound statistics of a restitution family: a swept, projectile-only scene
# (workflows/scenes/rebound-ensemble.yaml, workflows/config/restitution.yaml). One table row per
# run, quantiles per condition and figures, from every sweep run's summary.json
# (postproc/restitution.py, postproc/restitution_plots.py).


rule restitution:
    input:
        sweep_summaries,
    output:
        table="results/{scene}/sweep/restitution.csv",
        units="results/{scene}/sweep/restitution.units.json",
        quantiles="results/{scene}/sweep/restitution_quantiles.csv",
        quantile_units="results/{scene}/sweep/restitution_quantiles.units.json",
        figures=[
            report(
                f"results/{{scene}}/sweep/restitution_figures/{name}.png",
                caption="../report/restitution.rst",
                category="Restitution",
                subcategory="{scene}",
            )
            for name in RESTITUTION_FIGURES
        ],
    log:
        "results/{scene}/sweep/restitution.log",
    conda:
        "../envs/postproc.yaml"
    params:
        tables=sweep_tables,
        out=lambda wildcards, output: str(Path(output.table).parent),
        figures=lambda wildcards, output: str(Path(output.figures[0]).parent),
    shell:
        "postproc restitution {params.tables:q} --out {params.out:q} --figures {params.figures:q}"
        " --name {wildcards.scene:q} > {log:q} 2>&1"

# analyse.smk -- one pass of the post-processor over the dumps, then figures from the tables.


rule analyse:
    input:
        run="results/{run}/impact/run.json",
    output:
        crowns="results/{run}/tables/crowns.parquet",
        sample="results/{run}/tables/sample.parquet",
        projectile="results/{run}/tables/projectile.parquet",
        summary="results/{run}/tables/summary.json",
    log:
        "results/{run}/tables/analyse.log",
    params:
        run_dir=input_dir,
        out=output_dir,
    shell:
        "postproc analyse {params.run_dir} --out {params.out} > {log} 2>&1"


rule figures:
    input:
        crowns="results/{run}/tables/crowns.parquet",
        sample="results/{run}/tables/sample.parquet",
    output:
        directory("results/{run}/figures"),
    log:
        "results/{run}/figures.log",
    params:
        tables=input_dir,
    shell:
        "postproc figures {params.tables} --out {output} > {log} 2>&1"

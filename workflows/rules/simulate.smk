# simulate.smk -- LIGGGHTS phases. Each rule is the hand command of decks/README.md with the
# scene's -var arguments; run.json is written last (postproc provenance), so its presence
# marks a complete run and a failed run leaves nothing a later rule takes for complete.


rule deposit:
    input:
        decks=DEPOSIT_DECKS,
    output:
        restart="results/_deposits/{dep}/deposit.restart",
        run="results/_deposits/{dep}/run.json",
    log:
        "results/_deposits/{dep}/liggghts.log",
    conda:
        "../envs/simulate.yaml"
    params:
        out=output_dir,
        vars=deposit_args,
        liggghts=liggghts_command,
    shell:
        "{params.liggghts} -in decks/deposit.lig -var OUT {params.out:q} {params.vars} > {log:q} 2>&1"
        " && postproc provenance {params.out:q} --scene-name {wildcards.dep:q} >> {log:q} 2>&1"


rule impact:
    input:
        restart=deposit_restart,
        decks=IMPACT_DECKS,
    output:
        run="results/{run}/impact/run.json",
    log:
        "results/{run}/impact/liggghts.log",
    wildcard_constraints:
        run=FILES_PATTERN,
    conda:
        "../envs/simulate.yaml"
    threads: RANKS
    params:
        out=output_dir,
        vars=impact_args,
        liggghts=liggghts_command,
    shell:
        # postproc checkpoint resumes a killed run from its latest complete checkpoint
        # (or clears the folder for a fresh start) and prints the matching -var arguments
        "{params.liggghts} -in decks/impact.lig -var OUT {params.out:q}"
        " $(postproc checkpoint {params.out:q} --fallback {input.restart:q} --key={params.vars:q}"
        " --decks {input.decks:q})"
        " {params.vars} > {log:q} 2>&1"
        " && postproc provenance {params.out:q} --scene-name {wildcards.run:q} >> {log:q} 2>&1"


# the live mode: the same deck stepped by the post-processor, every step analysed in memory;
# its tables come out of the run itself (no dump, no analyse rule)
rule live:
    input:
        restart=deposit_restart,
        decks=IMPACT_DECKS,
    output:
        run="results/{run}/impact/run.json",
        summary="results/{run}/tables/summary.json",
    log:
        "results/{run}/impact/liggghts.log",
    wildcard_constraints:
        run=LIVE_PATTERN,
    conda:
        "../envs/simulate.yaml"
    threads: 2
    params:
        out=output_dir,
        tables=tables_dir,
        vars=impact_args,
        analyses=analyses_arg,
        table_every=table_every,
        crown_width=crown_width,
        settings=analysis_settings,
        workers=live_workers,
    shell:
        "postproc live --tables {params.tables:q} --analyses {params.analyses:q}"
        " --table-every {params.table_every:q} --crown-width-rm {params.crown_width:q}"
        " --settings {params.settings:q}"
        " --scene-name {wildcards.run:q} --workers {params.workers:q} --"
        " -var OUT {params.out:q}"
        " $(postproc checkpoint {params.out:q} --fallback {input.restart:q} --key={params.vars:q}"
        " --decks {input.decks:q} --live)"
        " {params.vars} > {log:q} 2>&1"

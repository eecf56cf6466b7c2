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
        out_abs=abs_output_dir,
        base=in_basedir,
        vars=deposit_args,
        liggghts=liggghts_command,
    shell:
        # the decks run in the workflow's folder (their includes are relative to it)
        "(cd {params.base:q} && {params.liggghts} -in decks/deposit.lig -var OUT {params.out_abs:q}"
        " {params.vars}) > {log:q} 2>&1"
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
        out_abs=abs_output_dir,
        restart=abs_input,
        base=in_basedir,
        vars=impact_args,
        liggghts=liggghts_command,
    shell:
        # postproc checkpoint resumes a killed run from its latest complete checkpoint
        # (or clears the folder for a fresh start) and prints the matching -var arguments;
        # the decks run in the workflow's folder (their includes are relative to it)
        # (its messages go to the log, its stdout -- the arguments -- into ARGS)
        "ARGS=$(postproc checkpoint {params.out_abs:q} --fallback {params.restart:q} --key={params.vars:q}"
        " --decks {input.decks:q} 2> {log:q})"
        " && (cd {params.base:q} && {params.liggghts} -in decks/impact.lig -var OUT {params.out_abs:q}"
        " $ARGS {params.vars}) >> {log:q} 2>&1"
        " && postproc provenance {params.out:q} --scene-name {wildcards.run:q} >> {log:q} 2>&1"


# the live mode: the same deck stepped by the post-processor, every step analysed in memory;
# its tables come out of the run itself (no dump, no analyse rule)
for _suffix, _tables, _runs in table_groups(live=True):

    rule:
        name:
            f"live{_suffix}"
        input:
            restart=deposit_restart,
            decks=IMPACT_DECKS,
        output:
            **table_outputs(_tables),
            run="results/{run}/impact/run.json",
            summary=report(
                "results/{run}/tables/summary.json",
                caption="../report/summary.rst",
                category="Summary",
                subcategory="{run}",
            ),
        log:
            "results/{run}/impact/liggghts.log",
        wildcard_constraints:
            run=_runs,
        conda:
            "../envs/simulate.yaml"
        threads: 2
        params:
            out_abs=abs_output_dir,
            restart=abs_input,
            base=in_basedir,
            tables=tables_dir,
            vars=impact_args,
            analyses=analyses_arg,
            table_every=table_every,
            crown_width=crown_width,
            settings=analysis_settings,
            workers=live_workers,
        shell:
            # postproc live runs the deck in the workflow's folder (its includes are relative)
            "ARGS=$(postproc checkpoint {params.out_abs:q} --fallback {params.restart:q}"
            " --key={params.vars:q} --decks {input.decks:q} --live 2> {log:q})"
            " && TABLES=$(realpath -m {params.tables:q})"
            " && (cd {params.base:q} && postproc live --tables $TABLES --analyses {params.analyses:q}"
            " --table-every {params.table_every:q} --crown-width-rm {params.crown_width:q}"
            " --settings {params.settings:q} --scene-name {wildcards.run:q} --workers {params.workers:q} --"
            " -var OUT {params.out_abs:q} $ARGS {params.vars}) >> {log:q} 2>&1"

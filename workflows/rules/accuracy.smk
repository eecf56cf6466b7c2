# accuracy.smk -- the accuracy-cost study (issue 6): variants of one impact against a reference,
# one family at a time; errors and costs in <out>/accuracy.{csv,md} and pareto.png.
#   .venv/bin/snakemake --cores 2 accuracy --configfile workflows/config/accuracy.yaml
# The planning (variants, references, deck variables) is workflows/scripts/accuracy_plan.py,
# the report workflows/scripts/accuracy_report.py (both tested by tests/test_accuracy.py).
# Timed jobs (impact, analyse) take both cores, so they run one at a time and their
# benchmark files are not skewed by a second job of this study (the machine may still be shared).
# With accuracy.realisations = N, runs are runs/SETTING/r=00k on deposits/gG/r=00k (seed k);
# seed 1 is timed timing_repeats times, alone on both cores (rules accuracy_impact, _analyse,
# _live): its times are the study's costs. The other seeds (the *_once copies) and the deposits
# are not costs of a setting: they run on one core each, two at a time (a sweep of 1-rank runs
# is faster than one 2-rank run after another on 2 cores, benchmark P5), and are timed once.
# Every timed command also appends "wall user sys" [s] (bash's time, children included) to
# runs/KEY/cpu_{impact,analyse}.txt: CPU time is the cost on a shared machine, where a
# low-priority job's wall time says more about the other jobs than about it.

sys.path.insert(0, str(BASEDIR / "workflows" / "scripts"))

from accuracy_plan import report_outputs, workflow_study

ACC = workflow_study(config)  # None without an accuracy section; a bad one stops here
ACC_OUT = ACC.out if ACC else "results/accuracy"
ACC_KEYS = names_pattern(ACC.timed(ACC.file_keys, True)) if ACC else "$^"
ACC_KEYS_ONCE = names_pattern(ACC.timed(ACC.file_keys, False)) if ACC else "$^"
ACC_LIVE_KEYS = names_pattern(ACC.timed(ACC.live_keys, True)) if ACC else "$^"
ACC_LIVE_KEYS_ONCE = names_pattern(ACC.timed(ACC.live_keys, False)) if ACC else "$^"
ACC_DEPS = "|".join(map(re.escape, ACC.deposit_keys)) if ACC else "$^"


# the report's files; its figure also goes into the Snakemake report (--report)
ACC_REPORT = [in_report(path, "../report/pareto.rst", "Accuracy") for path in report_outputs(ACC)]


rule accuracy_deposit:
    input:
        decks=DEPOSIT_DECKS,
    output:
        restart=f"{ACC_OUT}/deposits/{{accdep}}/deposit.restart",
        run=f"{ACC_OUT}/deposits/{{accdep}}/run.json",
    log:
        f"{ACC_OUT}/deposits/{{accdep}}/liggghts.log",
    benchmark:
        f"{ACC_OUT}/deposits/{{accdep}}/benchmark.tsv"
    wildcard_constraints:
        accdep=ACC_DEPS,
    conda:
        "../envs/simulate.yaml"
    threads: 1
    params:
        out=output_dir,
        vars=lambda wc: var_args(ACC.deposit_vars(wc.accdep)),
        liggghts=liggghts_command,
    shell:
        "{params.liggghts} -in decks/deposit.lig -var OUT {params.out:q} {params.vars} > {log:q} 2>&1"
        " && postproc provenance {params.out:q} --scene-name accuracy/{wildcards.accdep:q} >> {log:q} 2>&1"


rule accuracy_impact:
    input:
        restart=lambda wc: f"{ACC_OUT}/deposits/{ACC.deposit_of(wc.acckey)}/deposit.restart",
        decks=IMPACT_DECKS,
    output:
        run=f"{ACC_OUT}/runs/{{acckey}}/impact/run.json",
    log:
        f"{ACC_OUT}/runs/{{acckey}}/impact/liggghts.log",
    benchmark:
        repeat(f"{ACC_OUT}/runs/{{acckey}}/benchmark_impact.tsv", ACC.timing_repeats if ACC else 1)
    wildcard_constraints:
        acckey=ACC_KEYS,
    conda:
        "../envs/simulate.yaml"
    threads: 2
    params:
        out=output_dir,
        vars=lambda wc: var_args(ACC.impact_vars(wc.acckey)),
        liggghts=lambda wc: liggghts_command(wc, 1),
        cpu=lambda wc: f"{ACC_OUT}/runs/{wc.acckey}/cpu_impact.txt",
    shell:
        "rm -f {params.out:q}/*.dump {params.out:q}/projectile.txt; TIMEFORMAT='%R %U %S';"
        " {{ time {params.liggghts} -in decks/impact.lig -var OUT {params.out:q}"
        " -var DEPOSIT {input.restart:q} {params.vars} > {log:q} 2>&1 ; }} 2>> {params.cpu:q}"
        " && postproc provenance {params.out:q} --scene-name accuracy/{wildcards.acckey:q} >> {log:q} 2>&1"


rule accuracy_analyse:
    input:
        run=rules.accuracy_impact.output.run,
    output:
        summary=f"{ACC_OUT}/runs/{{acckey}}/tables/summary.json",
    log:
        f"{ACC_OUT}/runs/{{acckey}}/tables/analyse.log",
    benchmark:
        repeat(f"{ACC_OUT}/runs/{{acckey}}/benchmark_analyse.tsv", ACC.timing_repeats if ACC else 1)
    wildcard_constraints:
        acckey=ACC_KEYS,
    conda:
        "../envs/postproc.yaml"
    threads: 2
    params:
        run_dir=input_dir,
        out=output_dir,
        analyses=lambda wc: ",".join(table_analyses(ACC.scenes[wc.acckey])),
        cpu=lambda wc: f"{ACC_OUT}/runs/{wc.acckey}/cpu_analyse.txt",
    shell:
        "TIMEFORMAT='%R %U %S'; {{ time postproc analyse {params.run_dir:q} --out {params.out:q}"
        " --analyses {params.analyses:q} -q > {log:q} 2>&1 ; }} 2>> {params.cpu:q}"


# the seeds after the first: timed once
use rule accuracy_impact as accuracy_impact_once with:
    benchmark:
        f"{ACC_OUT}/runs/{{acckey}}/benchmark_impact.tsv"
    wildcard_constraints:
        acckey=ACC_KEYS_ONCE,
    threads: 1


use rule accuracy_analyse as accuracy_analyse_once with:
    benchmark:
        f"{ACC_OUT}/runs/{{acckey}}/benchmark_analyse.tsv"
    wildcard_constraints:
        acckey=ACC_KEYS_ONCE,
    threads: 1


# the live dump family: the same deck stepped by the post-processor; the "dump interval" is
# then only the table interval (events, KE peaks and the spring source come from every step)
rule accuracy_live:
    input:
        restart=lambda wc: f"{ACC_OUT}/deposits/{ACC.deposit_of(wc.acckey)}/deposit.restart",
        decks=IMPACT_DECKS,
    output:
        run=f"{ACC_OUT}/runs/{{acckey}}/impact/run.json",
        summary=f"{ACC_OUT}/runs/{{acckey}}/tables/summary.json",
    log:
        f"{ACC_OUT}/runs/{{acckey}}/impact/liggghts.log",
    benchmark:
        repeat(f"{ACC_OUT}/runs/{{acckey}}/benchmark_impact.tsv", ACC.timing_repeats if ACC else 1)
    wildcard_constraints:
        acckey=ACC_LIVE_KEYS,
    conda:
        "../envs/simulate.yaml"
    threads: 2
    params:
        out=output_dir,
        tables=tables_dir,
        vars=lambda wc: var_args(ACC.impact_vars(wc.acckey)),
        analyses=lambda wc: ",".join(table_analyses(ACC.scenes[wc.acckey])),
        table_every=lambda wc: ACC.table_every(wc.acckey),
        cpu=lambda wc: f"{ACC_OUT}/runs/{wc.acckey}/cpu_impact.txt",
    shell:
        "rm -f {params.out:q}/run.json {params.tables:q}/summary.json; TIMEFORMAT='%R %U %S';"
        " {{ time postproc live --tables {params.tables:q} --analyses {params.analyses:q}"
        " --table-every {params.table_every} --workers 2 --scene-name accuracy/{wildcards.acckey:q} --"
        " -var OUT {params.out:q} -var DEPOSIT {input.restart:q} {params.vars} > {log:q} 2>&1 ; }} 2>> {params.cpu:q}"


use rule accuracy_live as accuracy_live_once with:
    benchmark:
        f"{ACC_OUT}/runs/{{acckey}}/benchmark_impact.tsv"
    wildcard_constraints:
        acckey=ACC_LIVE_KEYS_ONCE,
    threads: 1


rule accuracy_manifest:
    output:
        manifest=f"{ACC_OUT}/manifest.json",
    log:
        f"{ACC_OUT}/manifest.log",
    params:
        # the manifest is rewritten when the study changes
        text=lambda wc: json.dumps(ACC.manifest(), indent=1, sort_keys=True),
    run:
        from postproc.io.atomic import atomic_write_text

        atomic_write_text(Path(output[0]), f"{params.text}\n")


rule accuracy_report:
    input:
        manifest=rules.accuracy_manifest.output.manifest,
        summaries=lambda wc: [f"{ACC_OUT}/runs/{k}/tables/summary.json" for k in ACC.run_keys],
    output:
        ACC_REPORT,
    log:
        f"{ACC_OUT}/report.log",
    conda:
        "../envs/report.yaml"
    params:
        out=output_dir,
        docs="--docs docs" if ACC and ACC.docs else "",
    shell:
        "python workflows/scripts/accuracy_report.py {input.manifest} --out {params.out:q} {params.docs}"
        " > {log:q} 2>&1"


rule accuracy:
    input:
        rules.accuracy_report.output,
    log:
        f"{ACC_OUT}/accuracy.log",
    run:
        if ACC is None:
            raise ValueError(
                "the accuracy target needs an accuracy config: " "--configfile workflows/config/accuracy.yaml"
            )

# common.smk -- load and validate config and scenes before any rule runs; helpers that turn a
# scene into deck -var arguments; final targets. The logic lives in postproc/scene.py (tested).
import json
import os
import re
import shlex
import sys
from pathlib import Path

sys.path.insert(0, workflow.basedir)
# rules call the `postproc` of the interpreter that runs this workflow (.venv)
shell.prefix(f'export PATH="{Path(sys.executable).parent}:$PATH"; ')

from postproc.liggghts import prefix_shell
from postproc.scene import (
    SceneError,
    deposit_key,
    deposit_vars,
    expand_runs,
    impact_vars,
    is_live,
    list_scenes,
    load_scene,
    table_analyses,
    var_args,
    wants_figures,
)

SCENE_DIR = Path(workflow.basedir) / "workflows" / "scenes"


def _load_runs(cfg):
    """Runs by id and deposits by key; a bad config or scene stops here with one line.

    A deposit is keyed by the hash of its sample (postproc.scene.deposit_key), in
    results/_deposits/<key>/: scenes with the same sample share it, and no other scene file
    (broken or not, sorting first or not) is read to decide where it lives."""
    try:
        runs = {
            run.run_id: run
            for run in expand_runs(cfg, "workflows/config/default.yaml (with --config)", SCENE_DIR)
        }
    except SceneError as exc:
        sys.stderr.write(f"Error in the workflow input: {exc}\n")
        sys.exit(1)
    deposits, deposit_of = {}, {}
    for run in runs.values():
        key = deposit_key(run.scene)
        deposits.setdefault(key, run.scene)
        deposit_of[run.run_id] = key
    return runs, deposits, deposit_of


def names_pattern(names):
    """A regex matching exactly these names (longest first), or nothing."""
    return "|".join(sorted(map(re.escape, names), key=len, reverse=True)) if names else "$^"


RUNS, DEPOSITS, DEPOSIT_OF = _load_runs(config)
RANKS = int(config.get("ranks", 1))
RUN_PATTERN = names_pattern(RUNS)
DEP_PATTERN = names_pattern(DEPOSITS)
# live runs (postproc live: LIGGGHTS in-process, every step analysed, tables at once) and
# runs in the files mode (LIGGGHTS writes dumps, postproc analyse reads them)
LIVE_PATTERN = names_pattern([r for r in RUNS if is_live(RUNS[r].scene)])
FILES_PATTERN = names_pattern([r for r in RUNS if not is_live(RUNS[r].scene)])


SCENE_PATTERN = "|".join(sorted({re.escape(r.scene_name) for r in RUNS.values()})) or "$^"


wildcard_constraints:
    run=RUN_PATTERN,
    dep=DEP_PATTERN,
    scene=SCENE_PATTERN,


def liggghts_command(wildcards, threads):
    """The launcher of postproc.liggghts (stdbuf, mpirun for more than one rank, -log none)."""
    return prefix_shell(int(threads))


_INCLUDE = re.compile(r"^\s*include\s+(\S+)", re.MULTILINE)
_SWITCH = re.compile(r"variable\s+(fx_\w+)\s+string\s+([\w/]+)")
_SWITCHED = re.compile(r"decks/\$\{(fx_\w+)\}\.lig")


def deck_inputs(deck):
    """The deck and every file it may include, recursively: each ``include`` line, and for an
    ``include decks/${fx_NAME}.lig`` every value the deck may give the switch ``fx_NAME``
    (``variable fx_NAME string VALUE``). Editing one phase's deck re-runs that phase only."""
    found, todo = set(), [deck]
    while todo:
        path = todo.pop()
        if path in found:
            continue
        found.add(path)
        text = Path(path).read_text()
        values = {}
        for name, value in _SWITCH.findall(text):
            values.setdefault(name, set()).add(f"decks/{value}.lig")
        for target in _INCLUDE.findall(text):
            switched = _SWITCHED.fullmatch(target)
            if switched and not values.get(switched.group(1)):
                raise ValueError(f"{path}: include {target}: no value of {switched.group(1)} in the deck")
            todo += sorted(values[switched.group(1)]) if switched else [target]
    return sorted(found)


DEPOSIT_DECKS = deck_inputs("decks/deposit.lig")
IMPACT_DECKS = deck_inputs("decks/impact.lig")


def in_report(path, caption, category):
    """``path`` as a rule output; a .png also goes into the Snakemake report (--report)."""
    return report(path, caption=caption, category=category) if path.endswith(".png") else path


def input_dir(wildcards, input):
    """Folder of the rule's first input (a run folder)."""
    return str(Path(input[0]).parent)


def output_dir(wildcards, output):
    """Folder of the rule's first output."""
    return str(Path(output[0]).parent)


def deposit_args(wildcards):
    return var_args(deposit_vars(DEPOSITS[wildcards.dep]))


def impact_args(wildcards):
    return var_args(impact_vars(RUNS[wildcards.run].scene))


def deposit_restart(wildcards):
    return f"results/_deposits/{DEPOSIT_OF[wildcards.run]}/deposit.restart"


def analyses_arg(wildcards):
    return ",".join(table_analyses(RUNS[wildcards.run].scene))


def table_every(wildcards):
    return RUNS[wildcards.run].scene["numerics"]["table_every"]


def live_workers(wildcards, threads):
    """Two processes (LIGGGHTS beside the analyses) when the job has two cores."""
    return 2 if int(threads) >= 2 else 1


def tables_dir(wildcards, output):
    return str(Path(output.summary).parent)


def crown_width(wildcards):
    """The scene's crown width in Rm, passed to every command that assigns crowns."""
    return RUNS[wildcards.run].scene["crowns"]["width_rm"]


def analysis_settings(wildcards):
    """The scene's analysis settings (postproc/settings.py) as compact JSON, passed to every
    command that runs the analyses (--settings)."""
    return json.dumps(RUNS[wildcards.run].scene.get("analysis") or {}, separators=(",", ":"), sort_keys=True)


def swept_scenes():
    return sorted({run.scene_name for run in RUNS.values() if run.swept})


def sweep_summaries(wildcards):
    return [
        f"results/{r.run_id}/tables/summary.json"
        for r in RUNS.values()
        if r.scene_name == wildcards.scene and r.swept
    ]


def sweep_items(wildcards):
    """RUN_ID::SWEPT_JSON::SUMMARY arguments of `postproc collect`, quoted for the shell."""
    items = []
    for run in RUNS.values():
        if run.scene_name == wildcards.scene and run.swept:
            swept = json.dumps(run.swept, separators=(",", ":"))
            items.append(shlex.quote(f"{run.run_id}::{swept}::results/{run.run_id}/tables/summary.json"))
    return " ".join(items)


def final_targets():
    """Tables of every run; figures only where the scene's analyses feed them; sweep tables."""
    targets = []
    for run_id, run in RUNS.items():
        targets.append(f"results/{run_id}/tables/summary.json")
        if wants_figures(run.scene):
            targets.append(f"results/{run_id}/figures")
        if "vtk" in run.scene["analyses"]:
            targets.append(f"results/{run_id}/vtk")
        if {"vtk", "render"} & set(run.scene["analyses"]):
            targets.append(f"results/{run_id}/render")
    targets += [f"results/{scene}/sweep/summary.csv" for scene in swept_scenes()]
    return targets

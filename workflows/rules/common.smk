# common.smk -- load and validate config and scenes before any rule runs; helpers that turn a
# scene into deck -var arguments; final targets. The logic lives in postproc/scene.py (tested).
import json
import os
import re
import shlex
import sys
from pathlib import Path

# the workflow's own folder: two levels above this file (workflow.basedir is the *user's*
# Snakefile folder when this workflow is used as a module)
BASEDIR = Path(workflow.current_basedir).resolve().parents[1]
sys.path.insert(0, str(BASEDIR))
# rules call the `postproc` of the interpreter that runs this workflow (.venv)
shell.prefix(f'export PATH="{Path(sys.executable).parent}:$PATH"; ')

from postproc.analysis.base import REGISTRY, analysis_needs, tables
from postproc.liggghts import prefix_shell
from postproc.ensemble_plots import ENSEMBLE_FIGURES
from postproc.plotting import FIGURES
from postproc.restitution_plots import RESTITUTION_FIGURES
from postproc.scene import (
    SceneError,
    check_free_space,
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

SCENE_DIR = BASEDIR / "workflows" / "scenes"


def own(path):
    """A file of the workflow itself (under workflow.basedir) as Snakemake should name it:
    relative to the working directory when the workflow is run from its own folder, else
    absolute (run from any folder, or as a module)."""
    full = BASEDIR / path
    try:
        return str(full.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(full)


def in_basedir(wildcards):
    """The folder the LIGGGHTS decks run in: their ``include decks/...`` lines are relative."""
    return str(BASEDIR)


def abs_output_dir(wildcards, output):
    """The run's folder (of the output ``run``, else of the first output), absolute: the decks
    run in :func:`in_basedir`."""
    first = output.get("run", output[0]) if hasattr(output, "get") else output[0]
    return os.path.abspath(Path(first).parent)


def abs_input(wildcards, input):
    """The rule's input ``restart``, absolute."""
    return os.path.abspath(input.restart)


def _load_runs(cfg):
    """Runs by id and deposits by key; a bad config or scene stops here with one line.

    A deposit is keyed by the hash of its sample (postproc.scene.deposit_key), in
    results/_deposits/<key>/: scenes with the same sample share it, and no other scene file
    (broken or not, sorting first or not) is read to decide where it lives."""
    try:
        runs = {run.run_id: run for run in expand_runs(cfg, "workflows/config/default.yaml (with --config)", SCENE_DIR)}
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
try:  # the runs not yet done must fit on the disk (LIGGGHTS does not report a full disk)
    check_free_space(
        [r.scene for r in RUNS.values() if not Path(f"results/{r.run_id}/impact/run.json").is_file()],
        Path("results"),
        "free space",
    )
except SceneError as exc:
    sys.stderr.write(f"Error in the workflow input: {exc}\n")
    sys.exit(1)
RANKS = int(config.get("ranks", 1))
RUN_PATTERN = names_pattern(RUNS)
DEP_PATTERN = names_pattern(DEPOSITS)
# live runs (postproc live: LIGGGHTS in-process, every step analysed, tables at once) and
# runs in the files mode (LIGGGHTS writes dumps, postproc analyse reads them)
LIVE_PATTERN = names_pattern([r for r in RUNS if is_live(RUNS[r].scene)])
FILES_PATTERN = names_pattern([r for r in RUNS if not is_live(RUNS[r].scene)])


SCENE_PATTERN = "|".join(sorted({re.escape(r.scene_name) for r in RUNS.values()})) or "$^"
# ensembles: results/{ens}/ensemble/ holds the statistics of the realisations of RUNS_OF_ENSEMBLE[ens]
RUNS_OF_ENSEMBLE = {}
for _run in RUNS.values():
    if _run.ensemble_id:
        RUNS_OF_ENSEMBLE.setdefault(str(Path(_run.ensemble_id).parent), []).append(_run.run_id)
ENS_PATTERN = names_pattern(RUNS_OF_ENSEMBLE)


wildcard_constraints:
    run=RUN_PATTERN,
    dep=DEP_PATTERN,
    scene=SCENE_PATTERN,
    ens=ENS_PATTERN,


def liggghts_command(wildcards, threads, resources=None):
    """The launcher of postproc.liggghts (stdbuf, mpirun for more than one rank, -log none).

    Ranks are the rule's threads (config ``ranks`` for impact), run with ``mpirun`` -- unless the
    job has the SLURM executor plugin's MPI resources (workflows/profiles/slurm): then
    ``{resources.mpi} -n {resources.tasks}`` (``srun -n 4``), the ranks being the job's SLURM tasks
    (``sbatch --ntasks``) rather than an mpirun inside a one-task job."""
    mpi = resources.get("mpi") if resources is not None else None
    if mpi:
        return prefix_shell(int(resources.get("tasks", 1)), mpi=str(mpi))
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
        text = (BASEDIR / path).read_text()
        values = {}
        for name, value in _SWITCH.findall(text):
            values.setdefault(name, set()).add(f"decks/{value}.lig")
        for target in _INCLUDE.findall(text):
            switched = _SWITCHED.fullmatch(target)
            if switched and not values.get(switched.group(1)):
                raise ValueError(f"{path}: include {target}: no value of {switched.group(1)} in the deck")
            todo += sorted(values[switched.group(1)]) if switched else [target]
    return sorted(found)


DEPOSIT_DECKS = [own(p) for p in deck_inputs("decks/deposit.lig")]
IMPACT_DECKS = [own(p) for p in deck_inputs("decks/impact.lig")]


def scene_tables(scene):
    """The tables (names) the scene's analyses write, besides summary.json. Without dumps (the
    projectile alone, files mode) `postproc analyse` reads projectile.txt: the projectile table
    only (the first grain touched needs the contacts)."""
    analyses = table_analyses(scene)
    if not is_live(scene) and not any(analysis_needs(a) for a in analyses):
        return ["projectile"]
    return [t for t in tables() if any(REGISTRY[a].columns.get(t) for a in analyses)]


def table_groups(live):
    """``(rule name suffix, tables, run-id pattern)`` for the runs of one mode grouped by the
    tables they write: one rule per group (its outputs name every table, so that each table is
    a target); the largest group's suffix is empty (rules ``live`` and ``analyse``)."""
    groups = {}
    for run_id, run in RUNS.items():
        if is_live(run.scene) == live:
            groups.setdefault(tuple(scene_tables(run.scene)), []).append(run_id)
    order = sorted(groups, key=lambda t: (-len(t), t))
    return [("" if i == 0 else "_" + "_".join(t), t, names_pattern(groups[t])) for i, t in enumerate(order)]


def table_outputs(names):
    """Named outputs ``{table: results/{run}/tables/TABLE.parquet}``."""
    return {t: f"results/{{run}}/tables/{t}.parquet" for t in names}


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
        f"results/{r.run_id}/tables/summary.json" for r in RUNS.values() if r.scene_name == wildcards.scene and r.swept
    ]


def sweep_tables(wildcards):
    """The tables folders of the scene's sweep runs, the arguments of `postproc restitution`."""
    return [f"results/{run.run_id}/tables" for run in RUNS.values() if run.scene_name == wildcards.scene and run.swept]


def restitution_scenes():
    """Restitution families: swept scenes whose runs write the projectile table only (no dump:
    projectile.txt alone, postproc/restitution.py). Their sweep gets restitution tables and
    figures instead of one ensemble folder per condition (the band figures of an ensemble need
    the crowns and sample tables: they would be empty)."""
    return sorted({r.scene_name for r in RUNS.values() if r.swept and scene_tables(r.scene) == ["projectile"]})


def sweep_items(wildcards):
    """The impact folders of the scene's sweep runs, the arguments of `postproc collect`
    (swept keys from their key=value folders, numbers from their summary.json); a list, so
    that the rule's `:q` quotes each folder."""
    return [f"results/{run.run_id}/impact" for run in RUNS.values() if run.scene_name == wildcards.scene and run.swept]


def ensemble_summaries(wildcards):
    """summary.json of every realisation of the ensemble (written last: the tables are beside it)."""
    return [f"results/{run}/tables/summary.json" for run in RUNS_OF_ENSEMBLE[wildcards.ens]]


def ensemble_tables(wildcards):
    """The realisations' tables folders, the arguments of `postproc ensemble` (a list: `:q` quotes each)."""
    return [f"results/{run}/tables" for run in RUNS_OF_ENSEMBLE[wildcards.ens]]


def vtk_outputs():
    """The VTK collections and files of rule vtk (postproc/vtk.py)."""
    return {name: f"results/{{run}}/vtk/{name}" for name in VTK_FILES}


VTK_FILES = ("particles.pvd", "contacts.pvd", "crowns.vtp", "walls.vtp")


def final_targets():
    """Tables of every run; figures only where the scene's analyses feed them; VTK and
    pictures where the scene asks for them; sweep tables; the restitution tables and figures of
    a restitution family (instead of its conditions' ensemble folders). Every one a named file."""
    targets = []
    for run_id, run in RUNS.items():
        targets.append(f"results/{run_id}/tables/summary.json")
        targets += [f"results/{run_id}/tables/{t}.parquet" for t in scene_tables(run.scene)]
        # a realisation's own figures on request only: its ensemble's figures draw them all
        if wants_figures(run.scene) and not run.ensemble_id:
            targets += [f"results/{run_id}/figures/{name}.png" for name in FIGURES]
        if "vtk" in run.scene["analyses"]:
            targets += [f"results/{run_id}/vtk/{name}" for name in VTK_FILES]
        if {"vtk", "render"} & set(run.scene["analyses"]):
            targets.append(f"results/{run_id}/render")
    targets += [f"results/{scene}/sweep/summary.csv" for scene in swept_scenes()]
    families = restitution_scenes()
    for scene in families:
        targets += [f"results/{scene}/sweep/{name}" for name in ("restitution.csv", "restitution_quantiles.csv")]
        targets += [f"results/{scene}/sweep/restitution_figures/{name}.png" for name in RESTITUTION_FIGURES]
    for ens, members in RUNS_OF_ENSEMBLE.items():
        if RUNS[members[0]].scene_name in families:
            continue  # a condition of a restitution family: its statistics are the family's tables
        targets.append(f"results/{ens}/ensemble/summary.json")
        targets += [f"results/{ens}/ensemble/figures/{name}.png" for name in ENSEMBLE_FIGURES]
        if wants_figures(RUNS[members[0]].scene):  # the statements need the crowns tables
            targets.append(f"results/{ens}/ensemble/reproduction.md")
    return targets

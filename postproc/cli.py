"""Command line: ``postproc <command> ...`` (also ``python -m postproc``).

Commands
--------
provenance RUN_DIR      write RUN_DIR/run.json after a successful LIGGGHTS run
analyse RUN_DIR         one pass over the dumps -> crowns/sample/projectile tables + summary.json
figures TABLES_DIR      the paper's figures from the tables
checkpoint RUN_DIR      prepare an impact folder: resume from its latest complete checkpoint or start afresh
collect RUN_DIR... --out CSV   one table of runs' summaries, swept keys as columns
ensemble TABLES_DIR... --out DIR   statistics over the realisations of an ensemble (+ figures)
restitution TABLES_DIR... --out DIR   rebound statistics of a restitution family per condition (+ figures)
validate [SCENE ...]    check scene files (and a config) as the workflow does, before LIGGGHTS starts
live -- -var OUT DIR ... run the impact deck in-process, analyse every step -> tables + run.json
vtk RUN_DIR             ParaView time series (.vtp + .pvd) of particles, contacts, crowns, walls
render RUN_DIR          off-screen PNG snapshots (and an optional GIF) of particles and force chains
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import postproc.analysis  # noqa: F401  (registers every analysis)
from postproc import __version__
from postproc.analysis.base import REGISTRY
from postproc.io.runinfo import RunInfoError, write_run_json
from postproc.live import LiveError
from postproc.scene import SceneError

log = logging.getLogger("postproc")


def _cmd_provenance(args: argparse.Namespace) -> int:
    from postproc.scene import read_yaml

    scene = read_yaml(Path(args.scene)) if args.scene else None
    extra = {"scene_name": args.scene_name} if args.scene_name else None
    write_run_json(Path(args.run_dir), scene=scene, extra=extra)
    return 0


def _cmd_analyse(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from postproc.pipeline import analyse

    names = [a.strip() for a in args.analyses.split(",") if a.strip()]
    _configure_settings(args.settings)

    def progress(iterable, total):
        return tqdm(iterable, total=total, unit="frame", desc="analyse", disable=args.quiet)

    written = analyse(Path(args.run_dir), Path(args.out), names, args.crown_width_rm,
                      args.allow_truncated, progress)
    for name, path in written.items():
        log.info("wrote %s: %s", name, path)
    return 0


def _cmd_live(args: argparse.Namespace) -> int:
    from postproc.live import run_live

    names = [a.strip() for a in args.analyses.split(",") if a.strip()]
    deck_args = [a for a in args.deck_args if a != "--"]
    extra = {"scene_name": args.scene_name} if args.scene_name else {}
    settings = _configure_settings(args.settings)  # inherited by the forked live processes
    if settings is not None:
        extra["analysis_settings"] = settings.public()
    run_live(args.deck, deck_args, Path(args.tables), names, args.table_every, args.crown_width_rm,
             extra, workers=args.workers)
    log.info("live run done: tables in %s", args.tables)
    return 0


def _configure_settings(text: str | None):
    """``--settings JSON``: the analysis settings of postproc/settings.py (None: the run's)."""
    from postproc.settings import configure

    return configure(text) if text else None


def _cmd_figures(args: argparse.Namespace) -> int:
    from postproc.plotting import make_figures

    written = make_figures(Path(args.tables_dir), Path(args.out), every=args.every)
    log.info("wrote %d figures in %s", len(written), args.out)
    return 0


def _cmd_checkpoint(args: argparse.Namespace) -> int:
    from postproc.io.checkpoint import prepare_run_dir
    from postproc.liggghts import deck_files

    decks = [Path(d) for d in args.decks] if args.decks else deck_files("decks")
    if not decks:
        raise FileNotFoundError("no deck files: pass --decks FILE... (or run from the project root, "
                                "where decks/ is)")
    deck_args = prepare_run_dir(Path(args.run_dir), Path(args.fallback), args.key, decks, args.live)
    print(" ".join(deck_args))
    return 0


def _cmd_collect(args: argparse.Namespace) -> int:
    import json

    from postproc.collect import collect, read_run, units_path

    runs = []
    for item in args.runs:
        if "::" in item:  # RUN_ID::SWEPT_JSON::SUMMARY_JSON (the explicit form)
            run_id, swept, summary = item.split("::")
            runs.append((run_id, json.loads(swept), Path(summary)))
        else:
            runs.append(read_run(Path(item)))
    table = collect(runs, Path(args.out))
    log.info("wrote %s (units: %s): %d runs", args.out, units_path(Path(args.out)), len(table))
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from postproc.scene import expand_runs, list_scenes, load_scene, read_yaml

    scene_dir = Path(args.scenes_dir)
    names = args.scenes or ([] if args.config else list_scenes(scene_dir))
    if not names and not args.config:
        raise SceneError(f"{scene_dir}: no scene files to validate (name a scene or a file, or "
                         "pass --scenes-dir)")
    for name in names:
        path = Path(name) if name.endswith((".yaml", ".yml")) else scene_dir / f"{name}.yaml"
        load_scene(path)
        log.info("%s: valid", path)
    if args.config:
        runs = expand_runs(read_yaml(Path(args.config)), args.config, scene_dir)
        log.info("%s: valid, %d run(s): %s", args.config, len(runs), ", ".join(r.run_id for r in runs))
    return 0


def _cmd_vtk(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from postproc.vtk import write_vtk

    def progress(iterable, total):
        return tqdm(iterable, total=total, unit="frame", desc="vtk", disable=args.quiet)

    files = write_vtk(Path(args.run_dir), Path(args.out), args.stride, not args.ascii,
                      args.crown_width_rm, args.allow_truncated, progress)
    log.info("wrote %d particle and contact frames, particles.pvd, contacts.pvd, crowns.vtp, "
             "walls.vtp in %s", len(files), args.out)
    return 0


def _cmd_ensemble(args: argparse.Namespace) -> int:
    from postproc.ensemble import ensemble
    from postproc.ensemble_plots import make_ensemble_figures

    summary = ensemble([Path(d) for d in args.tables_dirs], Path(args.out))
    log.info("ensemble of %d realisations: %s", summary["n_realisations"], args.out)
    if args.figures:
        for path in make_ensemble_figures(Path(args.out), Path(args.figures)):
            log.info("wrote %s", path)
    return 0


def _cmd_restitution(args: argparse.Namespace) -> int:
    from postproc.restitution import restitution
    from postproc.restitution_plots import make_restitution_figures

    table, quantiles = restitution([Path(d) for d in args.tables_dirs], Path(args.out))
    log.info("restitution of %d runs in %d conditions: %s", len(table), len(quantiles), args.out)
    if args.figures:
        for path in make_restitution_figures(Path(args.out), Path(args.figures), name=args.name or ""):
            log.info("wrote %s", path)
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    from postproc.render import render_run

    times = [float(t) for t in args.times.split(",") if t.strip()] if args.times else None
    written = render_run(Path(args.run_dir), Path(args.out), times=times, color=args.color,
                         tables_dir=Path(args.tables) if args.tables else None,
                         movie=args.movie, movie_frames=args.movie_frames,
                         window_size=(args.width, args.height),
                         crown_width_rm=args.crown_width_rm, value_max=args.vmax)
    for path in written:
        log.info("wrote %s", path)
    return 0


def _add_run_reading_args(parser: argparse.ArgumentParser, out_help: str) -> None:
    """Arguments shared by the commands that stream a run folder's dumps (analyse, vtk)."""
    parser.add_argument("run_dir", help="run folder with run.json and the dumps")
    parser.add_argument("--out", required=True, help=out_help)
    parser.add_argument("--crown-width-rm", type=float, default=None,
                        help="crown width in Rm (default: the run's scene key crowns.width_rm, else 6)")
    parser.add_argument("--allow-truncated", action="store_true",
                        help="read only the complete frames of a truncated dump")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser with every sub-command."""
    # -v is accepted before or after the sub-command: every sub-parser has it too
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                        help="debug logging")
    parser = argparse.ArgumentParser(prog="postproc", description=__doc__.splitlines()[0],
                                     parents=[common])
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    _add = sub.add_parser

    def add_parser(name, **kwargs):
        return _add(name, parents=[common], **kwargs)

    sub.add_parser = add_parser  # type: ignore[method-assign]

    prov = sub.add_parser("provenance", help="write RUN_DIR/run.json (parameters, dt, versions)")
    prov.add_argument("run_dir", help="folder a deck wrote (its OUT variable)")
    prov.add_argument("--scene", help="scene YAML file to record")
    prov.add_argument("--scene-name", help="scene name to record")
    prov.set_defaults(func=_cmd_provenance)

    ana = sub.add_parser("analyse", help="analyse a finished run into tables (one pass)")
    _add_run_reading_args(ana, "tables folder")
    ana.add_argument("--analyses", default=",".join(REGISTRY),
                     help=f"comma-separated analyses, among: {', '.join(REGISTRY)} (default: all)")
    ana.add_argument("--settings", default=None,
                     help="analysis settings as JSON, e.g. '{\"crowns\": \"distance\"}' (keys of the "
                             "scene's analysis: section, postproc/settings.py; default: the run's "
                             "scene, else the defaults)")
    ana.set_defaults(func=_cmd_analyse)

    liv = sub.add_parser("live", help="run the impact deck in-process and analyse every step "
                                       "(no per-step files): run folder, run.json and tables")
    liv.add_argument("--tables", required=True, help="tables folder")
    liv.add_argument("--deck", default="decks/impact.lig", help="impact deck (decks/impact.lig)")
    liv.add_argument("--analyses", default=",".join(REGISTRY),
                     help=f"comma-separated analyses, among: {', '.join(REGISTRY)} (default: all)")
    liv.add_argument("--table-every", type=int, required=True,
                     help="steps between table rows (events, spring source and KE peaks are "
                          "accumulated at every step)")
    liv.add_argument("--crown-width-rm", type=float, default=None, help="crown width in Rm (6)")
    liv.add_argument("--scene-name", help="scene name to record in run.json")
    liv.add_argument("--settings", default=None,
                     help="analysis settings as JSON, e.g. '{\"crowns\": \"distance\"}' (keys of the "
                             "scene's analysis: section, postproc/settings.py; default: the run's "
                             "scene, else the defaults)")
    liv.add_argument("--workers", type=int, choices=(1, 2), default=2,
                     help="2: LIGGGHTS and the analyses in two processes, side by side on two "
                          "cores (default); 1: one process, taking turns")
    liv.add_argument("deck_args", nargs=argparse.REMAINDER,
                     help="-- -var OUT FOLDER -var NAME VALUE ... (the deck's variables)")
    liv.set_defaults(func=_cmd_live)

    fig = sub.add_parser("figures", help="the paper's figures from a tables folder")
    fig.add_argument("tables_dir", help="folder written by `postproc analyse`")
    fig.add_argument("--out", required=True, help="figures folder")
    fig.add_argument("--every", action="store_true",
                     help="write every figure (postproc.plotting.FIGURES), one with nothing to draw "
                          "in this sample with a note (the workflow's figures are named targets)")
    fig.set_defaults(func=_cmd_figures)

    ckp = sub.add_parser("checkpoint", help="prepare an impact folder (resume or fresh start); "
                                             "prints the deck's -var arguments")
    ckp.add_argument("run_dir", help="the impact deck's OUT folder")
    ckp.add_argument("--fallback", required=True, help="deposit restart for a fresh start")
    ckp.add_argument("--key", default="", help="the other deck arguments, as one word: --key='-var A 1 ...'; "
                                               "a resume needs the same")
    ckp.add_argument("--live", action="store_true",
                     help="a live run: resume only where the analysis state was saved too")
    ckp.add_argument("--decks", nargs="+", help="the deck files of the run; a resume needs them "
                                                "unchanged (default: every .lig under ./decks)")
    ckp.set_defaults(func=_cmd_checkpoint)

    col = sub.add_parser("collect", help="collect run summaries (a sweep) into one CSV and its units")
    col.add_argument("runs", nargs="+", metavar="RUN_DIR",
                     help="a run's impact folder (results/<run>/impact, with run.json) or its "
                          "results/<run> folder; swept keys from its key=value folders, numbers "
                          "from its tables/summary.json (or RUN_ID::SWEPT_JSON::SUMMARY_JSON)")
    col.add_argument("--out", required=True, help="CSV file")
    col.set_defaults(func=_cmd_collect)

    ens = sub.add_parser("ensemble", help="statistics over an ensemble's realisations (tables, summary, figures)")
    ens.add_argument("tables_dirs", nargs="+", metavar="TABLES_DIR",
                     help="each realisation's tables folder (results/<run>/tables)")
    ens.add_argument("--out", required=True, help="ensemble folder (results/SCENE/ensemble)")
    ens.add_argument("--figures", help="also draw the figures (mean and 5-95 %% band) into this folder")
    ens.set_defaults(func=_cmd_ensemble)

    rst = sub.add_parser("restitution", help="rebound statistics (restitution coefficients, rebound angle, "
                                             "outcomes) per incidence condition of a family of runs")
    rst.add_argument("tables_dirs", nargs="+", metavar="TABLES_DIR",
                     help="each run's tables folder (results/<run>/tables, impact/run.json beside it)")
    rst.add_argument("--out", required=True, help="folder of restitution.csv and restitution_quantiles.csv")
    rst.add_argument("--figures", help="also draw the histograms, bands and outcome shares into this folder")
    rst.add_argument("--name", help="name written on the figures (default: the --out folder)")
    rst.set_defaults(func=_cmd_restitution)

    val = sub.add_parser("validate", help="validate scene files and a workflow config")
    val.add_argument("scenes", nargs="*", help="scene names or YAML files (default: every scene of "
                                               "--scenes-dir)")
    val.add_argument("--scenes-dir", default="workflows/scenes",
                     help="folder of the scene files (workflows/scenes)")
    val.add_argument("--config", help="workflow config YAML (scenes, sweeps)")
    val.set_defaults(func=_cmd_validate)

    vtk = sub.add_parser("vtk", help="ParaView time series of particles, contacts, crowns, walls")
    _add_run_reading_args(vtk, "VTK folder")
    vtk.add_argument("--stride", type=int, default=1, help="write every k-th dump frame (1)")
    vtk.add_argument("--ascii", action="store_true", help="XML ASCII instead of compressed binary")
    vtk.set_defaults(func=_cmd_vtk)

    ren = sub.add_parser("render", help="off-screen PNG snapshots (particles, force chains, crowns)")
    ren.add_argument("run_dir", help="run folder with run.json and the dumps")
    ren.add_argument("--out", required=True, help="pictures folder")
    ren.add_argument("--times", help="comma-separated times in s (default: first frame, KE peak "
                                     "of crown 1, last frame)")
    ren.add_argument("--color", choices=("speed", "ek"), default="speed",
                     help="particle colour: speed [m/s] or kinetic energy [J] (log)")
    ren.add_argument("--vmax", type=float, default=None,
                     help="top of the grains' colour range (default: 5 m/s for speed, the same in "
                          "every run; for ek the decade above the largest value); faster grains "
                          "in orange")
    ren.add_argument("--tables", help="tables folder (crowns.parquet) for the KE peak of crown 1")
    ren.add_argument("--movie", choices=("gif",), help="also an animated GIF (Pillow)")
    ren.add_argument("--movie-frames", type=int, default=60, help="GIF frames (60)")
    ren.add_argument("--width", type=int, default=1200, help="image width in pixels (1200)")
    ren.add_argument("--height", type=int, default=700, help="image height in pixels (700)")
    ren.add_argument("--crown-width-rm", type=float, default=None,
                     help="crown width in Rm (default: the run's scene key crowns.width_rm, else 6)")
    ren.set_defaults(func=_cmd_render)

    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``postproc`` console script."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if getattr(args, "verbose", False) else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except (RunInfoError, SceneError, LiveError, FileNotFoundError, ValueError, KeyError) as exc:
        # errors are for people: one line, no traceback
        print(f"postproc {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a full disk, a permission: one line naming the path
        where = exc.filename or "(no path)"
        print(f"postproc {args.command}: error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

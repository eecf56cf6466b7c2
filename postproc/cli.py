"""Command line: ``postproc <command> ...`` (also ``python -m postproc``).

Commands
--------
provenance RUN_DIR      write RUN_DIR/run.json after a successful LIGGGHTS run
analyse RUN_DIR         one pass over the dumps -> crowns/sample/projectile tables + summary.json
figures TABLES_DIR      the paper's figures from the tables
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import yaml

from postproc.io.runinfo import RunInfoError, write_run_json

log = logging.getLogger("postproc")


def _cmd_provenance(args: argparse.Namespace) -> int:
    scene = yaml.safe_load(Path(args.scene).read_text()) if args.scene else None
    extra = {"scene_name": args.scene_name} if args.scene_name else None
    write_run_json(Path(args.run_dir), scene=scene, extra=extra)
    return 0


def _cmd_analyse(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from postproc.pipeline import analyse

    names = [a.strip() for a in args.analyses.split(",") if a.strip()]

    def progress(iterable, total):
        return tqdm(iterable, total=total, unit="frame", desc="analyse", disable=args.quiet)

    written = analyse(Path(args.run_dir), Path(args.out), names, args.crown_width_rm,
                      args.allow_truncated, progress)
    for name, path in written.items():
        log.info("wrote %s: %s", name, path)
    return 0


def _cmd_figures(args: argparse.Namespace) -> int:
    from postproc.plotting import make_figures

    written = make_figures(Path(args.tables_dir), Path(args.out))
    log.info("wrote %d figures in %s", len(written), args.out)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser with every sub-command."""
    parser = argparse.ArgumentParser(prog="postproc", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)

    prov = sub.add_parser("provenance", help="write RUN_DIR/run.json (parameters, dt, versions)")
    prov.add_argument("run_dir", help="folder a deck wrote (its OUT variable)")
    prov.add_argument("--scene", help="scene YAML file to record")
    prov.add_argument("--scene-name", help="scene name to record")
    prov.set_defaults(func=_cmd_provenance)

    ana = sub.add_parser("analyse", help="analyse a finished run into tables (one pass)")
    ana.add_argument("run_dir", help="run folder with run.json and the dumps")
    ana.add_argument("--out", required=True, help="tables folder")
    ana.add_argument("--analyses", default="energies,coordination,networks,events,projectile",
                     help="comma-separated analyses (default: all)")
    ana.add_argument("--crown-width-rm", type=float, default=6.0, help="crown width in RM (6)")
    ana.add_argument("--allow-truncated", action="store_true",
                     help="read only the complete frames of a truncated dump")
    ana.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    ana.set_defaults(func=_cmd_analyse)

    fig = sub.add_parser("figures", help="the paper's figures from a tables folder")
    fig.add_argument("tables_dir", help="folder written by `postproc analyse`")
    fig.add_argument("--out", required=True, help="figures folder")
    fig.set_defaults(func=_cmd_figures)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``postproc`` console script."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except (RunInfoError, FileNotFoundError, ValueError, KeyError) as exc:
        # errors are for people: one line, no traceback
        print(f"postproc {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

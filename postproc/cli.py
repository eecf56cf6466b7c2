"""Command line: ``postproc <command> ...`` (also ``python -m postproc``).

Commands
--------
provenance RUN_DIR      write RUN_DIR/run.json after a successful LIGGGHTS run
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
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``postproc`` console script."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except (RunInfoError, FileNotFoundError, ValueError) as exc:
        # errors are for people: one line, no traceback
        print(f"postproc {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

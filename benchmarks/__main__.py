"""Performance benchmark (issue 7): every figure beside its baseline, measured in the same run.

``python benchmarks [--quick]`` (``make bench``, ``make bench-quick``) writes
``docs/benchmarks.md`` and ``docs/benchmarks.json``. Medians over repeats, spread = min..max.
Targets are printed, never asserted.

Sections
--------
P2 throughput  parsers (compiled vs pandas per frame vs pandas one-shot read) on the paper
               scene's dumps; end to end ``analyse`` (parse + every analysis) with each parser on
               the paper dumps and on a large synthetic dump; per-stage profile.
               Target: >= 3 M contact rows/s on one core end to end.
P3 memory      peak resident memory of ``analyse`` (child process) on a synthetic dump of
               >= 10 GB (--quick: 1 GB) written in a temp folder and deleted afterwards, beside a
               1/10 size one. Target: <= 600 MB whatever the number of frames.
P1 overhead    LIGGGHTS paper impact from the paper deposit, T_END 0.5 s (--quick 0.1 s):
               dump-free vs particle dump only vs contact dump only vs the default outputs
               (+ provenance + analyse). Target: full <= 1.3 x dump-free.
P4 scale-out   2 MPI ranks vs 1 (default outputs). Target >= 1.7 x on an idle machine.
P5 sweeps      N impacts on one deposit: N/2 pairs of parallel 1-rank runs vs N sequential
               2-rank runs.
P6 live        ``postproc live`` (every step analysed in-process; 2 workers and 1) vs the
               dump-free LIGGGHTS run, paper scene, T_END 3 s (--quick 0.2 s). Target <= 2.0 x.

``--only`` runs some sections; the others are kept from the previous docs/benchmarks.json
(their own date is kept with them).

Synthetic dump: the paper frames tiled ``--tiles`` times side by side (ids offset per tile,
x shifted by the box width, only the centre tile keeps the projectile, side walls off), a few
consecutive source frames played forth and back with increasing steps (so the energy budget
stays consistent and the pipeline's stability check accepts it): the same text layout and
number formats as the decks.

One module per target (p1_overhead ... p5_sweep), the synthetic dumps (synthetic), shared
helpers (helpers) and the report (report); this file is the command line.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling modules, however started

from helpers import PAPER_DEPOSIT, PAPER_RUN, REPO, Impact, loadavg, log  # noqa: E402
from p1_overhead import bench_overhead  # noqa: E402
from p2_throughput import bench_end_to_end, bench_parsers  # noqa: E402
from p3_memory import bench_memory  # noqa: E402
from p4_mpi import bench_mpi  # noqa: E402
from p5_sweep import bench_sweep  # noqa: E402
from p6_live import bench_live  # noqa: E402
from report import _met, environment, targets, write_report  # noqa: E402
from synthetic import write_synthetic  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python benchmarks", description=__doc__.splitlines()[0])
    add_arguments(p)
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="a few minutes: fewer repeats, smaller sizes")
    p.add_argument("--paper", type=Path, default=PAPER_RUN, help="paper impact run folder")
    p.add_argument("--out", type=Path, default=REPO / "docs", help="report folder (docs)")
    p.add_argument("--tmp", type=Path, default=None, help="scratch folder (default: system temp)")
    p.add_argument("--only", default="p2,p3,p1,p4,p5,p6", help="sections to run (comma-separated)")
    p.add_argument("--live-t-end", type=float, default=None, help="P6 end time (3.0 s; quick 0.2)")
    p.add_argument("--live-repeats", type=int, default=None, help="P6 repeats (2; quick 1)")
    p.add_argument("--big-gb", type=float, default=None, help="P3 synthetic size (10; quick 1)")
    p.add_argument("--tiles", type=int, default=8, help="paper copies per synthetic frame (8)")
    p.add_argument("--deposit", type=Path, default=PAPER_DEPOSIT,
                   help="deposit restart of the LIGGGHTS benchmarks P1, P4, P5 (the paper's)")
    p.add_argument("--scene", default="paper",
                   help="scene whose impact variables P1, P4, P5 run (paper; must match --deposit)")


def run(args: argparse.Namespace) -> int:
    only = {s.strip() for s in args.only.split(",")}
    quick = args.quick
    rep = 1 if quick else 3
    t_end = 0.1 if quick else 0.5
    big_gb = args.big_gb if args.big_gb is not None else (1.0 if quick else 10.0)
    Impact.scene, Impact.deposit = args.scene, args.deposit.resolve()
    res: dict[str, Any] = {"environment": environment(args)}
    tmp_root = Path(tempfile.mkdtemp(prefix="postproc_bench_", dir=args.tmp))
    t0 = time.perf_counter()
    try:
        if "p2" in only:
            if not (args.paper / "run.json").is_file():
                log(f"P2: {args.paper}/run.json missing: waiting for the paper run ...")
                while not (args.paper / "run.json").is_file():
                    time.sleep(10)
            snap = tmp_root / "paper"  # a stable copy: the workflow may rewrite the run folder
            snap.mkdir()
            for f in ("run.json", "particles.dump", "contacts.dump", "projectile.txt"):
                if (args.paper / f).is_file():
                    shutil.copy2(args.paper / f, snap / f)
            res["p2_parsers"] = bench_parsers(snap, rep)
            res["p2_paper"] = bench_end_to_end(snap, rep, "paper", pandas_repeats=max(1, rep - 1))
            syn = tmp_root / "synthetic_p2"
            gen = write_synthetic(snap, syn, args.tiles, (0.5 if quick else 2.0) * 1e9)
            log(f"P2 synthetic: {gen['frames']} frames, {gen['bytes'] / 1e9:.1f} GB "
                f"in {gen['seconds']:.0f} s")
            res["p2_synthetic"] = bench_end_to_end(syn, rep if not quick else 1, "synthetic",
                                                   pandas_repeats=1)
            res["p2_synthetic"]["generated"] = gen
            shutil.rmtree(syn, ignore_errors=True)
        if "p3" in only:
            src = tmp_root / "paper" if (tmp_root / "paper").is_dir() else args.paper
            res["p3_memory"] = bench_memory(src, tmp_root, big_gb, args.tiles)
        shutil.rmtree(tmp_root / "paper", ignore_errors=True)
        needs_deposit = only & {"p1", "p4", "p5", "p6"}
        if needs_deposit and not Impact.deposit.is_file():
            log(f"{Impact.deposit} missing: P1/P4/P5 skipped")
            needs_deposit = set()
        if "p1" in needs_deposit:
            res["p1_overhead"] = bench_overhead(tmp_root, t_end, rep)
        if "p4" in needs_deposit:
            res["p4_mpi"] = bench_mpi(tmp_root, t_end, 1 if quick else 2)
        if "p5" in needs_deposit:
            res["p5_sweep"] = bench_sweep(tmp_root, t_end, 2 if quick else 4)
        if "p6" in needs_deposit:
            live_t_end = args.live_t_end or (0.2 if quick else 3.0)
            res["p6_live"] = bench_live(tmp_root, live_t_end, args.live_repeats or (1 if quick else 2),
                                        (live_t_end / 4, live_t_end))
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    res["environment"]["loadavg_end"] = loadavg()
    res["environment"]["bench_seconds"] = time.perf_counter() - t0
    _keep_previous_sections(res, args.out / "benchmarks.json")
    res["targets"] = targets(res)
    write_report(res, args.out)
    for row in res["targets"].values():
        print(f"{row['target']}: {row['measured']} [baseline: {row['baseline']}] -> {_met(row['ok'])}")
    log(f"wrote {args.out / 'benchmarks.md'} and benchmarks.json in {time.perf_counter() - t0:.0f} s")
    return 0


def _keep_previous_sections(res: dict[str, Any], previous: Path) -> None:
    """Sections not run this time are taken from the previous report, with its date."""
    import json

    if not previous.is_file():
        return
    old = json.loads(previous.read_text())
    kept = []
    for key, value in old.items():
        if key.startswith("p") and key not in res:
            res[key] = value
            kept.append(key)
    if kept:
        date = old.get("environment", {}).get("date_utc", "an earlier run")
        res["environment"]["kept_sections"] = {k: old.get("environment", {}).get("kept_sections", {}).get(k, date)
                                               for k in kept}


def main(argv: list[str] | None = None) -> int:
    return run(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())

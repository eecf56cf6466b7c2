"""Shared helpers of the benchmarks: paths, timing, statistics, the analyse and LIGGGHTS calls.

The benchmarks live in the repository (``benchmarks/``) and find it from their own location.
Every LIGGGHTS command is built by :func:`postproc.liggghts.liggghts_argv`; every run is
opened with :meth:`postproc.run.Run.open`.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
SCENE_DIR = REPO / "workflows" / "scenes"
PAPER_RUN = REPO / "results" / "paper" / "impact"


def scene_deposit(scene: str) -> Path:
    """The workflow's deposit of a scene: results/_deposits/<hash of its sample>/deposit.restart."""
    from postproc.scene import deposit_key, load_scene

    return REPO / "results" / "_deposits" / deposit_key(load_scene(SCENE_DIR / f"{scene}.yaml")) / "deposit.restart"


PAPER_DEPOSIT = scene_deposit("paper")
IMPACT_DECK = "decks/impact.lig"  # relative to the folder LIGGGHTS runs in (its includes are)

TARGETS = {"p2_mrows_per_s": 3.0, "p3_peak_mb": 600.0, "p1_ratio": 1.3, "p4_speedup": 1.7}

NO_DUMPS = {"DUMP_PARTICLES": 0, "DUMP_CONTACTS": 0, "CHECKPOINT": 0}


def log(msg: str) -> None:
    print(f"[bench {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def stats(values: list[float]) -> dict[str, Any]:
    """Median and spread of repeated measurements."""
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "n": len(values), "values": values}


def timed(fn: Callable[[], Any], repeats: int) -> tuple[dict[str, Any], dict[str, Any], Any]:
    """(wall stats, cpu stats, last result) of ``fn`` over ``repeats`` calls."""
    walls, cpus, out = [], [], None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return stats(walls), stats(cpus), out


def fmt_s(s: dict[str, Any], unit: str = "s", scale: float = 1.0, digits: int = 2) -> str:
    if s["n"] == 1:
        return f"{s['median'] * scale:.{digits}f} {unit}"
    return (f"{s['median'] * scale:.{digits}f} {unit} "
            f"({s['min'] * scale:.{digits}f}..{s['max'] * scale:.{digits}f}, n={s['n']})")


def loadavg() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def dump_rows(path: Path, columns) -> tuple[int, int]:
    """(frames, total rows) of a dump from its index."""
    from postproc.io.dump import DumpReader

    r = DumpReader(path, columns)
    return len(r), int(sum(h.count for h in r._headers))


def analyse_once(run: Path, parser: str) -> None:
    """One ``postproc analyse`` pass (the package's own function) with the given parser."""
    from postproc.pipeline import analyse

    old = os.environ.get("POSTPROC_PARSER")
    os.environ["POSTPROC_PARSER"] = parser
    try:
        with tempfile.TemporaryDirectory(prefix="bench_tables_") as d:
            analyse(run, Path(d))
    finally:
        if old is None:
            os.environ.pop("POSTPROC_PARSER", None)
        else:
            os.environ["POSTPROC_PARSER"] = old


# ------------------------------------------------------------------ LIGGGHTS runs
class Impact:
    """The impact the LIGGGHTS benchmarks (P1, P4, P5) run: a scene's impact variables from a
    deposit restart, with a shorter T_END."""

    scene = "paper"
    deposit = PAPER_DEPOSIT


def impact_vars(t_end: float) -> dict[str, Any]:
    from postproc.scene import impact_vars as scene_impact_vars
    from postproc.scene import load_scene

    v = dict(scene_impact_vars(load_scene(SCENE_DIR / f"{Impact.scene}.yaml")))
    v["T_END"] = t_end
    return v


def liggghts(out: Path, variables: dict[str, Any], ranks: int = 1, extra: dict | None = None,
             cwd: Path = REPO) -> subprocess.Popen:
    """Start the impact deck in ``cwd`` (the one command builder of postproc.liggghts)."""
    from postproc.liggghts import liggghts_argv

    out.mkdir(parents=True, exist_ok=True)
    v = {"DEPOSIT": str(Impact.deposit), **variables, **(extra or {})}
    cmd = liggghts_argv(IMPACT_DECK, v, out=out, ranks=ranks)
    return subprocess.Popen(cmd, cwd=cwd, stdout=(out / "liggghts.log").open("w"),
                            stderr=subprocess.STDOUT)


def run_liggghts(out: Path, variables: dict[str, Any], ranks: int = 1, extra: dict | None = None,
                 cwd: Path = REPO) -> float:
    t = time.perf_counter()
    p = liggghts(out, variables, ranks, extra, cwd)
    if p.wait():
        raise RuntimeError(f"liggghts failed in {out}: see {out / 'liggghts.log'}")
    return time.perf_counter() - t

"""P6: the live mode (every step analysed in-process) against the dump-free LIGGGHTS loop.

The paper impact from the paper deposit, one rank, configurations interleaved per repeat:

* ``dump-free``: ``liggghts -in decks/impact.lig`` with no dump, no checkpoint (the baseline);
* ``live, 2 workers``: ``postproc live`` with the paper scene's analyses, LIGGGHTS in one
  process and the analyses in another, side by side on the two cores (the default);
* ``live, 1 worker``: the same in one process, LIGGGHTS and the analyses taking turns.

Each live run also reports the time spent inside LIGGGHTS (steps plus the filling of the contact
list that the analyses read, ``live_liggghts_s`` of run.json): over the dump-free loop time it
is the floor of the live mode, whatever the analyses cost. Peak memory is the largest VmHWM of
the child processes, measured at two end times to show it does not grow with the steps.
Target: live <= 2.0 x dump-free (issue 11).
"""

from __future__ import annotations

import json
import re
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from helpers import NO_DUMPS, REPO, Impact, impact_vars, loadavg, log, run_liggghts, stats

TARGET = 2.0
_LOOP = re.compile(r"^Loop time of ([0-9.eE+-]+) on", re.M)


def _analyses() -> str:
    from postproc.scene import load_scene, table_analyses

    return ",".join(table_analyses(load_scene(REPO / "workflows" / "scenes" / f"{Impact.scene}.yaml")))


def run_live(out: Path, tables: Path, variables: dict[str, Any], workers: int) -> dict[str, Any]:
    """One ``postproc live`` run; wall time, its run.json timings and the children's peak RSS."""
    shutil.rmtree(out, ignore_errors=True)
    shutil.rmtree(tables, ignore_errors=True)
    cmd = [sys.executable, "-m", "postproc", "live", "--tables", str(tables), "--analyses",
           _analyses(), "--table-every", "100", "--workers", str(workers), "--",
           "-var", "OUT", str(out), "-var", "DEPOSIT", str(Impact.deposit)]
    for name, value in variables.items():
        cmd += ["-var", name, str(value)]
    t0 = time.perf_counter()
    with (out.parent / f"{out.name}.log").open("w") as log_file:
        proc = subprocess.run(cmd, cwd=REPO, stdout=log_file, stderr=subprocess.STDOUT)
    wall = time.perf_counter() - t0
    if proc.returncode:
        raise RuntimeError(f"postproc live failed: see {out.parent / f'{out.name}.log'}")
    info = json.loads((out / "run.json").read_text())
    # ru_maxrss of the grandchildren is folded into their parent (postproc live) on wait
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return {"wall": wall, "liggghts_s": info["live_liggghts_s"], "n_steps": info["params"]["n_steps"],
            "peak_rss_mb_children_so_far": peak_kb / 1024}


def _peak_of_one(out: Path, tables: Path, variables: dict[str, Any], workers: int) -> float:
    """Peak RSS (MB) of one live run, measured in a fresh process (VmHWM of its children)."""
    code = ("import resource, sys, json; sys.path.insert(0, 'benchmarks'); "
            "from p6_live import run_live; from helpers import Impact; from pathlib import Path; "
            f"Impact.deposit = Path({str(Impact.deposit)!r}); Impact.scene = {Impact.scene!r}; "
            f"run_live(Path({str(out)!r}), Path({str(tables)!r}), {variables!r}, {workers}); "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                          check=True)
    return int(proc.stdout.strip().splitlines()[-1]) / 1024


def bench_live(tmp: Path, t_end: float, repeats: int, memory_t_ends: tuple[float, float]) -> dict[str, Any]:
    base = {**impact_vars(t_end), **NO_DUMPS}
    runs: dict[str, list[float]] = {"dump-free": [], "live, 2 workers": [], "live, 1 worker": []}
    loop, inside = [], {"live, 2 workers": [], "live, 1 worker": []}
    n_steps = None
    load = [loadavg()]
    for k in range(repeats):
        log(f"P6 repeat {k + 1}/{repeats} (T_END {t_end} s)")
        out = tmp / "p6_dumpfree"
        shutil.rmtree(out, ignore_errors=True)
        runs["dump-free"].append(run_liggghts(out, base))
        loop.append(sum(float(t) for t in _LOOP.findall((out / "log.liggghts").read_text())))
        for workers, name in ((2, "live, 2 workers"), (1, "live, 1 worker")):
            r = run_live(tmp / f"p6_live{workers}", tmp / f"p6_tables{workers}", base, workers)
            runs[name].append(r["wall"])
            inside[name].append(r["liggghts_s"])
            n_steps = r["n_steps"]
        load.append(loadavg())
    res: dict[str, Any] = {"t_end": t_end, "n_steps": n_steps, "analyses": _analyses(), "scene": Impact.scene,
                           "loadavg": load, "runs": {k: stats(v) for k, v in runs.items()},
                           "dumpfree_loop": stats(loop),
                           "inside_liggghts": {k: stats(v) for k, v in inside.items()}}
    ref = res["runs"]["dump-free"]["median"]
    res["ratio"] = {k: v["median"] / ref for k, v in res["runs"].items()}
    res["floor"] = {k: v["median"] / res["dumpfree_loop"]["median"] for k, v in res["inside_liggghts"].items()}
    memory = {}
    for te in memory_t_ends:
        v = {**impact_vars(te), **NO_DUMPS}
        memory[str(te)] = _peak_of_one(tmp / "p6_mem", tmp / "p6_mem_tables", v, 2)
    res["peak_rss_mb"] = memory
    res["target"] = TARGET
    return res


def report_lines(p6: dict[str, Any]) -> list[str]:
    """The P6 section of docs/benchmarks.md."""
    from helpers import fmt_s

    ref = p6["runs"]["dump-free"]
    L = ["## P6 live mode (every step analysed) vs the dump-free loop", "",
         f"Scene `{p6.get('scene', 'paper')}` from its deposit, T_END {p6['t_end']} s ({p6['n_steps']} steps), one "
         f"LIGGGHTS rank, analyses {p6['analyses']}, table rows every 100 steps; configurations "
         f"interleaved per repeat; load averages {p6['loadavg'][0]} .. {p6['loadavg'][-1]}.", "",
         "| configuration | wall | vs dump-free | inside LIGGGHTS (steps + contact filling) | that / dump-free loop |",
         "|---|---|---|---|---|"]
    L.append(f"| LIGGGHTS, dump-free (`liggghts -in`) | {fmt_s(ref)} | x1.00 | "
             f"loop {fmt_s(p6['dumpfree_loop'])} | x1.00 |")
    for name in ("live, 2 workers", "live, 1 worker"):
        L.append(f"| `postproc live`, {name.split(', ')[1]} | {fmt_s(p6['runs'][name])} | "
                 f"**x{p6['ratio'][name]:.2f}** | {fmt_s(p6['inside_liggghts'][name])} | "
                 f"x{p6['floor'][name]:.2f} |")
    mem = ", ".join(f"{v:.0f} MB at T_END {k} s" for k, v in p6["peak_rss_mb"].items())
    L += ["", f"Peak memory of a live run (largest child VmHWM): {mem}.", "",
          "The floor: a step plus the filling of the contact list the analyses read is already "
          f"x{min(p6['floor'].values()):.2f} the dump-free loop; with two workers the analyses of "
          "step k run while LIGGGHTS computes step k+1, so the wall time is that of the slower "
          "side.", ""]
    return L


def target_row(p6: dict[str, Any]) -> dict[str, Any]:
    r2 = p6["ratio"]["live, 2 workers"]
    return {"target": f"P6 live mode <= {TARGET} x dump-free ({p6.get('scene', 'paper')}, T_END {p6['t_end']} s)",
            "measured": f"x{r2:.2f} with 2 workers, x{p6['ratio']['live, 1 worker']:.2f} with 1 "
                        f"(floor x{min(p6['floor'].values()):.2f})",
            "baseline": f"dump-free {p6['runs']['dump-free']['median']:.1f} s",
            "ok": r2 <= TARGET}

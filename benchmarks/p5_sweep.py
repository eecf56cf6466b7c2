"""P5 sweeps: N impacts on one deposit, N/2 pairs of parallel 1-rank runs vs N sequential
2-rank runs."""

from __future__ import annotations

import shutil
import time
from pathlib import Path
from typing import Any

from helpers import impact_vars, liggghts, loadavg, log, run_liggghts


def bench_sweep(tmp: Path, t_end: float, n: int) -> dict[str, Any]:
    if shutil.which("mpirun") is None:
        return {"skipped": "mpirun not found"}
    base = impact_vars(t_end)
    speeds = [float(base.get("V", 20)) + 2.5 * i for i in range(n)]
    res: dict[str, Any] = {"t_end": t_end, "n_impacts": n, "V": speeds, "loadavg_before": loadavg()}
    t = time.perf_counter()
    for i in range(0, n, 2):  # pairs of concurrent 1-rank runs
        procs = [liggghts(tmp / f"p5a_{j}", dict(base, V=speeds[j])) for j in range(i, min(i + 2, n))]
        if any(p.wait() for p in procs):
            raise RuntimeError("sweep run failed")
    res["parallel 1-rank runs"] = time.perf_counter() - t
    res["loadavg_mid"] = loadavg()
    t = time.perf_counter()
    for j in range(n):
        run_liggghts(tmp / f"p5b_{j}", dict(base, V=speeds[j]), ranks=2)
    res["sequential 2-rank runs"] = time.perf_counter() - t
    for p in tmp.glob("p5*"):
        shutil.rmtree(p, ignore_errors=True)
    res["faster"] = min(("parallel 1-rank runs", "sequential 2-rank runs"), key=lambda k: res[k])
    log(f"P5 {n} impacts: parallel 1-rank {res['parallel 1-rank runs']:.1f} s, "
        f"sequential 2-rank {res['sequential 2-rank runs']:.1f} s")
    return res


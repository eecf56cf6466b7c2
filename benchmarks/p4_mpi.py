"""P4 scale-out: 2 MPI ranks vs 1, with the default outputs and dump-free."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

from helpers import NO_DUMPS, impact_vars, loadavg, log, run_liggghts, stats


def bench_mpi(tmp: Path, t_end: float, repeats: int) -> dict[str, Any]:
    if shutil.which("mpirun") is None:
        return {"skipped": "mpirun not found (apt-get install -y --no-install-recommends openmpi-bin)"}
    v = impact_vars(t_end)
    res: dict[str, Any] = {"t_end": t_end, "nproc": os.cpu_count()}
    for label, extra in (("default outputs", {}), ("dump-free", NO_DUMPS)):
        times = {1: [], 2: []}
        loads = []
        for r in range(repeats):
            for ranks in (1, 2):
                out = tmp / f"p4_{ranks}_{r}"
                loads.append(loadavg())
                times[ranks].append(run_liggghts(out, v, ranks, extra))
                shutil.rmtree(out, ignore_errors=True)
        s1, s2 = stats(times[1]), stats(times[2])
        res[label] = {"1 rank": s1, "2 ranks": s2, "speedup": s1["median"] / s2["median"],
                      "loadavg": loads}
        log(f"P4 {label}: 1 rank {s1['median']:.1f} s, 2 ranks {s2['median']:.1f} s, "
            f"x{res[label]['speedup']:.2f} (load {loads})")
    return res


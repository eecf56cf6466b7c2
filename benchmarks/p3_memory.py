"""P3 memory: peak resident memory of ``analyse`` in a child process on a large synthetic dump,
beside a 1/10 size one."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from helpers import dump_rows, log
from synthetic import write_synthetic

CHILD = r"""
import json, resource, sys, time, os
from pathlib import Path
t0 = time.perf_counter(); c0 = time.process_time()
from postproc.pipeline import analyse
analyse(Path(sys.argv[1]), Path(sys.argv[2]))
# VmHWM: peak resident set of this process image. (ru_maxrss is not usable here: Linux folds
# the parent's peak into it at exec.)
hwm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM:"))
print(json.dumps({"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0,
                  "peak_rss_mb": hwm / 1024}))
"""


def analyse_child(run: Path, parser: str = "auto") -> dict[str, Any]:
    """analyse in a fresh process: its peak resident memory (VmHWM) and times."""
    with tempfile.TemporaryDirectory(prefix="bench_tables_") as d:
        env = dict(os.environ, POSTPROC_PARSER=parser)
        r = subprocess.run([sys.executable, "-c", CHILD, str(run), d], capture_output=True,
                           text=True, env=env)
        if r.returncode:
            raise RuntimeError(f"analyse child failed: {r.stderr[-2000:]}")
        return json.loads(r.stdout.strip().splitlines()[-1])


def bench_memory(src: Path, tmp: Path, big_gb: float, tiles: int) -> dict[str, Any]:
    from postproc.io.contract import CONTACT_COLUMNS

    free = shutil.disk_usage(tmp).free / 1e9
    res: dict[str, Any] = {"free_disk_gb": round(free, 1), "requested_gb": big_gb}
    if free < 30 and big_gb > 1:
        big_gb = max(1.0, min(big_gb, free - 5))
        res["note"] = f"less than 30 GB free: used {big_gb:.1f} GB"
    res["runs"] = []
    for gb in (big_gb / 10, big_gb):
        d = tmp / f"synthetic_{gb:.1f}gb"
        try:
            gen = write_synthetic(src, d, tiles, gb * 1e9)
            _, rows = dump_rows(d / "contacts.dump", CONTACT_COLUMNS)
            log(f"P3 synthetic {gb:.1f} GB written: {gen['frames']} frames in {gen['seconds']:.0f} s")
            child = analyse_child(d)
            child.update(gen)
            child["contact_rows"] = rows
            child["mrows_per_s"] = rows / child["wall"] / 1e6
            res["runs"].append(child)
            log(f"P3 {gb:.1f} GB: peak RSS {child['peak_rss_mb']:.0f} MB, {child['wall']:.0f} s, "
                f"{child['mrows_per_s']:.2f} M contact rows/s")
        finally:
            shutil.rmtree(d, ignore_errors=True)
    return res


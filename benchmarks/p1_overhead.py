"""P1 pipeline overhead: LIGGGHTS impact dump-free vs with each output, and the whole pipeline
(default outputs + provenance + analyse); proposed particle-dump variants on a copy of decks/."""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from helpers import NO_DUMPS, REPO, Impact, analyse_once, impact_vars, loadavg, log, run_liggghts, stats

#: The deck file of the particle dump, relative to the repository.
PARTICLE_DECK = Path("decks") / "outputs" / "particles.lig"


def _shown(path: Path) -> str:
    """A path relative to the repository when it is inside it."""
    path = Path(path).resolve()
    return str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path)

#: Proposed particle-dump variants (decks/outputs/particles.lig), measured on a copy of
#: decks/ in the scratch folder (decks/ itself is never changed by the benchmark).
PARTICLE_VARIANTS = {
    "proposal: binary particle dump": (
        "dump          dump_particles all custom ${DUMP_EVERY} ${OUT}/particles.bin &\n"
        "              id type radius mass x y vx vy omegaz v_fwall_x v_fwall_y\n"),
    "proposal: lean text particle dump (no type radius mass)": (
        "dump          dump_particles all custom ${DUMP_EVERY} ${OUT}/particles.dump &\n"
        "              id x y vx vy omegaz v_fwall_x v_fwall_y\n"
        "dump_modify   dump_particles format \"%d %.10g %.10g %.9g %.9g %.9g %.9g %.9g\"\n"),
}


def deck_variant(tmp: Path, name: str, dump_lines: str) -> Path:
    """A copy of decks/ whose particle dump is ``dump_lines``; returns the folder to run in."""
    root = tmp / ("deck_" + "".join(ch if ch.isalnum() else "_" for ch in name))
    if not root.exists():
        shutil.copytree(REPO / "decks", root / "decks")
        path = root / PARTICLE_DECK
        lines = path.read_text().splitlines(keepends=True)
        keep, skip = [], False
        for line in lines:
            if line.startswith("dump ") or line.startswith("dump_modify   dump_particles format"):
                skip = line.rstrip().endswith("&")
                continue
            if skip:
                skip = line.rstrip().endswith("&")
                continue
            keep.append(line)
        idx = next(i for i, line in enumerate(keep) if not line.startswith("#"))
        keep.insert(idx, dump_lines)
        path.write_text("".join(keep))
    return root


def bench_overhead(tmp: Path, t_end: float, repeats: int) -> dict[str, Any]:
    v = impact_vars(t_end)
    configs = {
        "dump-free": NO_DUMPS,
        "particle dump only": {"DUMP_PARTICLES": 1, "DUMP_CONTACTS": 0, "CHECKPOINT": 0},
        "contact dump only": {"DUMP_PARTICLES": 0, "DUMP_CONTACTS": 1, "CHECKPOINT": 0},
        "dumps, no checkpoints": {"DUMP_PARTICLES": 1, "DUMP_CONTACTS": 1, "CHECKPOINT": 0},
        "default outputs": {},
    }
    cwds = {k: REPO for k in configs}
    for name, lines in PARTICLE_VARIANTS.items():
        configs[name] = {"CHECKPOINT": 0}
        cwds[name] = deck_variant(tmp, name, lines)
    times: dict[str, list[float]] = {k: [] for k in configs}
    post = {"provenance": [], "analyse": []}
    loads = []
    variant_bytes: dict[str, int] = {}
    for r in range(repeats):  # interleaved, so drifting load hits every configuration alike
        for name, extra in configs.items():
            out = tmp / f"p1_{r}_{''.join(ch if ch.isalnum() else '_' for ch in name)}"
            loads.append(loadavg())
            times[name].append(run_liggghts(out, v, 1, extra, cwds[name]))
            variant_bytes[name] = sum(f.stat().st_size for f in out.glob("particles.*"))
            if name == "default outputs":
                t = time.perf_counter()
                subprocess.run([sys.executable, "-m", "postproc", "provenance", str(out)],
                               check=True, capture_output=True, cwd=REPO)
                post["provenance"].append(time.perf_counter() - t)
                t = time.perf_counter()
                analyse_once(out, "auto")
                post["analyse"].append(time.perf_counter() - t)
                sizes = {f.name: f.stat().st_size for f in out.iterdir() if f.is_file()}
            shutil.rmtree(out, ignore_errors=True)
        log(f"P1 repeat {r + 1}/{repeats}: " + ", ".join(f"{k} {v[-1]:.1f}s" for k, v in times.items()))
    res: dict[str, Any] = {"t_end": t_end, "scene": Impact.scene, "deposit": _shown(Impact.deposit),
                           "runs": {k: stats(x) for k, x in times.items()},
                           "post": {k: stats(x) for k, x in post.items()}, "loadavg": loads,
                           "output_bytes": sizes, "particle_dump_bytes": variant_bytes}
    full = [a + b + c for a, b, c in zip(times["default outputs"], post["provenance"], post["analyse"])]
    res["pipeline"] = stats(full)
    base = res["runs"]["dump-free"]["median"]
    res["ratio"] = res["pipeline"]["median"] / base
    res["ratio_liggghts_only"] = res["runs"]["default outputs"]["median"] / base
    log(f"P1 pipeline {res['pipeline']['median']:.1f} s vs dump-free {base:.1f} s: x{res['ratio']:.2f}")
    return res


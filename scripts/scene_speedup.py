"""Measure what a projectile-only scene saves: a full-analysis scene vs its rebound-only twin.

Pairs: paper vs paper-rebound (the 100 Rm x 50 Rm sample, 3 s) and demo vs projectile (the
40 Rm x 20 Rm sample, 0.5 s). Each pair shares one deposit made by the script. Each repeat runs
the impact deck with the scene's own -var arguments and then `postproc analyse` with the scene's
analyses, exactly as the workflow does; wall times are medians over repeats. Writes
docs/scene_speedup.json and .md.

    .venv/bin/python scripts/scene_speedup.py [--repeats 3] [--pairs demo:projectile]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from postproc.liggghts import liggghts_argv  # noqa: E402
from postproc.scene import deposit_vars, impact_vars, load_scene, table_analyses  # noqa: E402

SCENE_DIR = REPO / "workflows" / "scenes"


def _files_mode(scene: dict) -> dict:
    """The scene in the files mode: the comparison is of the outputs each scene writes and reads
    (dumps and analyse, against projectile.txt alone), on the same trajectory."""
    scene["numerics"]["mode"] = "files"
    scene["analyses"] = [a for a in scene["analyses"] if a not in ("vtk", "render")]
    return scene


def _timed(cmd: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(cmd, cwd=REPO, check=True, capture_output=True)
    return time.perf_counter() - start


def measure(scene_name: str, restart: Path, work: Path, repeats: int) -> dict:
    scene = _files_mode(load_scene(SCENE_DIR / f"{scene_name}.yaml"))
    sim, post = [], []
    for k in range(repeats):
        out = work / f"{scene_name}_{k}"
        sim.append(_timed(liggghts_argv("decks/impact.lig", {"DEPOSIT": restart, **impact_vars(scene)},
                                        out=out, stdbuf=False)))
        subprocess.run([sys.executable, "-m", "postproc", "provenance", str(out)], cwd=REPO, check=True,
                       capture_output=True)
        post.append(_timed([sys.executable, "-m", "postproc", "analyse", str(out),
                            "--out", str(out / "tables"), "--analyses", ",".join(table_analyses(scene)),
                            "-q"]))
    summary = json.loads((work / f"{scene_name}_0" / "tables" / "summary.json").read_text())["projectile"]
    dump_bytes = sum(p.stat().st_size for p in (work / f"{scene_name}_0").glob("*.dump"))
    return {"scene": scene_name, "liggghts_s": statistics.median(sim), "postproc_s": statistics.median(post),
            "total_s": statistics.median(a + b for a, b in zip(sim, post)),
            "spread_total_s": [min(a + b for a, b in zip(sim, post)), max(a + b for a, b in zip(sim, post))],
            "dump_bytes": dump_bytes, "rebound": summary}


def run_pair(full_name: str, only_name: str, repeats: int) -> dict:
    work = Path(tempfile.mkdtemp(prefix="speedup_"))
    try:
        scene = load_scene(SCENE_DIR / f"{full_name}.yaml")
        dep = work / "deposit"
        subprocess.run(liggghts_argv("decks/deposit.lig", deposit_vars(scene), out=dep, stdbuf=False),
                       cwd=REPO, check=True, capture_output=True)
        full = measure(full_name, dep / "deposit.restart", work, repeats)
        only = measure(only_name, dep / "deposit.restart", work, repeats)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return {"full": full, "projectile_only": only, "speedup": full["total_s"] / only["total_s"]}


def _row(r: dict) -> str:
    v = r["rebound"]
    return (f"| {r['scene']} | {r['liggghts_s']:.2f} | {r['postproc_s']:.2f} | {r['total_s']:.2f} "
            f"({r['spread_total_s'][0]:.2f}-{r['spread_total_s'][1]:.2f}) | {r['dump_bytes'] / 1e6:.1f} | "
            f"{v['v_out'][0]:.6g}, {v['v_out'][1]:.6g} | {v['restitution_normal']:.6g} | "
            f"{v['rebound_time']:.6g} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--pairs", default="paper:paper-rebound,demo:projectile",
                        help="comma-separated full:projectile-only scene pairs")
    args = parser.parse_args()
    pairs = [tuple(p.split(":")) for p in args.pairs.split(",")]
    results = {f"{a}:{b}": run_pair(a, b, args.repeats) for a, b in pairs}
    docs = REPO / "docs"
    docs.mkdir(exist_ok=True)
    record = {"repeats": args.repeats, "pairs": results}
    (docs / "scene_speedup.json").write_text(json.dumps(record, indent=2) + "\n")
    lines = ["| scene | LIGGGHTS (s) | postproc (s) | total (s), median (min-max) | dumps (MB) "
             "| rebound v_out (m/s) | normal restitution | rebound time (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for res in results.values():
        lines += [_row(res["full"]), _row(res["projectile_only"])]
    lines.append("")
    for name, res in results.items():
        lines.append(f"- `{name.replace(':', '` vs `')}`: projectile-only speed-up **{res['speedup']:.1f}x**")
    lines.append(f"\nMedians of {args.repeats} repeats on one deposit per pair; generated by "
                 "`scripts/scene_speedup.py`.\n")
    (docs / "scene_speedup.md").write_text("\n".join(lines))
    print((docs / "scene_speedup.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Performance benchmark (issue 7): every figure beside its baseline, measured in the same run.

``python -m postproc.bench [--quick]`` (also ``postproc bench``, ``make bench``) writes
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

Synthetic dump: the paper frames tiled ``--tiles`` times side by side (ids offset per tile,
x shifted by the box width, only the centre tile keeps the projectile, side walls off), a few
consecutive source frames played forth and back with increasing steps (so the energy budget
stays consistent and the pipeline's stability check accepts it): the same text layout and
number formats as the decks.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

REPO = Path(__file__).resolve().parents[1]
PAPER_RUN = REPO / "results" / "paper" / "impact"
PAPER_DEPOSIT = REPO / "results" / "paper" / "deposit" / "deposit.restart"

TARGETS = {"p2_mrows_per_s": 3.0, "p3_peak_mb": 600.0, "p1_ratio": 1.3, "p4_speedup": 1.7}

PARTICLE_FMT = "%d %d %.9g %.9g %.10g %.10g %.9g %.9g %.9g %.9g %.9g"  # effects/output_particles.lig
CONTACT_FMT = "%d %d %g %g %g %g %g %g %g"  # dump local default


# ------------------------------------------------------------------ helpers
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


# ------------------------------------------------------------------ P2 parsers
def read_all(path: Path, columns, parser: str) -> int:
    from postproc.io.dump import DumpReader

    r = DumpReader(path, columns, parser=parser)
    n = 0
    for k in range(len(r)):
        n += r.read(k).data.shape[0]
    return n


def pandas_one_shot(path: Path, ncol: int) -> int:
    """The whole file in one read_csv (header lines dropped): pandas without per-frame cost.
    Holds the whole dump in memory: a speed reference only, not a usable reader."""
    import numpy as np
    import pandas as pd

    df = pd.read_csv(path, sep=" ", header=None, comment="I", names=list(range(ncol + 1)),
                     usecols=range(ncol), dtype=np.float64, engine="c")
    return int(df.dropna().shape[0])


def bench_parsers(run: Path, repeats: int) -> dict[str, Any]:
    from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
    from postproc.io.dump import DumpReader, fast_parser_available

    out: dict[str, Any] = {"fast_available": fast_parser_available()}
    for name, cols in (("contacts", CONTACT_COLUMNS), ("particles", PARTICLE_COLUMNS)):
        path = run / f"{name}.dump"
        frames, rows = dump_rows(path, cols)
        res: dict[str, Any] = {"frames": frames, "rows": rows, "bytes": path.stat().st_size}
        w, _, _ = timed(lambda: DumpReader(path, cols), repeats)
        res["index"] = w
        for parser in ("fast", "pandas"):
            if parser == "fast" and not fast_parser_available():
                continue
            w, c, n = timed(lambda: read_all(path, cols, parser), repeats)
            assert n == rows
            res[f"{parser}_per_frame"] = {"wall": w, "cpu": c, "mrows_per_s": rows / w["median"] / 1e6}
        w, c, n = timed(lambda: pandas_one_shot(path, len(cols)), max(1, repeats - 1))
        res["pandas_one_shot"] = {"wall": w, "cpu": c, "mrows_per_s": n / w["median"] / 1e6}
        out[name] = res
        log(f"P2 parser {name}: {rows} rows; fast {res.get('fast_per_frame', {}).get('mrows_per_s', 0):.2f}"
            f" Mrows/s, pandas/frame {res['pandas_per_frame']['mrows_per_s']:.2f}, "
            f"pandas one-shot {res['pandas_one_shot']['mrows_per_s']:.2f}")
    return out


# ------------------------------------------------------------------ P2 end to end
def analyse_once(run: Path, parser: str) -> None:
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


def stage_profile(run: Path) -> dict[str, float]:
    """Wall time per stage of one analyse pass (the pipeline's loop with timers)."""
    from postproc import tables
    from postproc.analysis.base import Runner
    from postproc.frames import iter_frames
    from postproc.pipeline import ANALYSES, open_run
    from postproc.state import FrameState

    import numpy as np

    prof: dict[str, float] = {}
    t = time.perf_counter()
    ctx, preader, creader = open_run(run)
    prof["open_run (index + impact pre-scan + release)"] = time.perf_counter() - t
    objs = [A() for A in ANALYSES.values()]
    for a in objs:
        a.prepare(ctx)
    per = {a.name: 0.0 for a in objs}
    t_parse = t_state = 0.0
    it = iter_frames(preader, creader)
    n = 0
    while True:
        t0 = time.perf_counter()
        try:
            pf, cf = next(it)
        except StopIteration:
            break
        t1 = time.perf_counter()
        s = FrameState(pf, cf, ctx.crowns, ctx.material, ctx.walls)
        t2 = time.perf_counter()
        t_parse += t1 - t0
        t_state += t2 - t1
        for a in objs:
            ta = time.perf_counter()
            a.single_frame(s)
            per[a.name] += time.perf_counter() - ta
        n += 1
    prof["parse + typed frames"] = t_parse
    for k, v in per.items():
        prof[f"analysis {k} (incl. the shared state it computes first)"] = v
    t = time.perf_counter()
    for a in objs:
        a.conclude()
    with tempfile.TemporaryDirectory() as d:
        crown_cols: dict[str, np.ndarray] = {}
        sample_cols: dict[str, np.ndarray] = {}
        for a in objs:
            crown_cols.update(a.results.crowns)
            sample_cols.update(a.results.sample)
        steps = preader.steps
        cdf = tables.crowns_table(steps, ctx.dt, ctx.crowns.r_inner, ctx.crowns.r_outer, crown_cols)
        sdf = tables.sample_table(steps, ctx.dt, sample_cols)
        tables.write_parquet(cdf, Path(d) / "c.parquet", "crowns", {})
        tables.write_parquet(sdf, Path(d) / "s.parquet", "sample", {})
    prof["conclude + tables"] = time.perf_counter() - t
    prof["frames"] = n
    return prof


def bench_end_to_end(run: Path, repeats: int, label: str, pandas_repeats: int | None = None
                     ) -> dict[str, Any]:
    from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
    from postproc.io.dump import fast_parser_available

    frames, crows = dump_rows(run / "contacts.dump", CONTACT_COLUMNS)
    _, prows = dump_rows(run / "particles.dump", PARTICLE_COLUMNS)
    size = (run / "contacts.dump").stat().st_size + (run / "particles.dump").stat().st_size
    res: dict[str, Any] = {"frames": frames, "contact_rows": crows, "particle_rows": prows,
                           "bytes": size, "loadavg_before": loadavg()}
    parsers = (["fast"] if fast_parser_available() else []) + ["pandas"]
    for parser in parsers:
        reps = repeats if parser == "fast" or pandas_repeats is None else pandas_repeats
        w, c, _ = timed(lambda: analyse_once(run, parser), reps)
        res[parser] = {"wall": w, "cpu": c, "mrows_per_s": crows / w["median"] / 1e6,
                       "mrows_per_cpu_s": crows / c["median"] / 1e6,
                       "mb_per_s": size / w["median"] / 1e6}
        log(f"P2 end to end {label} [{parser}]: {fmt_s(w)} wall, "
            f"{res[parser]['mrows_per_s']:.2f} M contact rows/s")
    res["profile"] = stage_profile(run)
    return res


# ------------------------------------------------------------------ synthetic dumps
def _format_rows(data, fmt: str) -> bytes:
    import numpy as np

    buf = io.BytesIO()
    np.savetxt(buf, data, fmt=fmt.split(" "), delimiter=" ", newline=" \n")
    return buf.getvalue()


def _frame_header(step: int, n: int, kind: str, box: tuple[float, float, float, float]) -> bytes:
    word, cols = ("ATOMS", "id type radius mass x y vx vy omegaz v_fwall_x v_fwall_y") \
        if kind == "atoms" else ("ENTRIES", " ".join(f"c_contacts[{i}]" for i in (1, 2, 4, 5, 6, 7, 8, 9, 10)))
    return (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF {word}\n{n}\nITEM: BOX BOUNDS ff mm ff\n"
            f"{box[0]:g} {box[1]:g}\n{box[2]:g} {box[3]:g}\n-0.614687 0.614687\n"
            f"ITEM: {word} {cols} \n").encode()


def write_synthetic(src: Path, dst: Path, tiles: int, target_bytes: float, n_source: int = 16
                    ) -> dict[str, Any]:
    """Write a synthetic run folder (run.json, particles.dump, contacts.dump) of about
    ``target_bytes`` of dumps: ``tiles`` copies of paper frames side by side, cycled."""
    from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
    from postproc.io.dump import DumpReader

    import numpy as np

    t0 = time.perf_counter()
    dst.mkdir(parents=True, exist_ok=True)
    info = json.loads((src / "run.json").read_text())
    params = info["params"]
    width = float(params.get("wall_xhi", 30.0)) - float(params.get("wall_xlo", 0.0))
    params["WALL_SIDES"] = 0  # tiles lie beyond the side walls
    info["synthetic"] = {"source": str(src), "tiles": tiles}
    (dst / "run.json").write_text(json.dumps(info, indent=1))
    pr = DumpReader(src / "particles.dump", PARTICLE_COLUMNS)
    cr = DumpReader(src / "contacts.dump", CONTACT_COLUMNS)
    csteps = {int(s): k for k, s in enumerate(cr.steps)}
    # n_source consecutive frames from a third of the run, played forth and back
    # (0, 1, .., n-1, n-2, .., 1, 0, 1, ..): every transition is one between two consecutive
    # real frames, so the energy budget and its spring-source integral stay consistent and the
    # stability check of the pipeline accepts the run.
    n_source = max(2, min(n_source, len(pr)))
    start = min(len(pr) // 3, len(pr) - n_source)
    picks = np.arange(start, start + n_source)
    order = list(range(n_source)) + list(range(n_source - 2, 0, -1))
    bodies = []
    half = tiles // 2
    for k in picks:
        p = pr.read(int(k)).data
        c = cr.read(csteps[int(pr.steps[k])]).data
        nid = int(p[:, 0].max())
        ps, cs = [], []
        for t in range(tiles):
            q = p.copy()
            q[:, 0] += t * nid
            q[:, 4] += (t - half) * width
            if t != half:
                q[q[:, 1] == 2, 1] = 1
            ps.append(q)
            d = c.copy()
            d[:, 0:2] += t * nid
            cs.append(d)
        P, C = np.vstack(ps), np.vstack(cs)
        bodies.append((P.shape[0], _format_rows(P, PARTICLE_FMT), C.shape[0], _format_rows(C, CONTACT_FMT)))
    box = (-half * width, (tiles - half) * width, 0.0, 39.5859)
    every = int(params.get("DUMP_EVERY", 100))
    written = 0
    frames = 0
    with open(dst / "particles.dump", "wb") as fp, open(dst / "contacts.dump", "wb") as fc:
        while written < target_bytes or frames < 2:
            npart, pbody, ncont, cbody = bodies[order[frames % len(order)]]
            step = frames * every
            a = _frame_header(step, npart, "atoms", box) + pbody
            b = _frame_header(step, ncont, "entries", box) + cbody
            fp.write(a)
            fc.write(b)
            written += len(a) + len(b)
            frames += 1
    return {"frames": frames, "bytes": written, "tiles": tiles,
            "particles_per_frame": bodies[0][0], "seconds": time.perf_counter() - t0}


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


# ------------------------------------------------------------------ LIGGGHTS runs
def impact_vars(t_end: float) -> dict[str, Any]:
    from postproc.scene import SCENE_DIR, impact_vars as scene_impact_vars, load_scene

    v = dict(scene_impact_vars(load_scene(SCENE_DIR / "paper.yaml")))
    v["T_END"] = t_end
    return v


def liggghts(out: Path, variables: dict[str, Any], ranks: int = 1, extra: dict | None = None,
             cwd: Path = REPO) -> subprocess.Popen:
    out.mkdir(parents=True, exist_ok=True)
    v = dict(variables)
    v.update(extra or {})
    cmd = (["mpirun", "--allow-run-as-root", "-np", str(ranks)] if ranks > 1 else []) + \
        ["liggghts", "-echo", "none", "-log", str(out / "log.liggghts"), "-in", "decks/impact.lig",
         "-var", "OUT", str(out), "-var", "DEPOSIT", str(PAPER_DEPOSIT)]
    for k, val in v.items():
        cmd += ["-var", str(k), str(val)]
    return subprocess.Popen(cmd, cwd=cwd, stdout=(out / "liggghts.log").open("w"),
                            stderr=subprocess.STDOUT)


def run_liggghts(out: Path, variables: dict[str, Any], ranks: int = 1, extra: dict | None = None,
                 cwd: Path = REPO) -> float:
    t = time.perf_counter()
    p = liggghts(out, variables, ranks, extra, cwd)
    if p.wait():
        raise RuntimeError(f"liggghts failed in {out}: see {out / 'liggghts.log'}")
    return time.perf_counter() - t


NO_DUMPS = {"DUMP_PARTICLES": 0, "DUMP_CONTACTS": 0, "CHECKPOINT": 0}

#: Proposed particle-dump variants (decks/effects/output_particles.lig), measured on a copy of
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
        path = root / "decks" / "effects" / "output_particles.lig"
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
    res: dict[str, Any] = {"t_end": t_end, "runs": {k: stats(x) for k, x in times.items()},
                           "post": {k: stats(x) for k, x in post.items()}, "loadavg": loads,
                           "output_bytes": sizes, "particle_dump_bytes": variant_bytes}
    full = [a + b + c for a, b, c in zip(times["default outputs"], post["provenance"], post["analyse"])]
    res["pipeline"] = stats(full)
    base = res["runs"]["dump-free"]["median"]
    res["ratio"] = res["pipeline"]["median"] / base
    res["ratio_liggghts_only"] = res["runs"]["default outputs"]["median"] / base
    log(f"P1 pipeline {res['pipeline']['median']:.1f} s vs dump-free {base:.1f} s: x{res['ratio']:.2f}")
    return res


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


# ------------------------------------------------------------------ report
def environment(args: argparse.Namespace) -> dict[str, Any]:
    import numpy
    import pandas

    from postproc.io.dump import fast_parser_available

    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor())
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                         cwd=REPO).stdout.strip()
    return {"date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()), "git": rev,
            "cpu": cpu, "nproc": os.cpu_count(), "python": platform.python_version(),
            "numpy": numpy.__version__, "pandas": pandas.__version__,
            "fast_parser": fast_parser_available(), "quick": args.quick,
            "loadavg_start": loadavg(), "paper_run": str(args.paper)}


def _met(ok: bool | None) -> str:
    return "n/a" if ok is None else ("met" if ok else "NOT met")


def write_report(res: dict[str, Any], out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "benchmarks.json").write_text(json.dumps(res, indent=1, default=float) + "\n")
    env = res["environment"]
    L = ["# Benchmarks (issue 7)", "",
         f"Generated by `python -m postproc.bench{' --quick' if env['quick'] else ''}` on "
         f"{env['date_utc']} UTC, git {env['git']}; {env['cpu']}, {env['nproc']} cores; "
         f"Python {env['python']}, numpy {env['numpy']}, pandas {env['pandas']}; compiled parser "
         f"{'built' if env['fast_parser'] else 'NOT built'}. Load average at start "
         f"{env['loadavg_start']}" + (" (other jobs were running: wall times are upper bounds, CPU "
                                        "times are given beside them)"
                                        if env["loadavg_start"][0] > 0.5 * env["nproc"] else "")
         + ". Values: median (min..max, n repeats). Raw numbers: `docs/benchmarks.json`.", ""]
    summary = res.get("targets", {})
    if summary:
        L += ["## Targets", "", "| target | measured | baseline in the same run | status |",
              "|---|---|---|---|"]
        for row in summary.values():
            L.append(f"| {row['target']} | {row['measured']} | {row['baseline']} | {_met(row['ok'])} |")
        L.append("")
    p2 = res.get("p2_parsers")
    if p2:
        L += ["## P2 parsers (paper dumps, read every frame)", "",
              "| dump | rows | index | compiled, per frame | pandas, per frame | pandas, one shot (whole file in memory) |",
              "|---|---|---|---|---|---|"]
        for name in ("contacts", "particles"):
            r = p2[name]
            f = r.get("fast_per_frame")
            L.append(f"| {name}.dump ({r['bytes'] / 1e6:.0f} MB, {r['frames']} frames) | {r['rows']} | "
                     f"{fmt_s(r['index'])} | "
                     + (f"{fmt_s(f['wall'])} = {f['mrows_per_s']:.2f} M rows/s | " if f else "- | ")
                     + f"{fmt_s(r['pandas_per_frame']['wall'])} = {r['pandas_per_frame']['mrows_per_s']:.2f} M rows/s | "
                     f"{fmt_s(r['pandas_one_shot']['wall'])} = {r['pandas_one_shot']['mrows_per_s']:.2f} M rows/s |")
        L.append("")
    for key, title in (("p2_paper", "P2 end to end, paper dumps"),
                       ("p2_synthetic", "P2 end to end, synthetic dump")):
        r = res.get(key)
        if not r:
            continue
        L += [f"## {title}", "",
              f"{r['frames']} frames, {r['contact_rows']} contact rows, {r['particle_rows']} particle "
              f"rows, {r['bytes'] / 1e6:.0f} MB of dumps. `analyse` (parse + every analysis + tables), "
              f"one core, load before {r['loadavg_before']}.", "",
              "| parser | wall | CPU | M contact rows/s (wall) | M contact rows/s (CPU) | MB/s |",
              "|---|---|---|---|---|---|"]
        for parser in ("fast", "pandas"):
            if parser in r:
                x = r[parser]
                L.append(f"| {'compiled' if parser == 'fast' else 'pandas (fallback)'} | {fmt_s(x['wall'])} | "
                         f"{fmt_s(x['cpu'])} | {x['mrows_per_s']:.2f} | {x['mrows_per_cpu_s']:.2f} | "
                         f"{x['mb_per_s']:.0f} |")
        prof = r["profile"]
        total = sum(v for k, v in prof.items() if k != "frames")
        L += ["", f"Profile of one pass (compiled parser, {prof['frames']} frames):", "",
              "| stage | s | ms/frame | share |", "|---|---|---|---|"]
        for k, v in prof.items():
            if k != "frames":
                L.append(f"| {k} | {v:.2f} | {v / max(prof['frames'], 1) * 1e3:.3f} | {v / total:.0%} |")
        L.append("")
    p3 = res.get("p3_memory")
    if p3:
        L += ["## P3 memory", "", f"Free disk {p3['free_disk_gb']} GB. " + p3.get("note", ""), "",
              "| synthetic dumps | frames | contact rows | tiles x paper | write | analyse wall | M rows/s | peak RSS |",
              "|---|---|---|---|---|---|---|---|"]
        for x in p3["runs"]:
            L.append(f"| {x['bytes'] / 1e9:.1f} GB | {x['frames']} | {x['contact_rows']} | {x['tiles']} "
                     f"({x['particles_per_frame']} particles) | {x['seconds']:.0f} s | {x['wall']:.0f} s | "
                     f"{x['mrows_per_s']:.2f} | {x['peak_rss_mb']:.0f} MB |")
        L.append("")
    p1 = res.get("p1_overhead")
    if p1:
        L += ["## P1 pipeline overhead", "",
              f"Paper impact from results/paper/deposit/deposit.restart, T_END {p1['t_end']} s "
              "(instead of 3 s, to keep the benchmark short), DUMP_EVERY 100, one rank; "
              "configurations interleaved per repeat.", "",
              "| configuration | wall | vs dump-free |", "|---|---|---|"]
        base = p1["runs"]["dump-free"]["median"]
        for k, v in p1["runs"].items():
            pb = p1.get("particle_dump_bytes", {}).get(k, 0)
            extra = f" (particle dump {pb / 1e6:.0f} MB)" if pb else ""
            L.append(f"| LIGGGHTS, {k}{extra} | {fmt_s(v)} | x{v['median'] / base:.2f} |")
        for k, v in p1["post"].items():
            L.append(f"| postproc {k} | {fmt_s(v)} | +{v['median'] / base:.2f} |")
        L.append(f"| **pipeline** (default outputs + provenance + analyse) | {fmt_s(p1['pipeline'])} | "
                 f"**x{p1['ratio']:.2f}** |")
        L += ["", "Output sizes of the default run: " +
              ", ".join(f"{k} {v / 1e6:.1f} MB" for k, v in sorted(p1["output_bytes"].items())
                        if v > 1e5), ""]
    p4 = res.get("p4_mpi")
    if p4:
        L += ["## P4 scale-out (MPI ranks)", ""]
        if "skipped" in p4:
            L += [p4["skipped"], ""]
        else:
            L += [f"T_END {p4['t_end']} s, {p4['nproc']} cores.", "",
                  "| outputs | 1 rank | 2 ranks | speed-up | load averages at each start |", "|---|---|---|---|---|"]
            for k in ("default outputs", "dump-free"):
                x = p4[k]
                L.append(f"| {k} | {fmt_s(x['1 rank'])} | {fmt_s(x['2 ranks'])} | x{x['speedup']:.2f} | "
                         f"{' '.join(str(a[0]) for a in x['loadavg'])} |")
            L.append("")
    p5 = res.get("p5_sweep")
    if p5:
        L += ["## P5 sweeps", ""]
        if "skipped" in p5:
            L += [p5["skipped"], ""]
        else:
            L += [f"{p5['n_impacts']} impacts (V = {p5['V']}) on the paper deposit, T_END {p5['t_end']} s, "
                  f"default outputs; load before {p5['loadavg_before']}.", "",
                  "| strategy | wall |", "|---|---|",
                  f"| pairs of parallel 1-rank runs | {p5['parallel 1-rank runs']:.1f} s |",
                  f"| sequential 2-rank runs | {p5['sequential 2-rank runs']:.1f} s |", "",
                  f"Faster: **{p5['faster']}**.", ""]
    (out_dir / "benchmarks.md").write_text("\n".join(L) + "\n")


def targets(res: dict[str, Any]) -> dict[str, Any]:
    t: dict[str, Any] = {}
    for key, label in (("p2_paper", "paper"), ("p2_synthetic", "synthetic")):
        r = res.get(key)
        if r and "fast" in r:
            m = r["fast"]["mrows_per_s"]
            t[f"p2_{label}"] = {"target": f"P2 >= {TARGETS['p2_mrows_per_s']} M contact rows/s end to end ({label})",
                                "measured": f"{m:.2f} M rows/s (CPU: {r['fast']['mrows_per_cpu_s']:.2f})",
                                "baseline": f"pandas parser {r['pandas']['mrows_per_s']:.2f} M rows/s",
                                "ok": m >= TARGETS["p2_mrows_per_s"]}
    p3 = res.get("p3_memory")
    if p3 and p3["runs"]:
        big = p3["runs"][-1]
        peak = max(x["peak_rss_mb"] for x in p3["runs"])
        t["p3"] = {"target": f"P3 peak RSS <= {TARGETS['p3_peak_mb']:.0f} MB",
                   "measured": f"{big['peak_rss_mb']:.0f} MB on {big['bytes'] / 1e9:.1f} GB ({big['frames']} frames)",
                   "baseline": f"{p3['runs'][0]['peak_rss_mb']:.0f} MB on {p3['runs'][0]['bytes'] / 1e9:.1f} GB",
                   "ok": peak <= TARGETS["p3_peak_mb"]}
    p1 = res.get("p1_overhead")
    if p1:
        t["p1"] = {"target": f"P1 pipeline <= {TARGETS['p1_ratio']} x dump-free",
                   "measured": f"x{p1['ratio']:.2f} ({p1['pipeline']['median']:.1f} s)",
                   "baseline": f"dump-free {p1['runs']['dump-free']['median']:.1f} s",
                   "ok": p1["ratio"] <= TARGETS["p1_ratio"]}
    p4 = res.get("p4_mpi")
    if p4 and "skipped" not in p4:
        x = p4["default outputs"]
        t["p4"] = {"target": f"P4 2 ranks >= {TARGETS['p4_speedup']} x 1 rank (idle machine)",
                   "measured": f"x{x['speedup']:.2f} (dump-free x{p4['dump-free']['speedup']:.2f}); "
                               f"load {x['loadavg'][0][0]}..{max(a[0] for a in x['loadavg'])}",
                   "baseline": f"1 rank {x['1 rank']['median']:.1f} s",
                   "ok": x["speedup"] >= TARGETS["p4_speedup"]}
    p5 = res.get("p5_sweep")
    if p5 and "skipped" not in p5:
        t["p5"] = {"target": "P5 which sweep strategy is faster",
                   "measured": f"{p5['faster']}",
                   "baseline": f"parallel 1-rank {p5['parallel 1-rank runs']:.1f} s vs sequential 2-rank "
                               f"{p5['sequential 2-rank runs']:.1f} s", "ok": None}
    return t


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="postproc bench", description=__doc__.splitlines()[0])
    add_arguments(p)
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="a few minutes: fewer repeats, smaller sizes")
    p.add_argument("--paper", type=Path, default=PAPER_RUN, help="paper impact run folder")
    p.add_argument("--out", type=Path, default=REPO / "docs", help="report folder (docs)")
    p.add_argument("--tmp", type=Path, default=None, help="scratch folder (default: system temp)")
    p.add_argument("--only", default="p2,p3,p1,p4,p5", help="sections to run (comma-separated)")
    p.add_argument("--big-gb", type=float, default=None, help="P3 synthetic size (10; quick 1)")
    p.add_argument("--tiles", type=int, default=8, help="paper copies per synthetic frame (8)")


def run(args: argparse.Namespace) -> int:
    only = {s.strip() for s in args.only.split(",")}
    quick = args.quick
    rep = 1 if quick else 3
    t_end = 0.1 if quick else 0.5
    big_gb = args.big_gb if args.big_gb is not None else (1.0 if quick else 10.0)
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
            log(f"P2 synthetic: {gen['frames']} frames, {gen['bytes'] / 1e9:.1f} GB in {gen['seconds']:.0f} s")
            res["p2_synthetic"] = bench_end_to_end(syn, rep if not quick else 1, "synthetic",
                                                   pandas_repeats=1)
            res["p2_synthetic"]["generated"] = gen
            shutil.rmtree(syn, ignore_errors=True)
        if "p3" in only:
            src = tmp_root / "paper" if (tmp_root / "paper").is_dir() else args.paper
            res["p3_memory"] = bench_memory(src, tmp_root, big_gb, args.tiles)
        shutil.rmtree(tmp_root / "paper", ignore_errors=True)
        needs_deposit = only & {"p1", "p4", "p5"}
        if needs_deposit and not PAPER_DEPOSIT.is_file():
            log(f"{PAPER_DEPOSIT} missing: P1/P4/P5 skipped")
            needs_deposit = set()
        if "p1" in needs_deposit:
            res["p1_overhead"] = bench_overhead(tmp_root, t_end, rep)
        if "p4" in needs_deposit:
            res["p4_mpi"] = bench_mpi(tmp_root, t_end, 1 if quick else 2)
        if "p5" in needs_deposit:
            res["p5_sweep"] = bench_sweep(tmp_root, t_end, 2 if quick else 4)
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    res["environment"]["loadavg_end"] = loadavg()
    res["environment"]["bench_seconds"] = time.perf_counter() - t0
    res["targets"] = targets(res)
    write_report(res, args.out)
    for row in res["targets"].values():
        print(f"{row['target']}: {row['measured']} [baseline: {row['baseline']}] -> {_met(row['ok'])}")
    log(f"wrote {args.out / 'benchmarks.md'} and benchmarks.json in {time.perf_counter() - t0:.0f} s")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())

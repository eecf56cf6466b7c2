"""P2 throughput: the dump parsers, ``analyse`` end to end with each parser, and a per-stage
profile of one pass.

The profile times the real code: :meth:`postproc.run.Run.open`, the one frame iterator
:meth:`~postproc.run.Run.frames` and the one loop :class:`postproc.analysis.base.Runner`,
measured from outside by a timing progress wrapper (time spent fetching each frame state) and a
timing wrapper around each analysis (``prepare``, ``single_frame``, ``conclude``).
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from helpers import analyse_once, dump_rows, fmt_s, loadavg, log, timed


# ------------------------------------------------------------------ parsers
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
        w, _, _ = timed(lambda path=path, cols=cols: DumpReader(path, cols), repeats)
        res["index"] = w
        for parser in ("fast", "pandas"):
            if parser == "fast" and not fast_parser_available():
                continue
            w, c, n = timed(lambda path=path, cols=cols, parser=parser: read_all(path, cols, parser),
                            repeats)
            assert n == rows
            res[f"{parser}_per_frame"] = {"wall": w, "cpu": c, "mrows_per_s": rows / w["median"] / 1e6}
        w, c, n = timed(lambda path=path, cols=cols: pandas_one_shot(path, len(cols)), max(1, repeats - 1))
        res["pandas_one_shot"] = {"wall": w, "cpu": c, "mrows_per_s": n / w["median"] / 1e6}
        out[name] = res
        log(f"P2 parser {name}: {rows} rows; fast {res.get('fast_per_frame', {}).get('mrows_per_s', 0):.2f}"
            f" Mrows/s, pandas/frame {res['pandas_per_frame']['mrows_per_s']:.2f}, "
            f"pandas one-shot {res['pandas_one_shot']['mrows_per_s']:.2f}")
    return out


# ------------------------------------------------------------------ stage profile
class TimingProgress:
    """A Runner ``progress`` wrapper: the time spent producing each frame state (parse of the
    particle and contact frames and the FrameState of :meth:`Run.frames`)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.frames = 0

    def __call__(self, states: Iterable) -> Iterator:
        it = iter(states)
        while True:
            t0 = time.perf_counter()
            try:
                state = next(it)
            except StopIteration:
                self.seconds += time.perf_counter() - t0
                return
            self.seconds += time.perf_counter() - t0
            self.frames += 1
            yield state


class TimedAnalysis:
    """An analysis seen through a stopwatch: the Runner calls this wrapper, which calls the
    analysis; every other attribute is the analysis's own."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.frame_seconds = 0.0
        self.other_seconds = 0.0  # prepare + conclude

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def prepare(self, context) -> None:
        t = time.perf_counter()
        self.inner.prepare(context)
        self.other_seconds += time.perf_counter() - t

    def single_frame(self, state) -> None:
        t = time.perf_counter()
        self.inner.single_frame(state)
        self.frame_seconds += time.perf_counter() - t

    def conclude(self) -> None:
        t = time.perf_counter()
        self.inner.conclude()
        self.other_seconds += time.perf_counter() - t


def stage_profile(run_dir: Path) -> dict[str, float]:
    """Wall time per stage of one analyse pass, through the package's own Run and Runner."""
    from postproc import tables
    from postproc.analysis.base import Runner, build
    from postproc.pipeline import DEFAULT_ANALYSES, assemble
    from postproc.run import Run

    prof: dict[str, float] = {}
    t = time.perf_counter()
    run = Run.open(run_dir)
    _ = run.impact, run.crowns  # lazy: the impact pre-scan and the first frame
    prof["Run.open (index + impact pre-scan + crowns)"] = time.perf_counter() - t
    analyses = build(DEFAULT_ANALYSES)
    timers = [TimedAnalysis(a) for a in analyses]
    progress = TimingProgress()
    t = time.perf_counter()
    runner = Runner(timers, progress=progress).run(run.frames(), run)
    loop = time.perf_counter() - t
    prof["parse + frame states (Run.frames)"] = progress.seconds
    for a in timers:
        prof[f"analysis {a.name} (incl. the shared state it computes first)"] = a.frame_seconds
    prepare_conclude = sum(a.other_seconds for a in timers)
    prof["Runner bookkeeping"] = max(0.0, loop - progress.seconds - prepare_conclude
                                     - sum(a.frame_seconds for a in timers))
    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        for name, df in assemble(run, runner.steps, analyses).items():
            tables.write_parquet(df, Path(d) / f"{name}.parquet", name, {})
    prof["prepare + conclude + tables"] = prepare_conclude + time.perf_counter() - t
    prof["frames"] = progress.frames
    return prof


# ------------------------------------------------------------------ end to end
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
        w, c, _ = timed(lambda parser=parser: analyse_once(run, parser), reps)
        res[parser] = {"wall": w, "cpu": c, "mrows_per_s": crows / w["median"] / 1e6,
                       "mrows_per_cpu_s": crows / c["median"] / 1e6,
                       "mb_per_s": size / w["median"] / 1e6}
        log(f"P2 end to end {label} [{parser}]: {fmt_s(w)} wall, "
            f"{res[parser]['mrows_per_s']:.2f} M contact rows/s")
    res["profile"] = stage_profile(run)
    return res

"""The live run's processes: set-up, the analyses' side, checkpoints, outputs, supervision.

:func:`run_live` starts one child (``workers = 1``: LIGGGHTS and the analyses take turns) or two
(LIGGGHTS steps while the analyses work on earlier steps, fed through :mod:`postproc.live.ring`),
passes LIGGGHTS's screen on without its per-step lines, and turns a failure into one line with
LIGGGHTS's ERROR text.
"""

from __future__ import annotations

import ctypes
import logging
import mmap
import multiprocessing
import os
import pickle
import re
import time
from pathlib import Path
from typing import Any, Iterable, Sequence

from postproc.io.atomic import atomic_write_bytes
from postproc.layout import DECK_LOG, RunFolder
from postproc.live.library import Liggghts, LiveError
from postproc.live.ring import RING_BYTES, Ring
from postproc.live.source import STEP_LOG, LiveSource, RawStep, Stepper

log = logging.getLogger(__name__)

#: Analysis state saved beside each checkpoint restart, for a resume that continues the counts.
STATE_NAME = "live_state.{step}.pkl"
_STATE_RE = re.compile(r"^live_state\.(\d+)\.pkl$")


def _state_path(out: Path, step: int) -> Path:
    return Path(out) / STATE_NAME.format(step=int(step))


def saved_states(out: Path) -> dict[int, Path]:
    """Analysis states saved in a run folder, by step."""
    found = {}
    for path in Path(out).glob("live_state.*.pkl"):
        match = _STATE_RE.match(path.name)
        if match:
            found[int(match.group(1))] = path
    return dict(sorted(found.items()))


def _deck_args(variables: Sequence[str]) -> dict[str, str]:
    """``-var NAME VALUE`` pairs of a deck command line."""
    out: dict[str, str] = {}
    items = list(variables)
    k = 0
    while k < len(items):
        if items[k] == "-var" and k + 2 < len(items):
            out[items[k + 1]] = items[k + 2]
            k += 3
        else:
            raise ValueError(f"deck arguments must be -var NAME VALUE triples, got {items[k:k + 3]}")
    return out


def _start(deck: str, deck_vars: dict[str, str], screen_fd: int | None
           ) -> tuple[Liggghts, dict[str, Any], dict[str, Any]]:
    """Open LIGGGHTS in this process and run the deck's set-up (``LIVE = 1``).

    Returns the instance, the deck's record (params.txt) and the loop settings: end-check
    chunk, checkpoint interval (0: none), first step.
    """
    from postproc.io.runinfo import parse_params

    if screen_fd is not None:
        # LIGGGHTS's screen is this process's stdout: the parent's pipe, unbuffered, since an
        # error ends the process through MPI_Abort without flushing stdio
        os.dup2(screen_fd, 1)
        libc = ctypes.CDLL(None)
        libc.setvbuf(ctypes.c_void_p.in_dll(libc, "stdout"), None, 2, 0)  # _IONBF
    argv = ["-echo", "none", "-log", "none"]
    for name, value in {**deck_vars, "LIVE": "1"}.items():
        argv += ["-var", name, value]
    lmp = Liggghts(argv)
    lmp.file(deck)
    out = Path(deck_vars["OUT"])
    params, units, _ = parse_params(out / "params.txt")
    loop = {"chunk": int(lmp.variable("chunk")), "step0": lmp.step, "units": units,
            "ckpt": int(lmp.variable("ckpt_steps")) if int(params.get("CHECKPOINT", 0)) == 1 else 0}
    return lmp, params, loop


class _Analyses:
    """The analysis side of a live run: the Run over a stream of raw steps, the Runner, the
    checkpoint states and the outputs."""

    def __init__(self, out: Path, params: dict[str, Any], loop: dict[str, Any],
                 analyses: Sequence[str], table_every: int, crown_width_rm: float | None,
                 resume: bool) -> None:
        from postproc.analysis.base import Runner, build

        self.out, self.params, self.loop, self.table_every = out, params, loop, table_every
        self.crown_width_rm = crown_width_rm
        self.resumed = None
        if resume:
            path = _state_path(out, loop["step0"])
            if not path.is_file():
                raise LiveError(f"{path}: no saved analysis state for the checkpoint of step "
                                f"{loop['step0']}")
            self.resumed = pickle.loads(path.read_bytes())
            self.runner = Runner(self.resumed["analyses"], steps=self.resumed["snapshot_steps"])
        else:
            self.runner = Runner(build(analyses))

    def run(self, raw_steps: Iterable[RawStep]) -> None:
        from postproc.run import Run

        info = {"params": self.params, "dt": self.params["dt"], "units": self.loop["units"]}
        source = LiveSource(raw_steps, self.params["n_steps"], self.table_every, self._processed,
                            skip_first=self.resumed is not None)
        self.run_ = Run(RunFolder(self.out), info, source, self.crown_width_rm)
        if self.resumed is not None:
            self.run_.restore_stream_state(self.resumed["run"])
        self.runner.run(self.run_.frames(), self.run_, resume=self.resumed is not None)

    def _processed(self, step: int) -> None:
        """After the frame of ``step``: the analysis state beside its checkpoint restart."""
        ckpt, runner = self.loop["ckpt"], self.runner
        if not (ckpt and step > 0 and step % ckpt == 0 and runner.last_step == step):
            return
        state = {"analyses": runner.analyses, "run": self.run_.stream_state(), "step": step,
                 "snapshot_steps": runner.snapshot_steps()}
        atomic_write_bytes(_state_path(self.out, step), pickle.dumps(state, pickle.HIGHEST_PROTOCOL))
        for old, path in saved_states(self.out).items():
            if old < step:
                path.unlink(missing_ok=True)

    def write(self, tables_dir: Path, extra: dict[str, Any], stepper_info: dict[str, Any]) -> None:
        """Tables and summary, then run.json (last: it marks the run complete)."""
        from postproc.io.runinfo import write_run_json
        from postproc.pipeline import write_tables

        write_tables(self.run_, self.runner.steps, self.runner.analyses, Path(tables_dir),
                     extra={"mode": "live", "table_every": self.table_every, **extra})
        write_run_json(self.out, extra={**extra, "mode": "live", "table_every": self.table_every,
                                        **stepper_info})


def _live_child(deck: str, deck_vars: dict[str, str], tables_dir: str, analyses: list[str],
                table_every: int, crown_width_rm: float | None, extra: dict[str, Any],
                screen_fd: int | None = None) -> None:
    """One process: LIGGGHTS stepped and every step analysed in turn (``workers = 1``)."""
    t_start = time.perf_counter()
    out = Path(deck_vars["OUT"])
    lmp, params, loop = _start(deck, deck_vars, screen_fd)
    side = _Analyses(out, params, loop, analyses, table_every, crown_width_rm,
                     deck_vars.get("RESUME", "0") == "1")
    stepper = Stepper(lmp, params, loop["chunk"], out)
    side.run(stepper.steps())
    stepper.finish()
    lmp.close()
    side.write(Path(tables_dir), extra, {"workers": 1, "end_reason": stepper.end_reason,
                                         "live_wall_time_s": time.perf_counter() - t_start,
                                         "live_liggghts_s": stepper.seconds})


def _stepper_process(deck: str, deck_vars: dict[str, str], screen_fd: int, buf: Any,
                     sems: tuple[Any, Any, Any], meta: Any) -> None:
    """The LIGGGHTS process of a two-process live run."""
    t_start = time.perf_counter()
    free, filled, abort = sems
    out = Path(deck_vars["OUT"])
    try:
        lmp, params, loop = _start(deck, deck_vars, screen_fd)
        n = lmp.nlocal
        m_cap = 8 * n + 64  # at most 6 neighbours per sphere in 2D, 12 in 3D: 6 n pairs
        slots = Ring.slots_for(n, m_cap)
        meta.send({"params": params, "loop": loop, "n": n, "m_cap": m_cap, "slots": slots})
        for _ in range(slots):
            free.release()
        ring = Ring(buf, n, m_cap, slots, free, filled, abort)
        stepper = Stepper(lmp, params, loop["chunk"], out)
        for raw in stepper.steps():
            ring.put(raw)
        stepper.finish()
        lmp.close()
        meta.send({"end_reason": stepper.end_reason, "live_liggghts_s": stepper.seconds,
                   "live_stepper_wall_s": time.perf_counter() - t_start})
    except BaseException:
        abort.value = 1
        raise


def _analysis_process(deck_vars: dict[str, str], tables_dir: str, analyses: list[str],
                      table_every: int, crown_width_rm: float | None, extra: dict[str, Any],
                      buf: Any, sems: tuple[Any, Any, Any], meta: Any) -> None:
    """The analysis process of a two-process live run."""
    t_start = time.perf_counter()
    free, filled, abort = sems
    try:
        while not meta.poll(1.0):
            if abort.value:
                raise LiveError("the LIGGGHTS process stopped during its set-up")
        first = meta.recv()
        ring = Ring(buf, first["n"], first["m_cap"], first["slots"], free, filled, abort)
        out = Path(deck_vars["OUT"])
        side = _Analyses(out, first["params"], first["loop"], analyses, table_every,
                         crown_width_rm, deck_vars.get("RESUME", "0") == "1")
        side.run(ring.steps())
        while not meta.poll(1.0):
            if abort.value:
                raise LiveError("the LIGGGHTS process stopped before its last line")
        done = meta.recv()
        side.write(Path(tables_dir), extra, {"workers": 2, **done,
                                             "live_wall_time_s": time.perf_counter() - t_start})
    except BaseException:
        abort.value = 1
        raise


def run_live(deck: str, deck_args: Sequence[str], tables_dir: Path, analyses: Sequence[str],
             table_every: int, crown_width_rm: float | None = None,
             extra: dict[str, Any] | None = None, workers: int = 2) -> None:
    """Run an impact deck in-process with per-step analyses, in child processes.

    Parameters
    ----------
    deck : str
        The impact deck (``decks/impact.lig``), relative to the working directory.
    deck_args : sequence of str
        ``-var NAME VALUE`` triples; ``OUT`` is required.
    tables_dir : Path
        Where the tables and ``summary.json`` go.
    analyses : sequence of str
        Registered analysis names.
    table_every : int
        Snapshot interval, steps.
    crown_width_rm : float, optional
    extra : dict, optional
        More keys for run.json (scene name, ...).
    workers : int
        1: LIGGGHTS and the analyses take turns in one process; 2: LIGGGHTS steps in one
        process while the analyses work on the previous steps in another (two cores).

    Raises
    ------
    LiveError
        A child failed; the message names LIGGGHTS's ERROR line when there is one.
    """
    deck_vars = _deck_args(deck_args)
    if "OUT" not in deck_vars:
        raise ValueError("the deck arguments need -var OUT FOLDER")
    if workers not in (1, 2):
        raise ValueError(f"workers must be 1 or 2, got {workers}")
    out = Path(deck_vars["OUT"])
    out.mkdir(parents=True, exist_ok=True)
    ctx = multiprocessing.get_context("fork")
    read_fd, write_fd = os.pipe()
    if workers == 1:
        children = [ctx.Process(target=_live_child, args=(
            deck, deck_vars, str(tables_dir), list(analyses), int(table_every), crown_width_rm,
            extra or {}, write_fd))]
        children[0].start()
        os.close(write_fd)
    else:
        buf = mmap.mmap(-1, RING_BYTES)  # shared and anonymous: inherited by both children
        sems = (ctx.Semaphore(0), ctx.Semaphore(0), ctx.Value("i", 0))
        meta_a, meta_b = ctx.Pipe()
        stepper = ctx.Process(target=_stepper_process, args=(deck, deck_vars, write_fd, buf, sems,
                                                             meta_a))
        stepper.start()
        os.close(write_fd)  # the analysis process must not hold the screen pipe open
        analysis = ctx.Process(target=_analysis_process, args=(
            deck_vars, str(tables_dir), list(analyses), int(table_every), crown_width_rm,
            extra or {}, buf, sems, meta_b))
        analysis.start()
        children = [stepper, analysis]
    screen = ScreenFilter(read_fd)
    screen.pump(children)
    while any(c.is_alive() for c in children):
        # a child that died without a word (MPI_Abort) leaves the other waiting: stop it
        if any(c.exitcode not in (None, 0) for c in children):
            for c in children:
                if c.is_alive():
                    c.terminate()
        for c in children:
            c.join(0.2)
    failed = [c for c in children if c.exitcode != 0]
    if failed:
        error = screen.error or liggghts_error(out)
        raise LiveError(f"LIGGGHTS or the live analyses failed (exit {failed[0].exitcode}): {error}")


class ScreenFilter:
    """LIGGGHTS's screen output of a live run, passed on without the per-step lines.

    Every ``run 1`` prints a thermo header, a thermo line or two and a ``Loop time`` line; the
    rest (banner, set-up messages, warnings, errors) is copied to this process's stdout, the
    rule's log. The first line with ``ERROR`` is kept for the error message.
    """

    _NOISE = re.compile(r"^\s*(Step\s+Atoms\s*|\d+\s+\d+\s*|Loop time of .* for 1 steps .*|)$")

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.error: str | None = None

    def pump(self, children: Sequence[Any] = ()) -> None:
        """Copy until the pipe closes; if a child fails meanwhile, stop the others."""
        import select
        import sys

        pending = b""
        while True:
            ready, _, _ = select.select([self.fd], [], [], 0.5)
            if ready:
                chunk = os.read(self.fd, 1 << 16)
                if not chunk:
                    break
                pending += chunk
                *lines, pending = pending.split(b"\n")
                for line in lines:
                    self._line(line.decode(errors="replace") + "\n", sys.stdout)
            elif any(c.exitcode not in (None, 0) for c in children):
                for c in children:
                    if c.exitcode is None:
                        c.terminate()
        if pending:
            self._line(pending.decode(errors="replace"), sys.stdout)
        os.close(self.fd)
        sys.stdout.flush()

    def _line(self, line: str, stream: Any) -> None:
        if self.error is None and "ERROR" in line:
            self.error = line.strip()
        if not self._NOISE.match(line):
            stream.write(line)


def liggghts_error(out: Path) -> str:
    """The first ERROR line of a run folder's LIGGGHTS logs, with the log's name."""
    for name in (STEP_LOG, DECK_LOG):
        path = Path(out) / name
        if path.is_file():
            for line in path.read_text(errors="replace").splitlines():
                if "ERROR" in line:
                    return f"{path}: {line.strip()}"
    return f"no ERROR line in {Path(out) / STEP_LOG} or {Path(out) / DECK_LOG} (see the traceback above)"

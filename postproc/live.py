"""LIGGGHTS in-process: the impact deck stepped from Python, every step analysed in memory.

The paper computes its energies, transfers and openings "for each timestep"; text dumps every
step cost about 27x the run. Here the post-processor drives LIGGGHTS through its C library
(``libliggghts.so.3``, LAMMPS-style interface, bound with :mod:`ctypes`): it runs the very same
``decks/impact.lig`` with ``LIVE = 1`` (the deck stops after its set-up), then steps it with
``run 1 pre no post no`` and hands each step's particles and contacts to the analyses as a
:class:`~postproc.run.Run` frame source (:class:`LiveSource`), exactly like frames read from
dumps. At the end it runs ``decks/setup/finish.lig`` (end reason, final state, last line).

How a compute is current when read this way (LIGGGHTS 3.8.0, ``library.cpp``):
``lammps_extract_compute(ptr, "contacts", 2, 2)`` calls ``compute_local()`` when the compute
is stale; filling it re-evaluates the pair forces with history update and force application
off, so the trajectory is unchanged. The C interface does not give the local array's row
count: ``compute reduce sum`` and ``ave`` of ``c_contacts[1]`` (particle ids, never 0) give it
as sum / ave, and evaluating them first makes the contacts current, so they are computed once
per step. Atoms are re-ordered by LIGGGHTS from time to time: ids and views are re-read after
every step. A set-up (``run 0 post no``) precedes the loop; every step skips it (``pre no``),
which leaves the trajectory identical to the deck's own chunked loop
(``tests/integration/test_live.py`` compares final states bit for bit).

A LIGGGHTS error inside ``lammps_command`` ends the process with status 1 and no Python
exception, so :func:`run_live` runs LIGGGHTS and the analyses in a child process; the parent
surfaces the ERROR lines of LIGGGHTS's logs. Serial only: under MPI each rank would hold its
own atoms and contacts.
"""

from __future__ import annotations

import ctypes
import logging
import multiprocessing
import os
import pickle
import re
import time
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from postproc.frames import ContactFrame, ParticleFrame
from postproc.io.atomic import atomic_write_bytes
from postproc.layout import DECK_LOG, RunFolder

log = logging.getLogger(__name__)

LIBRARY = "libliggghts.so.3"
#: Log of the stepping loop, rewritten every end-check chunk (LIGGGHTS prints two lines per
#: ``run 1``); its ERROR line, if any, is what the parent reports.
STEP_LOG = "live.log"
#: Analysis state saved beside each checkpoint restart, for a resume that continues the counts.
STATE_NAME = "live_state.{step}.pkl"
_STATE_RE = re.compile(r"^live_state\.(\d+)\.pkl$")
#: Columns of ``compute contacts all pair/gran/local id force history delta``.
_C_ID1, _C_ID2, _C_F, _C_SHEAR, _C_DELTA, _C_NCOL = 0, 1, 3, 6, 9, 10
#: Per-atom wall-force arrays of the decks' ``fix wall/gran ... store_force yes``.
WALL_FORCE_FIXES = ("force_wall_bottom", "force_wall_left", "force_wall_right")


class LiveError(RuntimeError):
    """LIGGGHTS failed inside a live run (the message carries its ERROR line)."""


class Liggghts:
    """A LIGGGHTS instance in this process (ctypes binding of its C library interface).

    Parameters
    ----------
    args : sequence of str
        Command-line arguments (``-echo none -log none -screen none -var NAME VALUE ...``).
    library : str
        Shared library to load.
    """

    def __init__(self, args: Sequence[str], library: str = LIBRARY) -> None:
        lib = ctypes.CDLL(library)
        vp, cp = ctypes.c_void_p, ctypes.c_char_p
        lib.lammps_open_no_mpi.argtypes = [ctypes.c_int, ctypes.POINTER(cp), ctypes.POINTER(vp)]
        lib.lammps_close.argtypes = [vp]
        lib.lammps_file.argtypes = [vp, cp]
        lib.lammps_command.argtypes = [vp, cp]
        lib.lammps_command.restype = cp
        for name in ("lammps_extract_global", "lammps_extract_atom"):
            getattr(lib, name).argtypes = [vp, cp]
            getattr(lib, name).restype = vp
        lib.lammps_extract_compute.argtypes = [vp, cp, ctypes.c_int, ctypes.c_int]
        lib.lammps_extract_compute.restype = vp
        lib.lammps_extract_fix.argtypes = [vp, cp, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_int]
        lib.lammps_extract_fix.restype = vp
        lib.lammps_extract_variable.argtypes = [vp, cp, cp]
        lib.lammps_extract_variable.restype = vp
        lib.lammps_get_natoms.argtypes = [vp]
        self._lib = lib
        self._libc = ctypes.CDLL(None)
        argv = [b"liggghts", *(str(a).encode() for a in args)]
        self._argv = (cp * len(argv))(*argv)  # kept alive: LIGGGHTS keeps pointers into it
        self._ptr = vp()
        lib.lammps_open_no_mpi(len(argv), self._argv, ctypes.byref(self._ptr))

    # ------------------------------------------------------------ input
    def file(self, path: str | Path) -> None:
        """Run an input file (``include`` paths are relative to the working directory)."""
        self._lib.lammps_file(self._ptr, str(path).encode())

    def command(self, line: str) -> None:
        """Run one input line."""
        self._lib.lammps_command(self._ptr, line.encode())

    def close(self) -> None:
        if self._ptr:
            self._lib.lammps_close(self._ptr)
            self._ptr = ctypes.c_void_p()

    # ------------------------------------------------------------ extraction
    def _global(self, name: str, ctype: type) -> Any:
        return ctypes.cast(self._lib.lammps_extract_global(self._ptr, name.encode()),
                           ctypes.POINTER(ctype))[0]

    @property
    def step(self) -> int:
        """Current time step (bigint: int64)."""
        return int(self._global("ntimestep", ctypes.c_int64))

    @property
    def nlocal(self) -> int:
        return int(self._global("nlocal", ctypes.c_int))

    @property
    def dt(self) -> float:
        return float(self._global("dt", ctypes.c_double))

    def atom_vector(self, name: str, n: int, ctype: type = ctypes.c_double) -> np.ndarray:
        """Per-atom vector (``id``, ``type``: int; ``radius``, ``rmass``: double), a view, shape (n,)."""
        ptr = self._lib.lammps_extract_atom(self._ptr, name.encode())
        if not ptr:
            raise LiveError(f"LIGGGHTS has no per-atom vector '{name}'")
        return np.ctypeslib.as_array(ctypes.cast(ptr, ctypes.POINTER(ctype)), shape=(n,))

    def atom_array(self, name: str, n: int, cols: int = 3) -> np.ndarray:
        """Per-atom array (``x``, ``v``, ``omega``), a view of its contiguous block, shape (n, cols)."""
        ptr = self._lib.lammps_extract_atom(self._ptr, name.encode())
        if not ptr:
            raise LiveError(f"LIGGGHTS has no per-atom array '{name}'")
        rows = ctypes.cast(ptr, ctypes.POINTER(ctypes.POINTER(ctypes.c_double)))
        return np.ctypeslib.as_array(rows[0], shape=(n, cols))

    def fix_atom_array(self, fix: str, n: int, cols: int = 3) -> np.ndarray | None:
        """Per-atom array of a fix, a view (None if the fix does not exist)."""
        ptr = self._lib.lammps_extract_fix(self._ptr, fix.encode(), 1, 2, 0, 0)
        if not ptr or n == 0:
            return None
        rows = ctypes.cast(ptr, ctypes.POINTER(ctypes.POINTER(ctypes.c_double)))
        return np.ctypeslib.as_array(rows[0], shape=(n, cols))

    def compute_scalar(self, name: str) -> float:
        ptr = self._lib.lammps_extract_compute(self._ptr, name.encode(), 0, 0)
        if not ptr:
            raise LiveError(f"LIGGGHTS has no global compute '{name}'")
        return float(ctypes.cast(ptr, ctypes.POINTER(ctypes.c_double))[0])

    def compute_local_array(self, name: str, rows: int, cols: int) -> np.ndarray:
        """Local array of a compute (made current by the library), a view, shape (rows, cols)."""
        ptr = self._lib.lammps_extract_compute(self._ptr, name.encode(), 2, 2)
        if rows == 0:
            return np.empty((0, cols))
        if not ptr:
            raise LiveError(f"LIGGGHTS has no local compute '{name}'")
        first = ctypes.cast(ptr, ctypes.POINTER(ctypes.POINTER(ctypes.c_double)))[0]
        return np.ctypeslib.as_array(first, shape=(rows, cols))

    def variable(self, name: str) -> float:
        """Value of an equal-style variable."""
        ptr = self._lib.lammps_extract_variable(self._ptr, name.encode(), None)
        if not ptr:
            raise LiveError(f"LIGGGHTS has no equal-style variable '{name}'")
        value = float(ctypes.cast(ptr, ctypes.POINTER(ctypes.c_double))[0])
        self._libc.free(ctypes.c_void_p(ptr))  # library.cpp mallocs the value
        return value


class LiveSource:
    """Frames of a LIGGGHTS instance, one per step, computed as they are read.

    The instance must have run the impact deck's set-up (``LIVE = 1``). :meth:`pairs` runs the
    set-up of the loop (``run 0 post no``), yields the current step, then steps to ``n_steps``
    with the deck's end checks (KE_END, END_ON_REBOUND) at its chunk boundaries, evaluated on
    the same quantities as the deck's variables. Between chunks the step log is rewritten so
    it stays small.

    Parameters
    ----------
    lmp : Liggghts
    params : dict
        The deck's record (params.txt): n_steps, KE_END, END_ON_REBOUND, ...
    chunk : int
        End-check interval, steps (the deck's ``chunk``).
    table_every : int
        Snapshot interval, steps: table rows are recorded at its multiples and the last step.
    out : Path
        The run folder (for the step log).
    on_processed : callable, optional
        ``on_processed(step)`` is called once the consumer has processed the frame of
        ``step`` and asks for the next one (the live driver saves the analysis state there).
    skip_first : bool
        Do not yield the current step (a resumed run: it was analysed before the kill).
    """

    streaming = True

    def __init__(self, lmp: Liggghts, params: dict[str, Any], chunk: int, table_every: int,
                 out: Path, on_processed: Callable[[int], None] | None = None,
                 skip_first: bool = False) -> None:
        self.lmp = lmp
        self.n_steps = int(params["n_steps"])
        self.ke_end = float(params.get("KE_END", 0.0))
        self.end_on_rebound = int(params.get("END_ON_REBOUND", 0)) == 1
        self.chunk = int(chunk)
        self.table_every = int(table_every)
        self.out = Path(out)
        self.on_processed = on_processed
        self.skip_first = skip_first
        self.final_step: int | None = None
        self.end_reason = "t_end"
        self.ke_armed = False
        self.steps = np.empty(0, np.int64)  # unknown in advance
        self.step_seconds = 0.0  # wall time inside LIGGGHTS's steps and contact filling

    def __len__(self) -> int:
        return self.n_steps + 1

    def is_snapshot(self, step: int) -> bool:
        return step % self.table_every == 0 or step == self.final_step

    def _step_log(self) -> None:
        self.lmp.command(f"log {self.out / STEP_LOG}")

    def pairs(self, indices: Any = None, contacts: bool = True
              ) -> Iterator[tuple[ParticleFrame, ContactFrame | None]]:
        if indices is not None:
            raise ValueError("a live run is read once, in order: no frame selection")
        lmp = self.lmp
        self._step_log()
        # the loop's set-up: new outputs and fixes of the deck take effect, step 0 is dumped
        lmp.command("thermo_style custom step atoms")
        lmp.command("thermo_modify lost error norm no")
        lmp.command("thermo 0")
        lmp.command("compute live_rows_sum all reduce sum c_contacts[1]")
        lmp.command("compute live_rows_ave all reduce ave c_contacts[1]")
        lmp.command("run 0 post no")
        frame = self.frame()
        if frame[0].step >= self.n_steps:
            self.final_step = frame[0].step
        if not self.skip_first:
            yield frame
            self._processed(frame[0].step)
        while self.final_step is None:
            t0 = time.perf_counter()
            lmp.command("run 1 pre no post no")
            frame = self.frame()
            self.step_seconds += time.perf_counter() - t0
            step = frame[0].step
            if step >= self.n_steps or (step % self.chunk == 0 and self._end_check(*frame)):
                self.final_step = step
            yield frame
            self._processed(step)
            if step % self.chunk == 0:
                self._step_log()

    def _processed(self, step: int) -> None:
        if self.on_processed is not None:
            self.on_processed(step)

    def _end_check(self, p: ParticleFrame, c: ContactFrame) -> bool:
        """The deck's end checks (setup/run_loop.lig) on this step's state."""
        grains = ~p.is_projectile
        # ke + erotate/sphere of the grains, with the 3D components LIGGGHTS sums
        v2 = p.vx ** 2 + p.vy ** 2 + self._vz2
        ke = float((0.5 * p.mass * v2 + 0.2 * p.mass * p.radius ** 2 * self._om2)[grains].sum())
        if ke >= self.ke_end:
            self.ke_armed = True
        if self.ke_end > 0 and self.ke_armed and ke < self.ke_end:
            self.end_reason = "ke_end"
            return True
        if self.end_on_rebound:
            pid = p.id[p.is_projectile]
            touching = c.delta > 0
            n_proj = int((np.isin(c.id1[touching], pid) | np.isin(c.id2[touching], pid)).sum())
            if float(p.vy[p.is_projectile].sum()) > 0 and n_proj == 0:
                self.end_reason = "rebound"
                return True
        return False

    def frame(self) -> tuple[ParticleFrame, ContactFrame]:
        """This step's particles (by id) and contact rows; views where LIGGGHTS's order allows."""
        lmp = self.lmp
        n = lmp.nlocal
        step = lmp.step
        ids = lmp.atom_vector("id", n, ctypes.c_int)
        order = None if n < 2 or bool(np.all(ids[1:] > ids[:-1])) else np.argsort(ids, kind="stable")

        def by_id(a: np.ndarray) -> np.ndarray:
            return a if order is None else a[order]

        x, v, om = lmp.atom_array("x", n), lmp.atom_array("v", n), lmp.atom_array("omega", n)
        fw = np.zeros((n, 3))
        for fix in WALL_FORCE_FIXES:
            arr = lmp.fix_atom_array(fix, n)
            if arr is not None:
                fw += arr
        self._vz2 = by_id(v[:, 2]) ** 2
        self._om2 = by_id((om * om).sum(axis=1))
        p = ParticleFrame(step, by_id(ids).astype(np.int64), by_id(lmp.atom_vector("type", n, ctypes.c_int)).astype(np.int64),
                          by_id(lmp.atom_vector("radius", n)), by_id(lmp.atom_vector("rmass", n)),
                          by_id(x[:, 0]), by_id(x[:, 1]), by_id(v[:, 0]), by_id(v[:, 1]),
                          by_id(om[:, 2]), by_id(fw[:, 0]), by_id(fw[:, 1]))
        if order is not None and n > 1 and np.any(np.diff(p.id) == 0):
            raise LiveError(f"step {step}: duplicate particle ids")
        total = lmp.compute_scalar("live_rows_sum")
        mean = lmp.compute_scalar("live_rows_ave")
        m = int(round(total / mean)) if mean > 0 else 0
        a = lmp.compute_local_array("contacts", m, _C_NCOL)
        c = ContactFrame(step, a[:, _C_ID1].astype(np.int64), a[:, _C_ID2].astype(np.int64),
                         a[:, _C_F], a[:, _C_F + 1], a[:, _C_F + 2],
                         a[:, _C_SHEAR], a[:, _C_SHEAR + 1], a[:, _C_SHEAR + 2], a[:, _C_DELTA])
        return p, c

    def finish(self) -> None:
        """The deck's end: end reason, last step, final state (decks/setup/finish.lig)."""
        lmp = self.lmp
        lmp.command(f"log {self.out / DECK_LOG} append")
        lmp.command(f"variable end_reason string {self.end_reason}")
        # `include` through lammps_command only pushes the file on the input stack (the file
        # loop reads it); lammps_file runs it
        lmp.file("decks/setup/finish.lig")


# ---------------------------------------------------------------------------- the live driver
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
        if items[k] == "-var" and k + 2 < len(items) + 1:
            out[items[k + 1]] = items[k + 2]
            k += 3
        else:
            raise ValueError(f"deck arguments must be -var NAME VALUE triples, got {items[k:k + 3]}")
    return out


def _live_child(deck: str, deck_vars: dict[str, str], tables_dir: str, analyses: list[str],
                table_every: int, crown_width_rm: float | None, extra: dict[str, Any],
                screen_fd: int | None = None) -> None:
    """Body of the child process: set-up, stepping with analyses, tables, run.json."""
    from postproc.analysis.base import Runner, build
    from postproc.io.runinfo import parse_params, write_run_json
    from postproc.pipeline import write_tables
    from postproc.run import Run

    out = Path(deck_vars["OUT"])
    resume = deck_vars.get("RESUME", "0") == "1"
    if screen_fd is not None:
        # LIGGGHTS's screen is this process's stdout: the parent's pipe, unbuffered, since an
        # error ends the process through MPI_Abort without flushing stdio
        os.dup2(screen_fd, 1)
        libc = ctypes.CDLL(None)
        libc.setvbuf(ctypes.c_void_p.in_dll(libc, "stdout"), None, 2, 0)  # _IONBF
    argv = ["-echo", "none", "-log", "none"]
    for name, value in {**deck_vars, "LIVE": "1"}.items():
        argv += ["-var", name, value]
    t_start = time.perf_counter()
    lmp = Liggghts(argv)
    lmp.file(deck)
    params, units, _ = parse_params(out / "params.txt")
    info = {"params": params, "dt": params["dt"], "units": units}
    chunk = int(lmp.variable("chunk"))
    resumed_state = None
    if resume:
        step0 = lmp.step
        path = _state_path(out, step0)
        if not path.is_file():
            raise LiveError(f"{path}: no saved analysis state for the checkpoint of step {step0}")
        resumed_state = pickle.loads(path.read_bytes())
    ckpt = int(lmp.variable("ckpt_steps")) if int(params.get("CHECKPOINT", 0)) == 1 else 0
    holder: dict[str, Any] = {}

    def on_processed(step: int) -> None:
        runner = holder.get("runner")
        if not (ckpt and step > 0 and step % ckpt == 0 and runner is not None
                and runner.last_step == step):
            return
        state = {"analyses": runner.analyses, "run": holder["run"].stream_state(), "step": step,
                 "snapshot_steps": runner.snapshot_steps()}
        atomic_write_bytes(_state_path(out, step), pickle.dumps(state, pickle.HIGHEST_PROTOCOL))
        for old, path in saved_states(out).items():
            if old < step:
                path.unlink(missing_ok=True)

    source = LiveSource(lmp, params, chunk, table_every, out, on_processed, skip_first=resume)
    run = Run(RunFolder(out), info, source, crown_width_rm)
    if resumed_state is not None:
        run.restore_stream_state(resumed_state["run"])
        runner = Runner(resumed_state["analyses"], steps=resumed_state["snapshot_steps"])
    else:
        runner = Runner(build(analyses))
    holder.update(runner=runner, run=run)
    runner.run(run.frames(), run, resume=resumed_state is not None)
    source.finish()
    lmp.close()
    wall = time.perf_counter() - t_start
    write_tables(run, runner.steps, runner.analyses, Path(tables_dir),
                 extra={"mode": "live", "table_every": table_every, **extra})
    write_run_json(out, extra={**extra, "mode": "live", "live_wall_time_s": wall,
                               "live_step_seconds": source.step_seconds,
                               "table_every": table_every, "end_reason": source.end_reason})


def run_live(deck: str, deck_args: Sequence[str], tables_dir: Path, analyses: Sequence[str],
             table_every: int, crown_width_rm: float | None = None,
             extra: dict[str, Any] | None = None) -> None:
    """Run an impact deck in-process with per-step analyses, in a child process.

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

    Raises
    ------
    LiveError
        The child failed; the message names the log and LIGGGHTS's ERROR line.
    """
    deck_vars = _deck_args(deck_args)
    if "OUT" not in deck_vars:
        raise ValueError("the deck arguments need -var OUT FOLDER")
    out = Path(deck_vars["OUT"])
    out.mkdir(parents=True, exist_ok=True)
    ctx = multiprocessing.get_context("fork")
    read_fd, write_fd = os.pipe()
    child = ctx.Process(target=_live_child, args=(deck, deck_vars, str(tables_dir), list(analyses),
                                                  int(table_every), crown_width_rm, extra or {},
                                                  write_fd))
    child.start()
    os.close(write_fd)
    screen = ScreenFilter(read_fd)
    screen.pump()  # until the child closes its end (it exits)
    child.join()
    if child.exitcode != 0:
        error = screen.error or liggghts_error(out)
        raise LiveError(f"LIGGGHTS or the live analyses failed (exit {child.exitcode}): {error}")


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

    def pump(self) -> None:
        import sys

        with os.fdopen(self.fd, "r", errors="replace") as stream:
            for line in stream:
                if self.error is None and "ERROR" in line:
                    self.error = line.strip()
                if not self._NOISE.match(line):
                    sys.stdout.write(line)
        sys.stdout.flush()


def liggghts_error(out: Path) -> str:
    """The first ERROR line of a run folder's LIGGGHTS logs, with the log's name."""
    for name in (STEP_LOG, DECK_LOG):
        path = Path(out) / name
        if path.is_file():
            for line in path.read_text(errors="replace").splitlines():
                if "ERROR" in line:
                    return f"{path}: {line.strip()}"
    return f"no ERROR line in {Path(out) / STEP_LOG} or {Path(out) / DECK_LOG} (see the traceback above)"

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
import mmap
import multiprocessing
import os
import pickle
import re
import time
from pathlib import Path
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator, Sequence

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
        self._views: dict[tuple, np.ndarray] = {}  # (kind, address, shape) -> numpy view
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

    def _view(self, address: int, shape: tuple[int, ...], dtype: type) -> np.ndarray:
        """A numpy view of LIGGGHTS memory, made once per (address, shape): LIGGGHTS moves an
        array only when it grows it, and building a view costs more than reading it."""
        key = (address, shape, dtype)
        view = self._views.get(key)
        if view is None:
            count = int(np.prod(shape))
            buf = (ctypes.c_char * (count * np.dtype(dtype).itemsize)).from_address(address)
            view = np.frombuffer(buf, dtype=dtype, count=count).reshape(shape)
            if len(self._views) > 256:
                self._views.clear()
            self._views[key] = view
        return view

    def atom_vector(self, name: str, n: int, dtype: type = np.float64) -> np.ndarray:
        """Per-atom vector (``id``, ``type``: int32; ``radius``, ``rmass``: float64), a view, shape (n,)."""
        ptr = self._lib.lammps_extract_atom(self._ptr, name.encode())
        if not ptr:
            raise LiveError(f"LIGGGHTS has no per-atom vector '{name}'")
        return self._view(ptr, (n,), dtype)

    def _rows_view(self, ptr: int, n: int, cols: int) -> np.ndarray:
        first = ctypes.c_void_p.from_address(ptr).value  # double** -> its contiguous block
        return self._view(first, (n, cols), np.float64)

    def atom_array(self, name: str, n: int, cols: int = 3) -> np.ndarray:
        """Per-atom array (``x``, ``v``, ``omega``), a view of its contiguous block, shape (n, cols)."""
        ptr = self._lib.lammps_extract_atom(self._ptr, name.encode())
        if not ptr:
            raise LiveError(f"LIGGGHTS has no per-atom array '{name}'")
        return self._rows_view(ptr, n, cols)

    def fix_atom_array(self, fix: str, n: int, cols: int = 3) -> np.ndarray | None:
        """Per-atom array of a fix, a view (None if the fix does not exist)."""
        ptr = self._lib.lammps_extract_fix(self._ptr, fix.encode(), 1, 2, 0, 0)
        if not ptr or n == 0:
            return None
        return self._rows_view(ptr, n, cols)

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
        return self._rows_view(ptr, rows, cols)

    def variable(self, name: str) -> float:
        """Value of an equal-style variable."""
        ptr = self._lib.lammps_extract_variable(self._ptr, name.encode(), None)
        if not ptr:
            raise LiveError(f"LIGGGHTS has no equal-style variable '{name}'")
        value = float(ctypes.cast(ptr, ctypes.POINTER(ctypes.c_double))[0])
        self._libc.free(ctypes.c_void_p(ptr))  # library.cpp mallocs the value
        return value


@dataclass
class RawStep:
    """One step as LIGGGHTS holds it: atom order, views (or copies in a ring slot).

    Attributes
    ----------
    step : int
    ids : numpy.ndarray
        Shape (n,), atom ids in LIGGGHTS's current atom order.
    x, v, omega : numpy.ndarray
        Shape (n, 3): positions (m), velocities (m/s), angular velocities (rad/s).
    fwall : numpy.ndarray or None
        Shape (n, 3): sum of the wall forces on each atom (N); None without walls.
    contacts : numpy.ndarray
        Shape (m, 10): the rows of ``compute contacts`` (id1, id2, periodic, force, history, delta).
    constants : tuple of numpy.ndarray or None
        (type, radius, rmass), atom order, when the atoms were re-ordered since the last step
        (or on the first); None otherwise.
    final : bool
        The last step of the run.
    """

    step: int
    ids: np.ndarray
    x: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    fwall: np.ndarray | None
    contacts: np.ndarray
    constants: tuple[np.ndarray, np.ndarray, np.ndarray] | None
    final: bool = False


class Stepper:
    """Steps a LIGGGHTS instance that has run the impact deck's set-up (``LIVE = 1``).

    :meth:`steps` runs the loop's set-up (``run 0 post no``: the deck's outputs and fixes take
    effect, step 0 is dumped), yields the current step, then steps with ``run 1 pre no post no``
    to ``n_steps``, with the deck's end checks (KE_END, END_ON_REBOUND; decks/setup/run_loop.lig)
    at its chunk boundaries, on the same quantities as the deck's variables. Between chunks the
    step log is rewritten so that it stays small.

    Parameters
    ----------
    lmp : Liggghts
    params : dict
        The deck's record (params.txt): n_steps, KE_END, END_ON_REBOUND, ...
    chunk : int
        End-check interval, steps (the deck's ``chunk``).
    out : Path
        The run folder (for the step log).
    """

    def __init__(self, lmp: Liggghts, params: dict[str, Any], chunk: int, out: Path) -> None:
        self.lmp = lmp
        self.n_steps = int(params["n_steps"])
        self.ke_end = float(params.get("KE_END", 0.0))
        self.end_on_rebound = int(params.get("END_ON_REBOUND", 0)) == 1
        self.chunk = int(chunk)
        self.out = Path(out)
        self.end_reason = "t_end"
        self.ke_armed = False
        self.seconds = 0.0  # wall time inside LIGGGHTS: the steps and the contact filling
        self._ids: np.ndarray | None = None
        self._constants: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._wall_fixes: list[str] = []

    def _step_log(self) -> None:
        self.lmp.command(f"log {self.out / STEP_LOG}")

    def steps(self) -> Iterator[RawStep]:
        """Every step from the current one, as views of LIGGGHTS's memory (valid until the
        next step)."""
        lmp = self.lmp
        self._step_log()
        lmp.command("thermo_style custom step atoms")
        lmp.command("thermo_modify lost error norm no")
        lmp.command("thermo 0")
        lmp.command("compute live_rows_sum all reduce sum c_contacts[1]")
        lmp.command("compute live_rows_ave all reduce ave c_contacts[1]")
        lmp.command("run 0 post no")
        raw = self.raw()
        raw.final = raw.step >= self.n_steps
        yield raw
        while not raw.final:
            t0 = time.perf_counter()
            lmp.command("run 1 pre no post no")
            raw = self.raw()
            self.seconds += time.perf_counter() - t0
            if raw.step % self.chunk == 0:
                raw.final = self._end_check(raw)
                self._step_log()
            raw.final = raw.final or raw.step >= self.n_steps
            yield raw

    def raw(self) -> RawStep:
        """This step's arrays (views), and the per-atom constants when the atoms moved."""
        lmp = self.lmp
        n = lmp.nlocal
        ids = lmp.atom_vector("id", n, np.int32)
        constants = None
        if self._ids is None or self._ids.shape != ids.shape or not np.array_equal(self._ids, ids):
            self._ids = ids.copy()
            self._constants = (lmp.atom_vector("type", n, np.int32).copy(),
                               lmp.atom_vector("radius", n).copy(), lmp.atom_vector("rmass", n).copy())
            self._wall_fixes = [f for f in WALL_FORCE_FIXES if lmp.fix_atom_array(f, n) is not None]
            constants = self._constants
        fwall = None
        for fix in self._wall_fixes:
            arr = lmp.fix_atom_array(fix, n)
            fwall = arr.copy() if fwall is None else fwall + arr
        total = lmp.compute_scalar("live_rows_sum")  # fills the contacts (once per step)
        mean = lmp.compute_scalar("live_rows_ave")
        m = int(round(total / mean)) if mean > 0 else 0
        return RawStep(lmp.step, ids, lmp.atom_array("x", n), lmp.atom_array("v", n),
                       lmp.atom_array("omega", n), fwall,
                       lmp.compute_local_array("contacts", m, _C_NCOL), constants)

    def _end_check(self, raw: RawStep) -> bool:
        """The deck's end checks (setup/run_loop.lig) on this step's state."""
        kind, radius, mass = self._constants  # type: ignore[misc]
        grains = kind == 1
        # ke + erotate/sphere of the grains, with every component LIGGGHTS sums
        ke = float((0.5 * mass * (raw.v * raw.v).sum(axis=1)
                    + 0.2 * mass * radius ** 2 * (raw.omega * raw.omega).sum(axis=1))[grains].sum())
        if ke >= self.ke_end:
            self.ke_armed = True
        if self.ke_end > 0 and self.ke_armed and ke < self.ke_end:
            self.end_reason = "ke_end"
            return True
        if self.end_on_rebound:
            proj = raw.ids[kind == 2]
            c = raw.contacts
            touching = c[:, _C_DELTA] > 0
            ends = np.concatenate([c[touching, _C_ID1], c[touching, _C_ID2]])
            if float(raw.v[kind == 2, 1].sum()) > 0 and not np.isin(ends, proj).any():
                self.end_reason = "rebound"
                return True
        return False

    def finish(self) -> None:
        """The deck's end: end reason, last step, final state (decks/setup/finish.lig)."""
        lmp = self.lmp
        lmp.command(f"log {self.out / DECK_LOG} append")
        lmp.command(f"variable end_reason string {self.end_reason}")
        # `include` through lammps_command only pushes the file on the input stack (the file
        # loop reads it); lammps_file runs it
        lmp.file("decks/setup/finish.lig")


class FrameBuilder:
    """Raw steps (atom order) to frames (ParticleFrame by id, ContactFrame).

    The id order is worked out again only when the atoms were re-ordered (the raw step carries
    its constants then). Unsorted atoms give copies; sorted ones, and every contact column,
    are views of the raw step's arrays.
    """

    def __init__(self) -> None:
        self._order: np.ndarray | None = None

    def build(self, raw: RawStep) -> tuple[ParticleFrame, ContactFrame]:
        if raw.constants is not None:
            ids = raw.ids
            n = ids.size
            self._order = (None if n < 2 or bool(np.all(ids[1:] > ids[:-1]))
                           else np.argsort(ids, kind="stable"))
            self._id64 = self._by_id(ids).astype(np.int64)
            if n > 1 and np.any(np.diff(self._id64) == 0):
                raise LiveError(f"step {raw.step}: duplicate particle ids")
            kind, radius, mass = raw.constants
            self._type = self._by_id(kind).astype(np.int64)
            self._radius, self._mass = self._by_id(radius).copy(), self._by_id(mass).copy()
            self._zeros = np.zeros(n)
        by_id = self._by_id
        x, v, om = raw.x, raw.v, raw.omega
        fwx = fwy = self._zeros
        if raw.fwall is not None:
            fwx, fwy = by_id(raw.fwall[:, 0]), by_id(raw.fwall[:, 1])
        p = ParticleFrame(raw.step, self._id64, self._type, self._radius, self._mass,
                          by_id(x[:, 0]), by_id(x[:, 1]), by_id(v[:, 0]), by_id(v[:, 1]),
                          by_id(om[:, 2]), fwx, fwy)
        a = raw.contacts
        c = ContactFrame(raw.step, a[:, _C_ID1].astype(np.int64), a[:, _C_ID2].astype(np.int64),
                         a[:, _C_F], a[:, _C_F + 1], a[:, _C_F + 2],
                         a[:, _C_SHEAR], a[:, _C_SHEAR + 1], a[:, _C_SHEAR + 2], a[:, _C_DELTA])
        return p, c

    def _by_id(self, a: np.ndarray) -> np.ndarray:
        return a if self._order is None else a[self._order]


class LiveSource:
    """Frames of a live run, one per step, as a :class:`~postproc.run.Run` source.

    Parameters
    ----------
    steps : iterable of RawStep
        The steps, in order: a :class:`Stepper`'s in this process, or a :class:`Ring`'s filled
        by a stepper in another process.
    n_steps : int
        Last step of the run (for ``len``).
    table_every : int
        Snapshot interval, steps: table rows are recorded at its multiples and the last step.
    on_processed : callable, optional
        ``on_processed(step)`` is called once the consumer has processed the frame of
        ``step`` and asks for the next one (the live driver saves the analysis state there).
    skip_first : bool
        Do not yield the first step (a resumed run: it was analysed before the kill).
    """

    streaming = True

    def __init__(self, steps: Iterable[RawStep], n_steps: int, table_every: int,
                 on_processed: Callable[[int], None] | None = None,
                 skip_first: bool = False) -> None:
        self._raw = steps
        self.n_steps = int(n_steps)
        self.table_every = int(table_every)
        self.on_processed = on_processed
        self.skip_first = skip_first
        self.final_step: int | None = None
        self.steps = np.empty(0, np.int64)  # unknown in advance
        self.builder = FrameBuilder()

    def __len__(self) -> int:
        return self.n_steps + 1

    def is_snapshot(self, step: int) -> bool:
        return step % self.table_every == 0 or step == self.final_step

    def pairs(self, indices: Any = None, contacts: bool = True
              ) -> Iterator[tuple[ParticleFrame, ContactFrame | None]]:
        if indices is not None:
            raise ValueError("a live run is read once, in order: no frame selection")
        for k, raw in enumerate(self._raw):
            frame = self.builder.build(raw)  # before the skip: it carries the constants
            if raw.final:
                self.final_step = raw.step
            if k == 0 and self.skip_first:
                continue
            yield frame
            if self.on_processed is not None:
                self.on_processed(raw.step)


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


# ---------------------------------------------------------------------------- two processes
#: Virtual size of the shared ring of the two-process live run; only the slots used are
#: touched (and so take memory).
RING_BYTES = 1 << 30
RING_SLOTS = 16
_HEADER = 8  # int64 per slot: step, n, m, final, has constants, has wall forces


class Ring:
    """Raw steps passed from the LIGGGHTS process to the analysis process in shared memory.

    ``slots`` slots, each a header and float64 blocks for ids, x, v, omega, wall forces, the
    per-atom constants (sent only after a re-ordering) and up to ``m_cap`` contact rows. The
    writer waits for a free slot, the reader for a filled one; a slot is given back when the
    reader asks for the next step, once the frame built on it has been analysed. Either side
    gives up when ``abort`` is set (the other process failed).
    """

    def __init__(self, buf: Any, n: int, m_cap: int, slots: int, free: Any, filled: Any,
                 abort: Any) -> None:
        self.n, self.m_cap, self.slots = n, m_cap, slots
        self.free, self.filled, self.abort = free, filled, abort
        floats = 16 * n + _C_NCOL * m_cap
        self.slot_bytes = 8 * (_HEADER + floats)
        self._slots = []
        for k in range(slots):
            base = k * self.slot_bytes
            head = np.frombuffer(buf, np.int64, _HEADER, base)
            data = np.frombuffer(buf, np.float64, floats, base + 8 * _HEADER)
            parts, at = {}, 0
            for name, size in (("ids", n), ("x", 3 * n), ("v", 3 * n), ("omega", 3 * n),
                               ("fwall", 3 * n), ("type", n), ("radius", n), ("mass", n),
                               ("contacts", _C_NCOL * m_cap)):
                parts[name] = data[at:at + size]
                at += size
            self._slots.append((head, parts))
        self.written = self.read = 0

    @staticmethod
    def slots_for(n: int, m_cap: int) -> int:
        slot = 8 * (_HEADER + 16 * n + _C_NCOL * m_cap)
        return max(2, min(RING_SLOTS, RING_BYTES // slot))

    def _wait(self, sem: Any) -> None:
        while not sem.acquire(timeout=1.0):
            if self.abort.value:
                raise LiveError("the other process of the live run stopped")

    def put(self, raw: RawStep) -> None:
        n, m = raw.ids.size, raw.contacts.shape[0]
        if n != self.n:
            raise LiveError(f"step {raw.step}: {n} atoms, the run started with {self.n} (lost atoms?)")
        if m > self.m_cap:
            raise LiveError(f"step {raw.step}: {m} contact rows, more than the ring's {self.m_cap}")
        self._wait(self.free)
        head, parts = self._slots[self.written % self.slots]
        head[:6] = (raw.step, n, m, raw.final, raw.constants is not None, raw.fwall is not None)
        parts["ids"][:] = raw.ids
        parts["x"][:] = raw.x.reshape(-1)
        parts["v"][:] = raw.v.reshape(-1)
        parts["omega"][:] = raw.omega.reshape(-1)
        if raw.fwall is not None:
            parts["fwall"][:] = raw.fwall.reshape(-1)
        if raw.constants is not None:
            for name, values in zip(("type", "radius", "mass"), raw.constants):
                parts[name][:] = values
        parts["contacts"][:_C_NCOL * m] = raw.contacts.reshape(-1)
        self.filled.release()
        self.written += 1

    def steps(self) -> Iterator[RawStep]:
        """The steps written, in order; each slot is free again once the next one is asked for."""
        while True:
            self._wait(self.filled)
            head, parts = self._slots[self.read % self.slots]
            step, n, m, final, has_constants, has_fwall = (int(v) for v in head[:6])
            constants = ((parts["type"].astype(np.int32), parts["radius"], parts["mass"])
                         if has_constants else None)
            raw = RawStep(step, parts["ids"].astype(np.int32), parts["x"].reshape(n, 3),
                          parts["v"].reshape(n, 3), parts["omega"].reshape(n, 3),
                          parts["fwall"].reshape(n, 3) if has_fwall else None,
                          parts["contacts"][:_C_NCOL * m].reshape(m, _C_NCOL), constants,
                          bool(final))
            yield raw
            self.free.release()
            self.read += 1
            if raw.final:
                return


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

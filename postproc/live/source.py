"""A live run as a frame source: LIGGGHTS stepped, its raw arrays, frames by id.

:class:`Stepper` steps LIGGGHTS (in this process) and yields :class:`RawStep` s, views of its
memory in its atom order; :class:`FrameBuilder` turns them into the frames every analysis reads
(:class:`~postproc.frames.ParticleFrame` by id, :class:`~postproc.frames.ContactFrame`);
:class:`LiveSource` is the :class:`~postproc.run.Run` source over any stream of raw steps (a
stepper's in this process, or a :class:`~postproc.live.ring.Ring` filled by another process).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np

from postproc.frames import ContactFrame, ParticleFrame
from postproc.layout import DECK_LOG
from postproc.live.library import Liggghts, LiveError

#: Log of the stepping loop, rewritten every end-check chunk (LIGGGHTS prints two lines per
#: ``run 1``); its ERROR line, if any, is what the parent reports.
STEP_LOG = "live.log"
#: Columns of ``compute contacts all pair/gran/local id force history delta``.
_C_ID1, _C_ID2, _C_F, _C_SHEAR, _C_DELTA, _C_NCOL = 0, 1, 3, 6, 9, 10
#: Per-atom wall-force arrays of the decks' ``fix wall/gran ... store_force yes``.
WALL_FORCE_FIXES = ("force_wall_bottom", "force_wall_left", "force_wall_right")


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



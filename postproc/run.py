"""A run: its parameters, material, walls, impact point, crowns and frames, behind one object.

:meth:`Run.open` reads a finished run folder (``run.json`` and the dumps).
:meth:`Run.frames` is the one iterator over its frames that every consumer uses (``analyse``,
VTK, pictures, benchmarks): it yields one :class:`~postproc.state.FrameState` per particle
frame, with the contact frame of the same step. Frames come from a *source*; here the source is
the dumps (:class:`DumpSource`, each frame parsed once, one frame in memory). A live LIGGGHTS
run is a second source with the same ``pairs``/``steps`` interface, so that analyses never know
which one fed them.
"""

from __future__ import annotations

import json
import logging
from functools import cached_property
from pathlib import Path
from typing import Any, Iterable, Iterator, Protocol, Sequence

import numpy as np
import pandas as pd

from postproc.frames import ContactFrame, ParticleFrame
from postproc.geometry import DEFAULT_CROWN_WIDTH_RM, Crowns, ImpactPoint, fallback_impact_point, first_impact
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS, PROJECTILE_COLUMNS
from postproc.io.dump import DumpError, DumpReader
from postproc.layout import RunFolder
from postproc.material import Material, gravity_of
from postproc.state import FrameState
from postproc.walls import Walls

log = logging.getLogger(__name__)


#: Frames a streaming source holds in memory while looking for the first impact frame.
STREAM_HOLD_FRAMES = 20000


class IncompleteRunError(ValueError):
    """The run folder lacks run.json or a needed output."""


class FrameSource(Protocol):
    """Where frames come from: dumps on disk, or a live LIGGGHTS."""

    steps: np.ndarray

    def __len__(self) -> int: ...

    def pairs(self, indices: Iterable[int] | None = None, contacts: bool = True
              ) -> Iterator[tuple[ParticleFrame, ContactFrame | None]]: ...


class DumpSource:
    """Frames of a run folder's particle and contact dumps, paired by step.

    Particle frames drive the iteration; a particle step without a contact frame gives
    ``None`` for contacts (logged once); contact frames at other steps are skipped.

    Parameters
    ----------
    particles : DumpReader
    contacts : DumpReader or None
    """

    def __init__(self, particles: DumpReader, contacts: DumpReader | None) -> None:
        self.particles = particles
        self.contacts = contacts
        self.steps = particles.steps
        self._contact_index = ({} if contacts is None
                               else {int(s): k for k, s in enumerate(contacts.steps)})
        self.truncated_at: int | None = None  #: last step kept when the dumps were cut

    def stop_at_common_end(self) -> None:
        """Keep only the particle frames up to the last step complete in every dump (a
        truncated run read with ``allow_truncated``)."""
        if self.contacts is None or len(self.contacts) == 0:
            return
        last = min(int(self.particles.steps[-1]), int(self.contacts.steps[-1]))
        self.steps = self.particles.steps[self.particles.steps <= last]
        self.truncated_at = last

    @classmethod
    def open(cls, folder: RunFolder, allow_truncated: bool = False) -> DumpSource | None:
        """The dumps of ``folder``; None without a particle dump (projectile-only runs)."""
        if not folder.particles.is_file():
            return None
        preader = DumpReader(folder.particles, PARTICLE_COLUMNS, allow_truncated=allow_truncated)
        if len(preader) == 0:
            raise DumpError(f"{folder.particles}: no complete frame")
        creader = (DumpReader(folder.contacts, CONTACT_COLUMNS, allow_truncated=allow_truncated)
                   if folder.contacts.is_file() else None)
        source = cls(preader, creader)
        if allow_truncated:
            source.stop_at_common_end()
        return source

    def __len__(self) -> int:
        return len(self.steps)

    def pairs(self, indices: Iterable[int] | None = None, contacts: bool = True
              ) -> Iterator[tuple[ParticleFrame, ContactFrame | None]]:
        """(ParticleFrame, ContactFrame or None) of the frames ``indices`` (increasing; all by
        default), each parsed once; ``contacts=False`` leaves the contact dump unread."""
        warned = False
        for k in range(len(self)) if indices is None else indices:
            p = ParticleFrame.from_raw(self.particles.read(int(k)))
            c = None
            if contacts and self.contacts is not None:
                j = self._contact_index.get(int(p.step))
                if j is None:
                    if not warned:
                        log.warning("%s has no frame at step %d (and maybe others): contacts "
                                    "missing there", self.contacts.path, p.step)
                        warned = True
                else:
                    c = ContactFrame.from_raw(self.contacts.read(j))
            yield p, c


class FrameListSource:
    """Frames held in memory: hand-made frames for tests and examples (same interface as the
    dumps)."""

    def __init__(self, frames: Sequence[tuple[ParticleFrame, ContactFrame | None]]) -> None:
        self._frames = list(frames)
        self.steps = np.array([p.step for p, _ in self._frames], dtype=np.int64)

    def __len__(self) -> int:
        return len(self._frames)

    def pairs(self, indices: Iterable[int] | None = None, contacts: bool = True
              ) -> Iterator[tuple[ParticleFrame, ContactFrame | None]]:
        for k in range(len(self)) if indices is None else indices:
            p, c = self._frames[int(k)]
            yield p, (c if contacts else None)


def load_run_json(run_dir: Path) -> dict[str, Any]:
    """Read RUN_DIR/run.json; its absence marks an incomplete run."""
    path = RunFolder(run_dir).run_json
    if not path.is_file():
        raise IncompleteRunError(f"{path} is missing: the run is incomplete (LIGGGHTS did not "
                                 "finish, or `postproc provenance` was not run)")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise IncompleteRunError(f"{path}: not valid JSON ({exc})") from None


def read_projectile_log(path: Path) -> pd.DataFrame:
    """Read projectile.txt (a '#' title line, then PROJECTILE_COLUMNS rows)."""
    path = Path(path)
    with open(path) as handle:
        title = handle.readline().lstrip("#").split()
    expected = [c.header for c in PROJECTILE_COLUMNS]
    if title != expected:
        raise DumpError(f"{path}: columns {title} do not match the contract {expected}")
    df = pd.read_csv(path, sep=r"\s+", comment="#", header=None,
                     names=[c.name for c in PROJECTILE_COLUMNS], engine="c")
    values = df.to_numpy(dtype=float, na_value=np.nan)
    bad = ~np.isfinite(values)
    if bad.any():
        row, col = (int(v[0]) for v in np.nonzero(bad))
        raise DumpError(f"{path}: line {_data_line(path, row)}: {PROJECTILE_COLUMNS[col].name} is not a "
                        "finite number (a corrupt or cut file)")
    for c in PROJECTILE_COLUMNS:
        df[c.name] = df[c.name].astype(c.dtype)
    return df


def _data_line(path: Path, row: int) -> int:
    """1-based line number of data row ``row`` of projectile.txt (comment lines skipped)."""
    seen = -1
    with open(path, "rb") as handle:
        for number, line in enumerate(handle, 1):
            if line.strip() and not line.startswith(b"#"):
                seen += 1
                if seen == row:
                    return number
    return row + 2


def scene_crown_width_rm(info: dict[str, Any]) -> float:
    """Crown width in Rm recorded with a run (its scene's ``crowns.width_rm``), else the paper's."""
    scene = info.get("scene") or {}
    return float((scene.get("crowns") or {}).get("width_rm", DEFAULT_CROWN_WIDTH_RM))


class Run:
    """One impact run and its frames.

    Attributes
    ----------
    folder : RunFolder
        File names of the run folder.
    info : dict
        ``run.json``.
    params : dict
        The deck's parameters (``run.json`` ``params``).
    dt : float
        Time step, s.
    material : Material
    walls : Walls
    g : float
        Gravity acceleration, m/s2 (0 without gravity).
    crown_width_rm : float
        Crown width in units of Rm.
    source : FrameSource or None
        Where the frames come from; None for a run without particle dump.
    """

    def __init__(self, folder: RunFolder, info: dict[str, Any], source: FrameSource | None,
                 crown_width_rm: float | None = None) -> None:
        self.folder = folder
        self.info = info
        self.params: dict[str, Any] = dict(info["params"])
        self.dt = float(info.get("dt", self.params.get("dt")))
        self.material = Material.from_params(self.params)
        self.walls = Walls.from_params(self.params) if source is not None else Walls.none()
        self.g = gravity_of(self.params)
        self.crown_width_rm = float(crown_width_rm if crown_width_rm is not None
                                    else scene_crown_width_rm(info))
        if self.crown_width_rm <= 0:
            raise ValueError(f"crown width must be > 0 Rm, got {self.crown_width_rm}")
        self.source = source

    @classmethod
    def open(cls, run_dir: Path | str, crown_width_rm: float | None = None,
             allow_truncated: bool = False) -> Run:
        """Open a finished run folder.

        Parameters
        ----------
        run_dir : Path
            The impact deck's ``OUT`` folder, with ``run.json``.
        crown_width_rm : float, optional
            Crown width in Rm; default: the run's scene key ``crowns.width_rm``, else 6.
        allow_truncated : bool
            Read only the complete frames of truncated dumps.
        """
        folder = RunFolder(Path(run_dir))
        info = load_run_json(folder.root)
        return cls(folder, info, DumpSource.open(folder, allow_truncated), crown_width_rm)

    @classmethod
    def from_frames(cls, frames: Sequence[tuple[ParticleFrame, ContactFrame | None]],
                    params: dict[str, Any], dt: float, *, crowns: Crowns | None = None,
                    impact: ImpactPoint | None = None, impact_step: int | None = None,
                    material: Material | None = None, walls: Walls | None = None) -> Run:
        """A run over frames held in memory (tests, examples).

        ``params`` needs ``RM`` unless ``crowns`` is given; ``impact``/``impact_step`` replace
        the search for the first impact frame when given; ``material`` and ``walls`` replace
        the ones built from ``params``.
        """
        params = {"RM": 1.0, "G": 1.0, "NU": 0.25, **params}
        run = cls(RunFolder(Path("<memory>")), {"params": params, "dt": dt}, FrameListSource(frames))
        if impact is not None or crowns is not None:
            point = impact if impact is not None else crowns.centre  # type: ignore[union-attr]
            run.__dict__["_impact"] = (point, impact_step)
        if crowns is not None:
            run.__dict__["crowns"] = crowns
        if material is not None:
            run.material = material
        if walls is not None:
            run.walls = walls
        return run

    # ------------------------------------------------------------ what the run holds
    @property
    def has_frames(self) -> bool:
        """True when particle frames exist (False for a projectile-only run)."""
        return self.source is not None

    @property
    def steps(self) -> np.ndarray:
        """Steps of every frame, int64, shape (n_frames,)."""
        return self.source.steps if self.source is not None else np.empty(0, np.int64)

    @property
    def n_frames(self) -> int:
        return len(self.source) if self.source is not None else 0

    @cached_property
    def projectile_log(self) -> pd.DataFrame | None:
        """projectile.txt (PROJECTILE_COLUMNS names), or None if the run has none."""
        path = self.folder.projectile
        return read_projectile_log(path) if path.is_file() else None

    @cached_property
    def _impact(self) -> tuple[ImpactPoint | None, int | None]:
        if self.source is None:
            return (fallback_impact_point(self.params) if "x_impact" in self.params else None), None
        return first_impact(self.source.pairs(), self.params, self.dt, self.g)

    @property
    def impact(self) -> ImpactPoint:
        """The impact point (see :mod:`postproc.geometry`)."""
        point = self._impact[0]
        if point is None:
            raise IncompleteRunError(f"{self.folder.run_json}: no impact point (no projectile in "
                                     "the frames and no x_impact in params)")
        return point

    @property
    def impact_step(self) -> int | None:
        """Step of the first impact frame (None: the projectile never touched)."""
        return self._impact[1]

    @cached_property
    def _first(self) -> tuple[ParticleFrame, ContactFrame | None]:
        if self.source is None:
            raise IncompleteRunError(f"{self.folder.root}: no particle dump")
        return next(self.source.pairs([0]))

    @cached_property
    def crowns(self) -> Crowns:
        """Crowns covering every grain of the first frame around the impact point."""
        p0 = self._first[0]
        grains = ~p0.is_projectile
        width = self.crown_width_rm * float(self.params["RM"])
        return Crowns.covering(self.impact, width, p0.x[grains], p0.y[grains], p0.radius[grains])

    @cached_property
    def release(self) -> FrameState:
        """State of the first frame (the release, step 0, in a complete run)."""
        p0, c0 = self._first
        return FrameState(p0, c0, self.crowns, self.material, self.walls)

    def stream_state(self) -> dict[str, Any]:
        """What a resumed live run must reuse: impact point, first frame, crowns."""
        return {"impact": self._impact, "first": self._first, "crowns": self.crowns}

    def restore_stream_state(self, state: dict[str, Any]) -> None:
        """Reuse the impact point, first frame and crowns of the run before its checkpoint."""
        self.__dict__["_impact"] = state["impact"]
        self.__dict__["_first"] = state["first"]
        self.__dict__["crowns"] = state["crowns"]

    def frames(self, indices: Sequence[int] | np.ndarray | None = None,
               contacts: bool = True) -> Iterator[FrameState]:
        """The one iterator over the run's frames.

        Parameters
        ----------
        indices : sequence of int, optional
            Frame indices, increasing (all frames by default); frames not listed are not parsed.
        contacts : bool
            False: leave the contacts unread (particle-only quantities, faster).

        Yields
        ------
        FrameState
        """
        if self.source is None:
            raise IncompleteRunError(f"{self.folder.root}: no particle dump (DUMP_PARTICLES = 0?)")
        if getattr(self.source, "streaming", False):
            yield from self._stream_frames()
            return
        crowns, material, walls = self.crowns, self.material, self.walls
        for p, c in self.source.pairs(indices, contacts):
            yield FrameState(p, c, crowns, material, walls)

    def _stream_frames(self) -> Iterator[FrameState]:
        """Frames of a source that cannot be read twice (a live LIGGGHTS).

        The impact point must be known before the first frame is analysed (the crowns of every
        frame depend on it): the frames up to the first impact frame (the free flight across the
        initial gap, a few steps) are copied and held while the same rule as for dumps finds
        it, then every frame is yielded once, in order.
        """
        source = self.source
        stream = source.pairs()
        held: list[tuple[ParticleFrame, ContactFrame | None]] = []
        if "_impact" not in self.__dict__:
            def tap(pairs):
                for p, c in pairs:
                    held.append((p.copy(), None if c is None else c.copy()))
                    yield held[-1]
                    if len(held) >= STREAM_HOLD_FRAMES:
                        log.warning("no impact within %d steps: impact point from run.json",
                                    STREAM_HOLD_FRAMES)
                        return

            self.__dict__["_impact"] = first_impact(tap(stream), self.params, self.dt, self.g)
            if held:
                self.__dict__.setdefault("_first", held[0])
        crowns, material, walls = self.crowns, self.material, self.walls
        for p, c in held:
            yield FrameState(p, c, crowns, material, walls, source.is_snapshot(p.step))
        for p, c in stream:
            yield FrameState(p, c, crowns, material, walls, source.is_snapshot(p.step))

"""Analysis protocol (MDAnalysis style) and the single-pass runner.

Every analysis implements ``prepare(context)`` (once, before the first frame),
``single_frame(state)`` (once per frame, with the shared :class:`~postproc.state.FrameState`)
and ``conclude()`` (once, after the last frame). The :class:`Runner` owns the only loop over
frames: each frame is parsed once and the same state object is given to every requested
analysis. Reading ``results`` before ``conclude`` raises :class:`ResultsNotReady` (freud style).

Result layout: ``results.crowns[name]`` has shape ``(n_frames, n_crowns)``,
``results.sample[name]`` shape ``(n_frames,)``, and ``results.tables[name]`` holds any other
per-analysis table (pandas DataFrame).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping

import numpy as np
import pandas as pd

from postproc.geometry import Crowns, ImpactPoint
from postproc.material import Material
from postproc.state import FrameState
from postproc.walls import Walls

log = logging.getLogger(__name__)


class ResultsNotReady(RuntimeError):
    """Results were read before the analysis was concluded."""


@dataclass
class RunContext:
    """What every analysis may need about the run, fixed before the first frame.

    Attributes
    ----------
    params : dict
        run.json ``params``.
    dt : float
        Time step, s.
    crowns : Crowns
    material : Material
    walls : Walls
    impact : ImpactPoint
    impact_step : int or None
        Step of the first frame with a projectile contact.
    release : FrameState or None
        State of the release frame (step 0, else the first frame).
    projectile_log : pandas.DataFrame or None
        projectile.txt (columns of PROJECTILE_COLUMNS).
    g : float
        Gravity acceleration used for the potential energy, m/s2 (0 if GRAVITY == 0).
    """

    params: Mapping[str, Any]
    dt: float
    crowns: Crowns
    material: Material
    walls: Walls
    impact: ImpactPoint
    impact_step: int | None
    release: FrameState | None
    projectile_log: pd.DataFrame | None
    g: float


@dataclass
class Results:
    """Concluded results of one analysis."""

    crowns: dict[str, np.ndarray] = field(default_factory=dict)
    sample: dict[str, np.ndarray] = field(default_factory=dict)
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)


class _Rows:
    """Per-frame rows of one analysis, stored in growing numpy blocks (8 bytes per value).

    Same values and dtypes as stacking the rows at the end (``numpy.vstack`` of the crown rows,
    ``numpy.asarray(..., dtype=float)`` of the scalars), without keeping a Python dict and a
    small array per frame: the accumulated results stay a few bytes per value whatever the
    number of frames.
    """

    def __init__(self, scalar: bool) -> None:
        self.scalar = scalar
        self.keys: list[str] | None = None
        self.bufs: dict[str, np.ndarray] = {}
        self.n = 0

    def append(self, row: Mapping[str, Any]) -> None:
        if self.keys is None:
            self.keys = list(row)
            for key in self.keys:
                value = np.asarray(row[key], dtype=float if self.scalar else None)
                self.bufs[key] = np.empty((64,) + value.shape, dtype=value.dtype)
        if self.n == len(next(iter(self.bufs.values()), ())):
            cap = max(64, int(self.n * 1.5))
            for key, buf in self.bufs.items():
                grown = np.empty((cap,) + buf.shape[1:], dtype=buf.dtype)
                grown[: self.n] = buf[: self.n]
                self.bufs[key] = grown
        for key in self.keys:
            value = row[key]
            buf = self.bufs[key]
            if not self.scalar:
                value = np.asarray(value)
                if value.shape != buf.shape[1:]:
                    raise ValueError(f"row '{key}' has shape {value.shape}, expected {buf.shape[1:]}")
                if not np.can_cast(value.dtype, buf.dtype, casting="safe"):
                    buf = buf.astype(np.result_type(buf.dtype, value.dtype))
                    self.bufs[key] = buf
            buf[self.n] = value
        self.n += 1

    def arrays(self) -> dict[str, np.ndarray]:
        if not self.keys:
            return {}
        return {key: self.bufs[key][: self.n] for key in self.keys}


class AnalysisBase:
    """Base class: subclasses fill ``self._crowns`` / ``self._sample`` rows per frame.

    Subclasses override :meth:`_prepare`, :meth:`_single_frame` and optionally
    :meth:`_conclude`. ``_single_frame`` returns ``(crown_values, sample_values)``, two dicts of
    name -> array of shape ``(n_crowns,)`` / scalar.
    """

    name = "base"

    def __init__(self) -> None:
        self._results: Results | None = None
        self._crown_rows = _Rows(scalar=False)
        self._sample_rows = _Rows(scalar=True)
        self.context: RunContext | None = None

    @property
    def results(self) -> Results:
        """Concluded results; raises :class:`ResultsNotReady` before :meth:`conclude`."""
        if self._results is None:
            raise ResultsNotReady(f"analysis '{self.name}': results are read before conclude() "
                                  "(run it with Runner.run first)")
        return self._results

    def prepare(self, context: RunContext) -> None:
        """Reset and prepare for a pass over the frames."""
        self.context = context
        self._results = None
        self._crown_rows, self._sample_rows = _Rows(scalar=False), _Rows(scalar=True)
        self._prepare(context)

    def single_frame(self, state: FrameState) -> None:
        """Process one frame."""
        crowns, sample = self._single_frame(state)
        self._crown_rows.append(crowns)
        self._sample_rows.append(sample)

    def conclude(self) -> None:
        """Stack the per-frame rows into :attr:`results`."""
        res = Results()
        res.crowns.update(self._crown_rows.arrays())
        res.sample.update(self._sample_rows.arrays())
        self._conclude(res)
        self._results = res

    # hooks -------------------------------------------------------------
    def _prepare(self, context: RunContext) -> None:
        pass

    def _single_frame(self, state: FrameState) -> tuple[dict[str, np.ndarray], dict[str, float]]:
        raise NotImplementedError

    def _conclude(self, results: Results) -> None:
        pass


class Runner:
    """The single loop over frames.

    Parameters
    ----------
    analyses : iterable of AnalysisBase
    progress : callable, optional
        Wraps the frame iterator (e.g. ``tqdm``); library code passes none.
    """

    def __init__(self, analyses: Iterable[AnalysisBase],
                 progress: Callable[[Iterable], Iterable] | None = None) -> None:
        self.analyses = list(analyses)
        self.progress = progress
        self.steps: np.ndarray | None = None

    def run(self, states: Iterable[FrameState], context: RunContext) -> "Runner":
        """Feed every state to every analysis, then conclude them all."""
        for analysis in self.analyses:
            analysis.prepare(context)
        steps: list[int] = []
        iterator = self.progress(states) if self.progress is not None else states
        for state in iterator:
            steps.append(state.step)
            for analysis in self.analyses:
                analysis.single_frame(state)
        for analysis in self.analyses:
            analysis.conclude()
        self.steps = np.asarray(steps, dtype=np.int64)
        log.info("analysed %d frames with %s", len(steps), ", ".join(a.name for a in self.analyses))
        return self

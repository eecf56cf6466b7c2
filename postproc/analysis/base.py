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


class AnalysisBase:
    """Base class: subclasses fill ``self._crowns`` / ``self._sample`` rows per frame.

    Subclasses override :meth:`_prepare`, :meth:`_single_frame` and optionally
    :meth:`_conclude`. ``_single_frame`` returns ``(crown_values, sample_values)``, two dicts of
    name -> array of shape ``(n_crowns,)`` / scalar.
    """

    name = "base"

    def __init__(self) -> None:
        self._results: Results | None = None
        self._crown_rows: list[dict[str, np.ndarray]] = []
        self._sample_rows: list[dict[str, float]] = []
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
        self._crown_rows, self._sample_rows = [], []
        self._prepare(context)

    def single_frame(self, state: FrameState) -> None:
        """Process one frame."""
        crowns, sample = self._single_frame(state)
        self._crown_rows.append(crowns)
        self._sample_rows.append(sample)

    def conclude(self) -> None:
        """Stack the per-frame rows into :attr:`results`."""
        res = Results()
        if self._crown_rows and self._crown_rows[0]:
            for key in self._crown_rows[0]:
                res.crowns[key] = np.vstack([row[key] for row in self._crown_rows])
        if self._sample_rows and self._sample_rows[0]:
            for key in self._sample_rows[0]:
                res.sample[key] = np.asarray([row[key] for row in self._sample_rows], dtype=float)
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

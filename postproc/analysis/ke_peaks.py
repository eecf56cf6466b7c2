"""Kinetic-energy peak of each crown, from every frame fed (every step in a live run).

The paper's Fig. 2b: the energy front reaches crowns farther and farther from the impact point
later and later. The time of a crown's kinetic-energy maximum is known to one frame interval;
at the 100-step dump interval that is 1.7 ms, a large part of the inner crowns' 3-10 ms peak
times. This analysis follows every frame fed to it, so in a live run the peak time is known to
one time step, whatever the table interval.

Table ``peaks``, one row per crown: ``ke_peak_time`` (s) and ``ke_peak`` (J), the time and value
of the largest crown kinetic energy within the first :data:`postproc.summary.PEAK_WINDOW`
seconds (as ``summary.json``'s peaks), ``ke_peak_step``, and ``frames`` (frames seen in the
window, the resolution of the peak time); ``ke_onset_time`` / ``ke_onset_step``: the first frame
where the crown's KE reaches ``analysis.onset_fraction`` (default 0.1) of that peak (the wave's
arrival). The first frame at or above a fraction of the final maximum is always a new running
maximum (every earlier value is below it), so only the running maxima are kept, not the series.
With the default ``analysis.crowns = bed``, ejected grains are in no crown: their KE is not a
crown's peak.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from postproc.analysis.base import AnalysisBase, Results, column
from postproc.geometry import crown_sum
from postproc.state import FrameState
from postproc.summary import PEAK_WINDOW


class KePeaks(AnalysisBase):
    """Per-crown kinetic-energy peak time and value, every frame."""

    name = "ke_peaks"
    columns = {"peaks": (
        column("ke_peak_time", "s", "time of the crown's largest kinetic energy in the first "
                                    "PEAK_WINDOW (0.1 s)"),
        column("ke_peak", "J", "that largest kinetic energy"),
        column("ke_peak_step", "-", "its time step", "int64"),
        column("frames", "-", "frames examined in the window (every step in a live run)", "int64"),
        column("ke_onset_time", "s", "first time the crown's KE reaches onset_fraction of "
                                     "ke_peak (NaN: no peak)"),
        column("ke_onset_step", "-", "its time step (-1: no peak)", "int64"),
    )}

    def _prepare(self, context) -> None:
        n = context.crowns.n
        self._best = np.full(n, -np.inf)
        self._step = np.zeros(n, np.int64)
        self._frames = 0
        self._window_steps = PEAK_WINDOW / context.dt
        self._highs: list[list[tuple[int, float]]] = [[] for _ in range(n)]  # running maxima
        self._fraction: float | None = None

    def _single_frame(self, s: FrameState) -> None:
        if s.step > self._window_steps:
            return
        tr, rot = s.ek_parts
        ek = crown_sum(s.particle_crown, tr + rot, s.crowns.n)
        better = ek > self._best
        self._best[better] = ek[better]
        self._step[better] = s.step
        for k in np.flatnonzero(better & (ek > 0)):
            self._highs[k].append((s.step, float(ek[k])))
        self._frames += 1
        self._fraction = s.settings.onset_fraction

    def _conclude(self, results: Results) -> None:
        crowns = self.context.crowns
        fraction = self._fraction if self._fraction is not None else 0.1
        onset = np.full(crowns.n, -1, np.int64)
        for k, highs in enumerate(getattr(self, "_highs", [[]] * crowns.n)):
            peak = self._best[k]
            for step, value in highs:
                if peak > 0 and value >= fraction * peak:
                    onset[k] = step
                    break
        results.peaks = pd.DataFrame({
            "ke_onset_time": np.where(onset >= 0, onset * self.context.dt, np.nan),
            "ke_onset_step": onset,
            "crown": np.arange(crowns.n, dtype=np.int64), "r_inner": crowns.r_inner,
            "ke_peak_time": self._step * self.context.dt, "ke_peak": np.maximum(self._best, 0.0),
            "ke_peak_step": self._step, "frames": np.full(crowns.n, self._frames, np.int64)})

"""Coordination numbers per crown and for the whole sample.

The coordination number of a set S of grains is z(S) = (sum over i in S of c_i) / |S|, with c_i
the number of grain-grain contacts (delta > 0) of grain i. A contact with both ends in S counts
twice, so z = 2 N_c / N_p for a closed set. Wall contacts and projectile contacts are excluded:
z describes the granular skeleton (a wall is a boundary, not a neighbour grain). Grains belong
to a crown by centre. ``z_strong`` / ``z_weak`` are the coordination numbers of the strongly /
weakly loaded grains of the set (see :mod:`postproc.state`); rattlers (c_i = 0) are weakly
loaded. z is NaN for an empty set.

Columns: ``n_particles``, ``z``, ``z_strong``, ``z_weak``, ``n_strong_particles``,
``n_weak_particles``, ``n_rattlers`` (per crown and whole sample).
"""

from __future__ import annotations

import numpy as np

from postproc.analysis.base import AnalysisBase, column
from postproc.geometry import crown_sum
from postproc.state import FrameState


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)


class Coordination(AnalysisBase):
    """Coordination numbers of all, strongly and weakly loaded grains."""

    name = "coordination"
    _cols = (
        column("n_particles", "-", "grains whose centre is in the crown / in the sample", "int64"),
        column("z", "-", "coordination number: grain-grain contacts per grain"),
        column("z_strong", "-", "coordination number of the strongly loaded grains"),
        column("z_weak", "-", "coordination number of the weakly loaded grains (rattlers included)"),
        column("n_strong_particles", "-", "strongly loaded grains (largest Fn > mean_fn)", "int64"),
        column("n_weak_particles", "-", "weakly loaded grains", "int64"),
        column("n_rattlers", "-", "grains without grain-grain contact", "int64"),
    )
    columns = {"crowns": _cols, "sample": _cols}

    def _single_frame(self, s: FrameState):
        if not s.snapshot:
            return
        n = s.crowns.n
        pc = s.particle_crown
        c = s.n_contacts_per_particle
        strong = s.strongly_loaded
        grain = s.is_grain
        weak = grain & ~strong
        rattler = grain & (c == 0)
        counts = {
            "n_particles": crown_sum(pc, None, n),
            "n_strong_particles": crown_sum(pc[strong], None, n),
            "n_weak_particles": crown_sum(pc[weak], None, n),
            "n_rattlers": crown_sum(pc[rattler], None, n),
        }
        crowns = dict(counts)
        crowns["z"] = _ratio(crown_sum(pc, c, n), counts["n_particles"])
        crowns["z_strong"] = _ratio(crown_sum(pc[strong], c[strong], n), counts["n_strong_particles"])
        crowns["z_weak"] = _ratio(crown_sum(pc[weak], c[weak], n), counts["n_weak_particles"])
        ng, ns, nw = grain.sum(), strong.sum(), weak.sum()
        sample = {
            "n_particles": float(ng),
            "n_strong_particles": float(ns),
            "n_weak_particles": float(nw),
            "n_rattlers": float(rattler.sum()),
            "z": float(c[grain].sum() / ng) if ng else np.nan,
            "z_strong": float(c[strong].sum() / ns) if ns else np.nan,
            "z_weak": float(c[weak].sum() / nw) if nw else np.nan,
        }
        self.record(crowns, sample)

"""Ejected grains: grains in flight above the bed (Bourrier et al. 2010 count none).

Definition
----------
A grain is *ejected* in a frame when

* it touches nothing (no grain, projectile or wall contact with delta > 0), and
* its lowest point ``y - r`` lies above the bed's free surface under it: above the top
  ``y_j + r_j`` of every *bed* grain j whose disc overlaps it in x (``|x_j - x| < r_j + r``),
  where the bed grains are the grains in at least one contact. A contact-free grain with no bed
  grain in its column (it left the sample sideways) is ejected too.

A rattler inside the packing (no contact, but bed grains above it) is not ejected; a grain
resting on the surface is in contact, so it is not ejected either. The definition is local to
one frame and needs no history.

Columns: ``n_ejecta`` and ``ek_ejecta`` (kinetic energy, J) per crown (by centre) and for the
sample, and ``ep_ejecta`` = g sum m (y - y_release) over the ejecta (J, sample only, the part of
``ep_gravity`` they hold; grains absent at release count 0).

The mask itself is :attr:`postproc.state.FrameState.is_ejected`, shared with the crown
assignment: with the scene key ``analysis.crowns = bed`` (default) ejected grains are in no
crown, so every crown column (kinetic energy, coordination, KE peaks) describes bed grains
only; ``distance`` keeps the old, distance-only assignment. The per-crown ejecta columns here
always use the distance-only crown of the grain's centre (where the ejecta fly). The
whole-sample energy budget keeps every grain, ejected or not.
"""

from __future__ import annotations

import numpy as np

from postproc.analysis.base import AnalysisBase, column
from postproc.geometry import crown_sum
from postproc.state import FrameState, ejected  # noqa: F401  (the definition, re-exported)


class Ejecta(AnalysisBase):
    """Count and energy of the ejected grains."""

    name = "ejecta"
    columns = {
        "crowns": (
            column("n_ejecta", "-", "ejected grains (contact-free, lowest point above the bed "
                                    "surface) whose centre is in the crown", "int64"),
            column("ek_ejecta", "J", "kinetic energy of those ejected grains"),
        ),
        "sample": (
            column("n_ejecta", "-", "ejected grains (contact-free, lowest point above the bed "
                                    "surface)", "int64"),
            column("ek_ejecta", "J", "kinetic energy of the ejected grains"),
            column("ep_ejecta", "J", "g sum m (y - y_release) over the ejected grains"),
        ),
    }

    def _prepare(self, context) -> None:
        rel = context.release
        self._ids0 = rel.p.id
        self._y0 = rel.p.y
        self._g = context.g

    def _single_frame(self, s: FrameState) -> None:
        if not s.snapshot:
            return
        p = s.p
        ej = s.is_ejected
        tr, rot = s.ek_parts
        ek = tr + rot
        idx = np.minimum(np.searchsorted(self._ids0, p.id[ej]), max(self._ids0.size - 1, 0))
        known = self._ids0[idx] == p.id[ej] if self._ids0.size else np.zeros(0, bool)
        ep = self._g * float((p.mass[ej][known] * (p.y[ej][known] - self._y0[idx[known]])).sum())
        n = s.crowns.n
        pc = s.distance_crown
        self.record(
            crowns={"n_ejecta": crown_sum(pc[ej], None, n), "ek_ejecta": crown_sum(pc[ej], ek[ej], n)},
            sample={"n_ejecta": float(ej.sum()), "ek_ejecta": float(ek[ej].sum()), "ep_ejecta": ep},
        )

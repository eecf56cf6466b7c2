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

This analysis only counts: the crowns and the energy budget still hold every grain.
"""

from __future__ import annotations

import numpy as np

from postproc.analysis.base import AnalysisBase, column
from postproc.geometry import crown_sum
from postproc.state import FrameState


def ejected(x: np.ndarray, y: np.ndarray, r: np.ndarray, free: np.ndarray,
            bed: np.ndarray) -> np.ndarray:
    """Which grains are ejected.

    Parameters
    ----------
    x, y, r : numpy.ndarray
        Shape ``(n,)``: centres and radii of the grains, m.
    free : numpy.ndarray
        Shape ``(n,)`` bool: the grain touches nothing.
    bed : numpy.ndarray
        Shape ``(n,)`` bool: the grain is in at least one contact.

    Returns
    -------
    numpy.ndarray
        Shape ``(n,)`` bool.
    """
    out = np.zeros(x.size, bool)
    cand = np.flatnonzero(free)
    if cand.size == 0:
        return out
    bx, btop, br = x[bed], y[bed] + r[bed], r[bed]
    if bx.size == 0:
        out[cand] = True
        return out
    # (candidates, bed grains): a few contact-free grains against the bed, no Python loop
    over = np.abs(x[cand, None] - bx[None, :]) < (r[cand, None] + br[None, :])
    surface = np.where(over, btop[None, :], -np.inf).max(axis=1)
    out[cand] = (y[cand] - r[cand]) > surface
    return out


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
        p, grain = s.p, s.is_grain
        touching = s.touches_anything
        mask = ejected(p.x[grain], p.y[grain], p.radius[grain], ~touching[grain], touching[grain])
        ej = np.zeros(len(p), bool)
        ej[np.flatnonzero(grain)[mask]] = True
        tr, rot = s.ek_parts
        ek = tr + rot
        idx = np.minimum(np.searchsorted(self._ids0, p.id[ej]), max(self._ids0.size - 1, 0))
        known = self._ids0[idx] == p.id[ej] if self._ids0.size else np.zeros(0, bool)
        ep = self._g * float((p.mass[ej][known] * (p.y[ej][known] - self._y0[idx[known]])).sum())
        n = s.crowns.n
        pc = s.particle_crown
        self.record(
            crowns={"n_ejecta": crown_sum(pc[ej], None, n), "ek_ejecta": crown_sum(pc[ej], ek[ej], n)},
            sample={"n_ejecta": float(ej.sum()), "ek_ejecta": float(ek[ej].sum()), "ep_ejecta": ep},
        )

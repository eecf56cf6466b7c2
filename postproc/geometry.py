"""Impact point and concentric crowns (Bourrier et al. 2010, sec. 2.2 and Fig. 1).

Impact point
    The first impact frame is the first dump frame where the projectile touches something or
    its velocity departs from free flight (a collision may start and end between two frames:
    it does in the demo, a glancing first hit within the first 100 steps). If the projectile
    touches a grain in that frame, ``x_i`` = x of its centre and ``y_i`` = its lowest point
    y_p - r_p there (it has moved by at most |v| * DUMP_EVERY * dt since the first touch, far
    below the crown width). Otherwise the frame's position is after the collision and the
    deck's analytic first-touch point is used: ``x_impact`` and ``y_touch - RP_RM * RM`` of
    run.json (``y_touch`` is the projectile centre height at first touch). The same run.json
    point is the fallback when the projectile never touches.

Crowns
    Crown k of width w (default 6 Rm) holds the points whose distance d to the impact point
    satisfies k w <= d < (k + 1) w (so d = k w exactly belongs to crown k). The sample lies
    below the impact point, so the crowns are in effect half-annuli; the rule uses the distance
    only (no y cut), so that every grain is in exactly one crown and crown sums equal the
    whole-sample totals. Particles belong by centre, contacts by contact point
    ``x1 + (r1 - delta/2) n`` (n the unit vector from 1 to 2). The projectile is in no crown
    (-1). The number of crowns is fixed from the release frame (farthest grain centre); points
    farther away in later frames (ejecta) get crown -2 and count in the whole sample only.
    In the paper's labels a crown is named by its inner distance ``h = k w``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

log = logging.getLogger(__name__)

NO_CROWN = -1  #: crown index of the projectile
BEYOND = -2  #: crown index of points beyond the outermost crown


@dataclass(frozen=True)
class ImpactPoint:
    """Impact point.

    Attributes
    ----------
    x, y : float
        Position, m.
    step : int or None
        Step of the first frame with a projectile contact (None: fallback used).
    source : str
        ``"contact"`` or ``"run.json"``.
    """

    x: float
    y: float
    step: int | None
    source: str


def fallback_impact_point(params: Mapping[str, Any]) -> ImpactPoint:
    """Impact point from run.json params ``x_impact``, ``y_touch``, ``RP_RM``, ``RM``."""
    rp = float(params.get("RP_RM", 1.0)) * float(params["RM"])
    return ImpactPoint(float(params["x_impact"]), float(params["y_touch"]) - rp, None, "run.json")


@dataclass(frozen=True)
class Crowns:
    """Concentric crowns of equal width around an impact point.

    Attributes
    ----------
    centre : ImpactPoint
    width : float
        Crown width w, m.
    n : int
        Number of crowns (indices 0 .. n-1).
    """

    centre: ImpactPoint
    width: float
    n: int

    @classmethod
    def covering(cls, centre: ImpactPoint, width: float, x: np.ndarray, y: np.ndarray,
                 radius: np.ndarray | float = 0.0) -> "Crowns":
        """Crowns enough to hold every disc of centre ``(x, y)`` and ``radius`` (shape (n,), m)."""
        if width <= 0:
            raise ValueError(f"crown width must be positive, got {width}")
        d = np.hypot(np.asarray(x) - centre.x, np.asarray(y) - centre.y) + radius
        n = int(np.floor(d.max() / width)) + 1 if d.size else 1
        return cls(centre, float(width), n)

    def index(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Crown of each point.

        Parameters
        ----------
        x, y : numpy.ndarray
            Shape ``(m,)``, m.

        Returns
        -------
        numpy.ndarray
            Shape ``(m,)``, int64 in ``0 .. n-1``, or ``BEYOND`` (-2).
        """
        d = np.hypot(x - self.centre.x, y - self.centre.y)
        k = np.floor(d / self.width).astype(np.int64)
        k[k >= self.n] = BEYOND
        return k

    @property
    def r_inner(self) -> np.ndarray:
        """Shape ``(n,)``: inner distance h = k w of each crown, m."""
        return np.arange(self.n) * self.width

    @property
    def r_outer(self) -> np.ndarray:
        """Shape ``(n,)``: outer distance (k + 1) w, m."""
        return (np.arange(self.n) + 1) * self.width


def crown_sum(crown: np.ndarray, values: np.ndarray | None, n: int) -> np.ndarray:
    """Sum ``values`` (or count, if None) per crown 0..n-1, ignoring negative crowns.

    Returns
    -------
    numpy.ndarray
        Shape ``(n,)``, float64.
    """
    # crowns are >= BEYOND (-2): shift by 2 and drop the first two bins instead of masking.
    # bincount adds the weights of each bin in input order either way: identical sums.
    w = None if values is None else np.asarray(values, dtype=np.float64)
    return np.bincount(crown + 2, weights=w, minlength=n + 2)[2:n + 2].astype(np.float64)

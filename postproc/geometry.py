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
    Crown k of width w (the scene's ``crowns.width_rm``, 6 Rm as in the paper) holds the points
    whose distance d to the impact point
    satisfies k w <= d < (k + 1) w (so d = k w exactly belongs to crown k). The sample lies
    below the impact point, so the crowns are in effect half-annuli; the rule uses the distance
    only (no y cut), so that every grain is in exactly one crown and crown sums equal the
    whole-sample totals. Particles belong by centre, contacts by contact point
    ``x1 + (r1 - delta/2) n`` (n the unit vector from 1 to 2). The projectile is in no crown
    (-1). The number of crowns is fixed from the release frame (farthest grain centre); points
    farther away in later frames get crown -2 and count in the whole sample only. Ejected
    grains (airborne above the bed, :func:`postproc.state.ejected`) are in no crown (-3) unless
    the scene's ``analysis.crowns`` is ``distance`` (the distance-only assignment).
    In the paper's labels a crown is named by its inner distance ``h = k w``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Iterable, Mapping

import numpy as np

if TYPE_CHECKING:
    from postproc.frames import ContactFrame, ParticleFrame

log = logging.getLogger(__name__)

NO_CROWN = -1  #: crown index of the projectile
BEYOND = -2  #: crown index of points beyond the outermost crown
EJECTED = -3  #: crown index of an ejected grain (scene key analysis.crowns = bed, the default)
DEFAULT_CROWN_WIDTH_RM = 6.0  #: crown width of the paper, in mean radii (scene key crowns.width_rm)
FREE_FLIGHT_RTOL = 1e-6  #: velocity departure from free flight that marks an impact (dump: 9 digits)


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


def first_impact(frames: Iterable[tuple[ParticleFrame, ContactFrame | None]],
                 params: Mapping[str, Any], dt: float, g: float) -> tuple[ImpactPoint | None, int | None]:
    """The first impact frame and the impact point (the rule of the module docstring).

    The first impact frame is the first frame in which the projectile touches a grain or a
    wall, or in which its velocity departs from free flight since the first frame
    (|v - v_ballistic| > FREE_FLIGHT_RTOL |v_release|). Iteration stops there.

    Parameters
    ----------
    frames : iterable of (ParticleFrame, ContactFrame or None)
        The run's frames in order (contacts None where not dumped).
    params : mapping
        run.json params (``x_impact``, ``y_touch``, ``RP_RM``, ``RM`` for the analytic point).
    dt : float
        Time step, s.
    g : float
        Gravity acceleration, m/s2.

    Returns
    -------
    (ImpactPoint or None, step of the first impact frame or None)
        Without an impact the analytic point of run.json (None if params lack it) and None.
    """
    fallback = fallback_impact_point(params) if "x_impact" in params else None
    pid = v0 = step0 = tol = None
    for p, c in frames:
        if pid is None:
            proj = p.id[p.is_projectile]
            if proj.size != 1:
                log.warning("no single projectile in the first frame: impact point from run.json")
                return fallback, None
            pid = int(proj[0])
            r0 = int(np.flatnonzero(p.id == pid)[0])
            v0 = np.array([p.vx[r0], p.vy[r0]])
            step0 = int(p.step)
            tol = FREE_FLIGHT_RTOL * max(float(np.hypot(*v0)), 1e-12)
        r = int(np.flatnonzero(p.id == pid)[0])
        touching = False
        if c is not None:
            t = c.touching()
            touching = bool(np.any((t.id1 == pid) | (t.id2 == pid)))
        ballistic = v0 + np.array([0.0, -g * (int(p.step) - step0) * dt])
        deviated = float(np.hypot(p.vx[r] - ballistic[0], p.vy[r] - ballistic[1])) > tol
        if touching:
            point = ImpactPoint(float(p.x[r]), float(p.y[r] - p.radius[r]), int(p.step), "contact")
        elif deviated and fallback is not None:
            point = ImpactPoint(fallback.x, fallback.y, int(p.step), "run.json")
        elif deviated:
            point = ImpactPoint(float(p.x[r]), float(p.y[r] - p.radius[r]), int(p.step), "frame")
        else:
            continue
        log.info("first impact frame: step %d; impact point (%.4f, %.4f) m from %s",
                 p.step, point.x, point.y, point.source)
        return point, int(p.step)
    if pid is not None:
        log.warning("the projectile never touches: impact point from run.json")
    return fallback, None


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
                 radius: np.ndarray | float = 0.0) -> Crowns:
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
    # crowns are >= EJECTED (-3): shift by 3 and drop the first three bins instead of masking.
    # bincount adds the weights of each bin in input order either way: identical sums.
    w = None if values is None else np.asarray(values, dtype=np.float64)
    return np.bincount(crown + 3, weights=w, minlength=n + 3)[3:n + 3].astype(np.float64)

"""Kinematics of a projectile's rebound, for normal and oblique incidence (pure functions).

Conventions (the rockfall engineer's, 2D in the x-y plane of the slab):

* ``n`` = +y, the upward normal of the (horizontal) bed surface; ``t`` = the horizontal unit
  vector along the incoming motion, ``sign(vx_in) x``. At normal incidence (``vx_in`` = 0 to
  round-off) there is no forward direction: ``t`` points to the side the projectile leaves
  towards, and the tangential coefficient is undefined (None).
* incidence angle ``theta_in`` = the angle of the incoming velocity from the inward normal
  ``-n`` (the decks' ``ANGLE``, decks/setup/projectile.lig), in [0, 90) deg.
* exit elevation ``beta`` = ``atan2(v_out . n, v_out . t)``, the angle of the outgoing velocity
  from the surface, measured from the forward direction: 0 skims forward, 90 leaves straight
  up, above 90 goes back towards where it came from, negative goes down. For a rebound this is
  the *rebound angle* (from the surface).
* mirror direction = the incoming velocity reflected on the surface, ``(v_in . t) t - (v_in . n) n``:
  the exit of a frictionless, elastic bounce on a flat surface; its elevation is 90 - theta_in.

Coefficients (reported for a rebound only; :func:`coefficients`):

* ``e_n`` = -(v_out . n) / (v_in . n) (normal restitution);
* ``e_t`` = (v_out . t) / (v_in . t) (tangential restitution; < 0 for a backward exit; None at
  normal incidence);
* ``e_E`` = E_out / E_in with E the projectile's whole kinetic energy, 1/2 m v^2 + 1/2 I w^2
  (energetic restitution, a ratio of energies, not its square root: the share of the kinetic
  energy the projectile keeps, spin included);
* ``e_E_trans`` = |v_out|^2 / |v_in|^2 (the same for the translational energy only: the
  projectile's spin after the bounce is not counted).

The rebound sector (:func:`in_rebound_sector`): an exit is a rebound direction when it goes up
and lies no more than :data:`REBOUND_MAX_ANGLE` (45 deg) flatter than the mirror direction on
the forward side and no more than 45 deg past the normal on the backward side:
``max(0, 90 - theta_in - 45) < beta < 90 + 45``. At normal incidence this is the cone of 45 deg
about the vertical (the rule of the normal-incidence outcome); at oblique incidence the forward
side widens, because a bounce that keeps part of its tangential velocity (0 < e_t, with e_n small
on a soft bed) leaves flatter than 45 deg. An exit outside the sector has gained tangential
velocity a flat surface cannot give (sideways at normal incidence, flat backwards at oblique
incidence): the projectile was sent off by the flank of one grain, a deflection.
"""

from __future__ import annotations

import math
from typing import Any

#: [deg] the rebound sector's half-opening: an exit up to this much flatter than the mirror
#: direction (forward) or past the normal (backward) is a rebound direction
REBOUND_MAX_ANGLE = 45.0
#: |vx_in| / |v_in| at or below which the incidence is normal (the decks launch vx = V sin 0 = 0)
NORMAL_INCIDENCE_TOL = 1e-9


def is_normal_incidence(vx_in: float, vy_in: float) -> bool:
    """Whether the incoming velocity has no horizontal component (to :data:`NORMAL_INCIDENCE_TOL`)."""
    return abs(vx_in) <= NORMAL_INCIDENCE_TOL * math.hypot(vx_in, vy_in)


def forward_sign(vx_in: float, vy_in: float, vx_out: float) -> float:
    """The sign of ``t`` along +x: the incoming motion's, or at normal incidence the exit's side."""
    if not is_normal_incidence(vx_in, vy_in):
        return math.copysign(1.0, vx_in)
    return -1.0 if vx_out < 0 else 1.0


def incidence_deg(vx_in: float, vy_in: float) -> float:
    """Angle of the incoming velocity from the inward normal -n, deg (0: normal incidence)."""
    return math.degrees(math.atan2(abs(vx_in), -vy_in))


def exit_elevation_deg(vx_in: float, vy_in: float, vx_out: float, vy_out: float) -> float:
    """Angle of the outgoing velocity from the surface, measured from the forward direction ``t``
    (0 forward, 90 straight up, > 90 backward, < 0 down), deg."""
    t = forward_sign(vx_in, vy_in, vx_out)
    return math.degrees(math.atan2(vy_out, t * vx_out))


def mirror_deg(vx_in: float, vy_in: float, vx_out: float, vy_out: float) -> float:
    """Angle between the outgoing velocity and the mirror direction (vx_in, -vy_in), deg."""
    a = math.atan2(vy_out, vx_out) - math.atan2(-vy_in, vx_in)
    return abs(math.degrees(math.atan2(math.sin(a), math.cos(a))))


def in_rebound_sector(vx_in: float, vy_in: float, vx_out: float, vy_out: float,
                      half_angle: float = REBOUND_MAX_ANGLE) -> bool:
    """Whether the exit lies in the rebound sector (module docstring):
    ``max(0, 90 - theta_in - half_angle) < beta < 90 + half_angle``."""
    if not vy_out > 0:
        return False
    beta = exit_elevation_deg(vx_in, vy_in, vx_out, vy_out)
    low = max(0.0, 90.0 - incidence_deg(vx_in, vy_in) - half_angle)
    return low < beta < 90.0 + half_angle


def coefficients(v_in: tuple[float, float], v_out: tuple[float, float], ek_in: float, ek_out: float
                 ) -> dict[str, Any]:
    """The restitution coefficients and angles of a bounce (module docstring).

    Parameters
    ----------
    v_in, v_out : (vx, vy)
        Velocity before and after, m/s; ``v_in`` must move down (vy_in < 0).
    ek_in, ek_out : float
        Whole kinetic energy (translation and rotation) before and after, J.

    Returns
    -------
    dict
        ``restitution_normal`` (e_n), ``restitution_tangential`` (e_t, None at normal incidence),
        ``restitution_energy`` (e_E), ``restitution_energy_translational`` (e_E_trans),
        ``rebound_angle_deg`` (the exit elevation), ``incidence_deg``.
    """
    (vx_in, vy_in), (vx_out, vy_out) = v_in, v_out
    normal = is_normal_incidence(vx_in, vy_in)
    t = forward_sign(vx_in, vy_in, vx_out)
    speed2_in = vx_in ** 2 + vy_in ** 2
    return {
        "restitution_normal": -vy_out / vy_in if vy_in < 0 else None,
        "restitution_tangential": None if normal else (t * vx_out) / (t * vx_in),
        "restitution_energy": ek_out / ek_in if ek_in > 0 else None,
        "restitution_energy_translational": (vx_out ** 2 + vy_out ** 2) / speed2_in if speed2_in > 0 else None,
        "rebound_angle_deg": exit_elevation_deg(vx_in, vy_in, vx_out, vy_out),
        "incidence_deg": incidence_deg(vx_in, vy_in),
    }


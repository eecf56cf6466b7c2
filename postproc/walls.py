"""Contacts of particles with the primitive walls (``fix wall/gran ... primitive``).

Walls are the planes y = wall_ylo (bottom, switch WALL_BOTTOM) and x = wall_xlo, x = wall_xhi
(sides, switch WALL_SIDES) of run.json. A particle of radius r touches a wall when its overlap
delta = r - (distance from centre to plane) is positive; R* = r and the wall is the grains'
material, so the normal force and energy follow :mod:`postproc.material` with R* = r:
Fn = (4/3) Y* sqrt(r) delta^(3/2) and Es_n = (8/15) Y* sqrt(r) delta^(5/2).

Tangential wall force: the dump gives only the sum of all wall forces on a particle
(fwall_x, fwall_y). Subtracting the analytic normal forces of the walls it touches leaves the
tangential parts: the x component for the bottom wall, the y component for a side wall (a
particle in a corner touches a bottom and a side wall whose tangents are orthogonal, so both
are recovered). Es_t = Ft^2 / (2 kt) with kt = 8 G* sqrt(r delta).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from postproc.frames import ParticleFrame
from postproc.material import Material

BOTTOM, LEFT, RIGHT = 0, 1, 2


@dataclass(frozen=True)
class Walls:
    """Positions of the active walls, m (None: wall absent)."""

    bottom: float | None
    left: float | None
    right: float | None

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> Walls:
        """From run.json params WALL_BOTTOM, WALL_SIDES, wall_ylo, wall_xlo, wall_xhi."""
        bottom = float(params["wall_ylo"]) if int(params.get("WALL_BOTTOM", 0)) == 1 else None
        sides = int(params.get("WALL_SIDES", 0)) == 1
        left = float(params["wall_xlo"]) if sides else None
        right = float(params["wall_xhi"]) if sides else None
        return cls(bottom, left, right)

    @classmethod
    def none(cls) -> Walls:
        """No walls."""
        return cls(None, None, None)


@dataclass(frozen=True)
class WallContacts:
    """Particle-wall contacts of one frame; arrays of shape ``(m,)``.

    Attributes
    ----------
    row : int64, row of the particle in the ParticleFrame
    wall : int64, BOTTOM (0), LEFT (1) or RIGHT (2)
    delta : float64, overlap, m
    px, py : float64, contact point x + (r - delta/2) n, m
    fn, ft : float64, normal and tangential force magnitudes, N
    es_normal, es_tangential : float64, strain energies, J
    """

    row: np.ndarray
    wall: np.ndarray
    delta: np.ndarray
    px: np.ndarray
    py: np.ndarray
    fn: np.ndarray
    ft: np.ndarray
    es_normal: np.ndarray
    es_tangential: np.ndarray


def wall_contacts(frame: ParticleFrame, walls: Walls, material: Material) -> WallContacts:
    """Find the wall contacts of ``frame`` and their forces and energies."""
    r = frame.radius
    rows, kinds, deltas = [], [], []
    for kind, pos, gap in ((BOTTOM, walls.bottom, lambda p: frame.y - p),
                           (LEFT, walls.left, lambda p: frame.x - p),
                           (RIGHT, walls.right, lambda p: p - frame.x)):
        if pos is None:
            continue
        d = r - gap(pos)
        hit = np.flatnonzero(d > 0.0)
        rows.append(hit)
        kinds.append(np.full(hit.size, kind, dtype=np.int64))
        deltas.append(d[hit])
    if not rows:
        e = np.empty(0)
        return WallContacts(np.empty(0, np.int64), np.empty(0, np.int64), e, e, e, e, e, e, e)
    row = np.concatenate(rows)
    wall = np.concatenate(kinds)
    delta = np.concatenate(deltas)
    rr = r[row]
    fn = material.hertz_force(rr, delta)
    # normal direction into the particle (force on it) and direction to the wall (contact point)
    nx = np.where(wall == LEFT, 1.0, np.where(wall == RIGHT, -1.0, 0.0))
    ny = np.where(wall == BOTTOM, 1.0, 0.0)
    # residual = dumped wall force minus analytic normal forces, per particle
    res_x = frame.fwall_x.copy()
    res_y = frame.fwall_y.copy()
    np.subtract.at(res_x, row, fn * nx)
    np.subtract.at(res_y, row, fn * ny)
    ft = np.where(wall == BOTTOM, np.abs(res_x[row]), np.abs(res_y[row]))
    arm = rr - 0.5 * delta
    px = frame.x[row] - nx * arm
    py = frame.y[row] - ny * arm
    es_n = material.hertz_energy(rr, delta)
    es_t = material.tangential_energy(ft, rr, delta)
    return WallContacts(row, wall, delta, px, py, fn, ft, es_n, es_t)

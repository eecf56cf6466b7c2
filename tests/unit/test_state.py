"""postproc/state.py: crowns of particles and contact points, wall overlaps and energies by hand."""

from __future__ import annotations

import math

import pytest

from handmade import CROWNS, MAT, contacts, particles
from postproc.state import FrameState
from postproc.walls import Walls


def test_projectile_in_no_crown_and_contact_point_crown():
    # grain 1 centre at d = 0.9 (crown 0), grain 2 centre at d = 1.7 (crown 1); contact
    # point at 0.9 + (0.5 - 0.1/2) = 1.35 -> crown 1 although grain 1 is in crown 0
    p = particles(0, [0.9, 1.7, 0.0], ys=[0, 0, 5.0], types=[1, 1, 2])
    s = FrameState(p, contacts(0, [(1, 2, -1, 0, 0.1)]), CROWNS, MAT, Walls.none())
    assert s.particle_crown.tolist() == [0, 1, -1]
    assert s.contact_crown.tolist() == [1]


def test_wall_energy_by_hand():
    # grain r = 0.5 whose centre is 0.5 - 1e-4 above the bottom wall: delta = 1e-4 m;
    # dumped wall force = (Ft, Fn) with Fn the Hertz force and Ft = 5 N (x is the tangent)
    delta, r = 1e-4, 0.5
    y_star = 1e11 / (2 * (1 - 0.25 ** 2))
    fn = 4 / 3 * y_star * math.sqrt(r) * delta ** 1.5
    p = particles(0, [0.0], ys=[r - delta], fwall=([5.0], [fn]))
    walls = Walls(bottom=0.0, left=None, right=None)
    s = FrameState(p, None, CROWNS, MAT, walls)
    w = s.wall
    assert w.delta[0] == pytest.approx(delta, rel=1e-9)
    assert w.es_normal[0] == pytest.approx(8 / 15 * y_star * math.sqrt(r) * delta ** 2.5, rel=1e-8)
    kt = 8 * (1e11 / (4 * 1.75 * 1.25)) * math.sqrt(r * delta)
    assert w.ft[0] == pytest.approx(5.0, rel=1e-6)
    assert w.es_tangential[0] == pytest.approx(25.0 / (2 * kt), rel=1e-6)

"""Hand-built frames with hand-worked answers: events, coordination, crowns, energies."""

from __future__ import annotations

import math

import numpy as np
import pytest

from postproc.analysis.base import ResultsNotReady, Runner, RunContext
from postproc.analysis.coordination import Coordination
from postproc.analysis.energies import Energies
from postproc.analysis.events import Events
from postproc.analysis.networks import Networks
from postproc.frames import ContactFrame, ParticleFrame
from postproc.geometry import Crowns, ImpactPoint
from postproc.material import Material
from postproc.state import FrameState
from postproc.walls import Walls

MAT = Material(youngs=1e11, poisson=0.25)


def particles(step, xs, ys=None, radius=0.5, mass=1.0, vx=None, omegaz=None, types=None,
              fwall=None):
    n = len(xs)
    ys = np.zeros(n) if ys is None else np.asarray(ys, float)
    z = np.zeros(n)
    fw = (z, z) if fwall is None else (np.asarray(fwall[0], float), np.asarray(fwall[1], float))
    return ParticleFrame(step, np.arange(1, n + 1, dtype=np.int64),
                         np.ones(n, np.int64) if types is None else np.asarray(types, np.int64),
                         np.full(n, radius), np.full(n, mass), np.asarray(xs, float), ys,
                         z.copy() if vx is None else np.asarray(vx, float), z.copy(),
                         z.copy() if omegaz is None else np.asarray(omegaz, float), *fw)


def contacts(step, rows):
    """rows: (id1, id2, fx, fy, delta)."""
    a = np.asarray(rows, float).reshape(-1, 5)
    z = np.zeros(len(a))
    return ContactFrame(step, a[:, 0].astype(np.int64), a[:, 1].astype(np.int64), a[:, 2],
                        a[:, 3], z, z, z, z, a[:, 4])


def run(frames, crowns, analyses, impact_step=0, g=0.0):
    states = [FrameState(p, c, crowns, MAT, Walls.none()) for p, c in frames]
    ctx = RunContext({}, 1.0, crowns, MAT, Walls.none(), crowns.centre, impact_step, states[0],
                     None, g)
    return Runner(analyses).run(states, ctx)


# Five grains on the x axis, r = 0.625, centres 0.5 .. 4.5 (+ shift), so delta = 0.25 and
# every contact point x1 + (r - delta/2) n is the midpoint: x = 1, 2, 3, 4 (+ shift), exactly on
# the crown edges k w (w = 1): a point at d = k w belongs to crown k, whatever the id order.
CROWNS = Crowns(ImpactPoint(0.0, 0.0, 0, "test"), 1.0, 6)
X = np.array([0.5, 1.5, 2.5, 3.5, 4.5])
# A: (1,2) Fn 10, (2,3) 2, (3,4) 3 -> mean 5, strong (1,2)
# B: (2,1) listed reversed Fn 1, (2,3) 9, (4,5) 2 -> mean 4, strong (2,3); (3,4) opened,
#    (4,5) created, (1,2) strong->weak, (2,3) weak->strong
# C (all grains shifted by +1): (1,2) 6, (4,5) 2 -> mean 4, strong (1,2): (2,3) opened,
#    (1,2) weak->strong (crown at C: contact point 2.0 -> crown 2)
FRAMES = [
    (particles(0, X, radius=0.625), contacts(0, [(1, 2, -10, 0, 0.25), (2, 3, 2, 0, 0.25), (3, 4, -3, 0, 0.25)])),
    (particles(1, X, radius=0.625), contacts(1, [(2, 1, 1, 0, 0.25), (2, 3, -9, 0, 0.25), (4, 5, 2, 0, 0.25)])),
    (particles(2, X + 1.0, radius=0.625), contacts(2, [(1, 2, 6, 0, 0.25), (4, 5, -2, 0, 0.25)])),
]


def test_events_three_frames():
    ev = Events()
    run(FRAMES, CROWNS, [ev])
    s = ev.results.sample
    assert s["openings_cum"].tolist() == [0, 1, 2]
    assert s["creations_cum"].tolist() == [0, 1, 1]
    assert s["weak_to_strong_cum"].tolist() == [0, 1, 2]
    assert s["strong_to_weak_cum"].tolist() == [0, 1, 1]
    c = ev.results.crowns
    # openings: (3,4) at 3.0 in A -> crown 3; (2,3) at 2.0 in B -> crown 2 (crown at k-1)
    assert c["openings_cum"][-1].tolist() == [0, 0, 1, 1, 0, 0]
    assert c["creations_cum"][-1].tolist() == [0, 0, 0, 0, 1, 0]  # (4,5) at 4.0 in B
    # weak->strong: (2,3) at 2.0 in B, (1,2) at 1.0 + 1 in C -> both crown 2 (crown at k)
    assert c["weak_to_strong_cum"][-1].tolist() == [0, 0, 2, 0, 0, 0]
    # strong->weak: (2,1), listed reversed in B, at 1.0 -> crown 1
    assert c["strong_to_weak_cum"][-1].tolist() == [0, 1, 0, 0, 0, 0]


def test_events_before_impact_are_ignored():
    ev = Events()
    run(FRAMES, CROWNS, [ev], impact_step=2)  # only the B -> C transition counts
    s = ev.results.sample
    assert s["openings_cum"].tolist() == [0, 0, 1]
    assert s["creations_cum"].tolist() == [0, 0, 0]
    assert s["weak_to_strong_cum"].tolist() == [0, 0, 1]
    assert s["strong_to_weak_cum"].tolist() == [0, 0, 0]


def test_coordination_and_networks_frame_a():
    co, nw = Coordination(), Networks()
    run(FRAMES[:1], CROWNS, [co, nw])
    s = co.results.sample
    # contacts per grain 1,2,2,1,0 -> z = 6/5; strong grains 1,2 (max Fn 10 > 5)
    assert s["z"][0] == pytest.approx(1.2, abs=1e-15)
    assert s["z_strong"][0] == pytest.approx(1.5, abs=1e-15)
    assert s["z_weak"][0] == pytest.approx(1.0, abs=1e-15)
    assert s["n_rattlers"][0] == 1 and s["n_strong_particles"][0] == 2
    c = co.results.crowns
    assert c["z"][0, :5].tolist() == [1.0, 2.0, 2.0, 1.0, 0.0]
    assert math.isnan(c["z"][0, 5])  # empty crown
    assert c["n_particles"][0].tolist() == [1, 1, 1, 1, 1, 0]
    n = nw.results.sample
    assert n["mean_fn"][0] == pytest.approx(5.0, abs=1e-14)
    assert (n["n_contacts"][0], n["n_strong"][0], n["n_weak"][0]) == (3, 1, 2)
    assert nw.results.crowns["n_strong"][0].tolist() == [0, 1, 0, 0, 0, 0]


def test_crown_edges():
    crowns = Crowns(ImpactPoint(1.0, 2.0, 0, "test"), 5.0, 3)
    x = 1.0 + np.array([0.0, 3.0, 4.999999, 5.0, 6.0, 10.0, 15.0, -3.0])
    y = 2.0 + np.array([0.0, -4.0, 0.0, 0.0, -8.0, 0.0, 0.0, -4.0])
    # distances 0, 5 (3-4-5: exactly k w), 4.999999, 5, 10, 10, 15 (beyond), 5
    assert crowns.index(x, y).tolist() == [0, 1, 0, 1, 2, 2, -2, 1]
    assert crowns.r_inner.tolist() == [0.0, 5.0, 10.0]


def test_projectile_in_no_crown_and_contact_point_crown():
    # grain 1 centre at d = 0.9 (crown 0), grain 2 centre at d = 1.7 (crown 1); contact
    # point at 0.9 + (0.5 - 0.1/2) = 1.35 -> crown 1 although grain 1 is in crown 0
    p = particles(0, [0.9, 1.7, 0.0], ys=[0, 0, 5.0], types=[1, 1, 2])
    s = FrameState(p, contacts(0, [(1, 2, -1, 0, 0.1)]), CROWNS, MAT, Walls.none())
    assert s.particle_crown.tolist() == [0, 1, -1]
    assert s.contact_crown.tolist() == [1]


def test_energies_by_hand():
    # two grains r = 0.5, m = 2 kg; grain 1: v = 3 m/s, w = 4 rad/s; contact force on 1 is
    # (-8, 6) N along the normal (1,0): Fn = 8 N, Ft = 6 N, delta = 1e-4 m
    p = particles(0, [0.5, 1.4999], mass=2.0, vx=[3.0, 0.0], omegaz=[4.0, 0.0])
    e = Energies()
    run([(p, contacts(0, [(1, 2, -8.0, 6.0, 1e-4)]))], CROWNS, [e])
    s = e.results.sample
    ek = 0.5 * 2 * 9 + 0.5 * (0.4 * 2 * 0.25) * 16  # 9 + 1.6 = 10.6 J
    assert s["ek_material"][0] == pytest.approx(10.6, rel=1e-15)
    assert ek == pytest.approx(10.6)
    es_n = 0.4 * 8.0 * 1e-4  # (2/5) Fn delta = 3.2e-4 J
    y = 1e11
    g_star = y / (4 * 1.75 * 1.25)  # 1.142857e10 Pa
    kt = 8 * g_star * math.sqrt(0.25 * 1e-4)  # R* = 0.25 m
    es_t = 36.0 / (2 * kt)
    c = e.results.crowns
    assert c["es_normal"][0].sum() == pytest.approx(es_n, rel=1e-12)
    assert c["es_tangential"][0].sum() == pytest.approx(es_t, rel=1e-12)
    assert s["es"][0] == pytest.approx(es_n + es_t, rel=1e-12)
    assert s["w_friction"][0] == 0.0  # the release frame defines the input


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


def test_results_before_conclude_raise():
    with pytest.raises(ResultsNotReady, match="before conclude"):
        Events().results

"""postproc/analysis/energies.py: kinetic, normal and tangential strain energy by hand."""

from __future__ import annotations

import math

import pytest

from handmade import CROWNS, contacts, particles, run
from postproc.analysis.energies import Energies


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

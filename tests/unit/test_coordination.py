"""postproc/analysis/coordination.py (and the networks it is read with) on hand-built frame A."""

from __future__ import annotations

import math

import pytest

from handmade import CROWNS, FRAMES, run
from postproc.analysis.coordination import Coordination
from postproc.analysis.networks import Networks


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

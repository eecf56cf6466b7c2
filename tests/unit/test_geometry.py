"""postproc/geometry.py: crowns around an impact point, the boundary rule d = k w -> crown k,
points beyond the outermost crown, and per-crown sums."""

from __future__ import annotations

import numpy as np
import pytest

from postproc.geometry import BEYOND, Crowns, ImpactPoint, crown_sum

CENTRE = ImpactPoint(1.0, 2.0, 0, "test")


def test_crown_edges():
    crowns = Crowns(ImpactPoint(1.0, 2.0, 0, "test"), 5.0, 3)
    x = 1.0 + np.array([0.0, 3.0, 4.999999, 5.0, 6.0, 10.0, 15.0, -3.0])
    y = 2.0 + np.array([0.0, -4.0, 0.0, 0.0, -8.0, 0.0, 0.0, -4.0])
    # distances 0, 5 (3-4-5: exactly k w), 4.999999, 5, 10, 10, 15 (beyond), 5
    assert crowns.index(x, y).tolist() == [0, 1, 0, 1, 2, 2, -2, 1]
    assert crowns.r_inner.tolist() == [0.0, 5.0, 10.0]


def test_covering_holds_every_disc():
    # centre (1, 2), w = 2: discs at distance 3 (r 0.5 -> reach 3.5) and 5 (3-4-5, r 1 -> 6.0)
    # need floor(6.0 / 2) + 1 = 4 crowns; the reach d + r = 6 = 3 w exactly opens crown 3
    x = 1.0 + np.array([3.0, 3.0])
    y = 2.0 + np.array([0.0, -4.0])
    crowns = Crowns.covering(CENTRE, 2.0, x, y, np.array([0.5, 1.0]))
    assert (crowns.n, crowns.width, crowns.centre) == (4, 2.0, CENTRE)
    assert crowns.r_inner.tolist() == [0.0, 2.0, 4.0, 6.0]
    assert crowns.r_outer.tolist() == [2.0, 4.0, 6.0, 8.0]
    # centres only (radius 0): farthest d = 5 -> floor(5 / 2) + 1 = 3 crowns
    assert Crowns.covering(CENTRE, 2.0, x, y).n == 3
    # reach 5.9 < 6: still 3 crowns
    assert Crowns.covering(CENTRE, 2.0, x, y, 0.9).n == 3
    # no points: one crown
    assert Crowns.covering(CENTRE, 2.0, np.empty(0), np.empty(0)).n == 1
    with pytest.raises(ValueError, match="crown width must be positive"):
        Crowns.covering(CENTRE, 0.0, x, y)


def test_index_boundaries_and_beyond():
    crowns = Crowns(CENTRE, 0.5, 4)  # crowns 0..3 cover d < 2.0
    # d = 0, 0.5 (k = 1 exactly), 1.0 (k = 2 exactly, on the y axis), 1.5 (k = 3 exactly),
    # 1.999 (last crown), 2.0 (= n w: beyond), 7.5 (beyond)
    d = np.array([0.0, 0.5, 1.0, 1.5, 1.999, 2.0, 7.5])
    x = 1.0 + np.where(np.arange(d.size) == 2, 0.0, d)
    y = 2.0 - np.where(np.arange(d.size) == 2, d, 0.0)
    k = crowns.index(x, y)
    assert k.tolist() == [0, 1, 2, 3, 3, BEYOND, BEYOND]
    assert BEYOND == -2 and k.dtype == np.int64


def test_crown_sum_counts_and_weights_ignoring_negative_crowns():
    crown = np.array([0, 2, 2, -1, -2, 1, 2])
    values = np.array([1.5, 2.0, 4.0, 100.0, 1000.0, 0.25, 0.5])
    # crown 0: 1.5; crown 1: 0.25; crown 2: 2 + 4 + 0.5 = 6.5; crown 3: empty; -1 and -2 dropped
    got = crown_sum(crown, values, 4)
    assert got.tolist() == [1.5, 0.25, 6.5, 0.0] and got.dtype == np.float64
    assert crown_sum(crown, None, 4).tolist() == [1.0, 1.0, 3.0, 0.0]  # counts
    # crowns >= n are not listed: n = 2 keeps crowns 0 and 1 only
    assert crown_sum(crown, values, 2).tolist() == [1.5, 0.25]

"""Ejected grains on hand-made frames (definition in postproc/analysis/ejecta.py)."""

from __future__ import annotations

import numpy as np

from postproc.analysis.base import Runner
from postproc.analysis.ejecta import Ejecta, ejected
from postproc.frames import ContactFrame, ParticleFrame
from postproc.geometry import Crowns, ImpactPoint
from postproc.run import Run


def test_definition_on_a_column_of_grains():
    # a bed of two touching grains (0, 1) side by side on y = 0.5 (tops at 1.0); grain 2 flies
    # above grain 0 (lowest point 1.2 > 1.0): ejected; grain 3 floats inside the bed's column
    # under grain 1's top (lowest point 0.6 < 1.0): a rattler, not ejected; grain 4 is
    # contact-free far to the side with no bed grain under it: ejected; grain 5 (x = 3) is in
    # contact (a bed grain): no.
    x = np.array([0.0, 1.0, 0.1, 1.2, 10.0, 3.0])
    y = np.array([0.5, 0.5, 1.7, 1.1, 0.5, 0.5])
    r = np.full(6, 0.5)
    free = np.array([False, False, True, True, True, False])
    bed = ~free
    np.testing.assert_array_equal(ejected(x, y, r, free, bed),
                                  [False, False, True, False, True, False])
    # lowest point exactly on the surface is not above it
    y2 = y.copy()
    y2[2] = 1.5
    assert not ejected(x, y2, r, free, bed)[2]
    # no bed at all: every contact-free grain is in flight
    assert ejected(x, y, r, np.ones(6, bool), np.zeros(6, bool)).all()


def _frame(step: int, y_fly: float, vy: float) -> tuple[ParticleFrame, ContactFrame]:
    # grains 1 and 2 touch (delta 0.1); grain 3 (mass 2) is at height y_fly moving at vy
    ids = np.array([1, 2, 3])
    p = ParticleFrame(step, ids, np.ones(3, np.int64), np.full(3, 0.5), np.array([1.0, 1.0, 2.0]),
                      np.array([0.0, 0.9, 0.0]), np.array([0.5, 0.5, y_fly]), np.zeros(3),
                      np.array([0.0, 0.0, vy]), np.zeros(3), np.zeros(3), np.zeros(3))
    c = ContactFrame(step, np.array([1]), np.array([2]), np.array([-1.0]), np.zeros(1),
                     np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), np.array([0.1]))
    return p, c


def test_counts_and_energies_per_frame():
    frames = [_frame(0, 1.45, 0.0), _frame(1, 2.0, 3.0)]  # touching grain 1 at first, then flying
    crowns = Crowns(ImpactPoint(0.0, 1.0, 0, "test"), 1.0, 3)
    run = Run.from_frames(frames, {"GRAVITY": 1, "G_ACC": 10.0}, 0.1, crowns=crowns)
    obj = Ejecta()
    Runner([obj]).run(run.frames(), run)
    s = obj.results.sample
    np.testing.assert_array_equal(s["n_ejecta"], [0, 1])  # frame 0: lowest point 0.95 < top 1.0
    np.testing.assert_allclose(s["ek_ejecta"], [0.0, 0.5 * 2.0 * 9.0])
    np.testing.assert_allclose(s["ep_ejecta"], [0.0, 10.0 * 2.0 * (2.0 - 1.45)])
    # grain 3's centre (0, 2) is 1.0 from the impact point (0, 1): crown 1
    np.testing.assert_array_equal(obj.results.crowns["n_ejecta"], [[0, 0, 0], [0, 1, 0]])

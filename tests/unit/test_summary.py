"""postproc/summary.py: the openings stop time and the front fit on hand-made series."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from postproc.geometry import ImpactPoint
from postproc.summary import front_fit, openings_stop_time, summarise


def test_openings_stop_time_one_percent_of_the_final_count():
    time = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    cum = np.array([0.0, 50.0, 90.0, 99.0, 99.5, 100.0])
    # remaining = 100, 50, 10, 1, 0.5, 0; < 1 % of 100 first at t = 0.4 (1 is not < 1)
    assert openings_stop_time(time, cum) == 0.4
    # 10 %: remaining < 10 first at t = 0.3 (10 is not < 10)
    assert openings_stop_time(time, cum, fraction=0.1) == 0.3
    # a count that has stopped from the start: t = 0 (remaining 0 < 0.05)
    assert openings_stop_time(time[:2], np.array([5.0, 5.0])) == 0.0
    # no openings at all, or no samples: undefined
    assert openings_stop_time(time, np.zeros(6)) is None
    assert openings_stop_time(np.empty(0), np.empty(0)) is None


def test_front_fit_recovers_a_known_speed():
    # a front at c = 250 m/s starting at t0 = 2 ms: t = 0.002 + d / 250 at crown mid-distances
    # d = 0.9, 2.7, 4.5 m (w = 1.8 m): t = 0.0056, 0.0128, 0.02 s; slope 1/250 = 0.004 s/m
    mid = np.array([0.9, 2.7, 4.5])
    t = 0.002 + mid / 250.0
    fit = front_fit(mid, t)
    assert fit["speed"] == pytest.approx(250.0, rel=1e-12)
    assert fit["t0"] == pytest.approx(0.002, rel=1e-12)
    assert fit["slope"] == pytest.approx(0.004, rel=1e-12)
    # least squares through scattered peaks: (0, 1), (1, 2), (2, 4) -> slope 1.5, t0 5/6,
    # speed 1/1.5 = 2/3
    fit = front_fit(np.array([0.0, 1.0, 2.0]), np.array([1.0, 2.0, 4.0]))
    assert fit["speed"] == pytest.approx(2 / 3, rel=1e-12)
    assert fit["t0"] == pytest.approx(5 / 6, rel=1e-12)


def test_front_fit_without_a_front():
    assert front_fit(np.array([1.0]), np.array([0.1])) == {"speed": None, "t0": None}
    assert front_fit(np.array([1.0, 1.0]), np.array([0.1, 0.2])) == {"speed": None, "t0": None}
    # peaks earlier farther out (slope -1): no speed, t0 still reported
    fit = front_fit(np.array([1.0, 2.0]), np.array([2.0, 1.0]))
    assert fit["speed"] is None and fit["t0"] == pytest.approx(3.0, rel=1e-12)


def test_summarise_crowns_and_front_from_a_hand_made_table():
    # two crowns of w = 1 m (mid-distances 0.5 and 1.5 m), KE peaks at t = 0.01 and 0.02 s:
    # slope (0.02 - 0.01) / 1 = 0.01 s/m -> front speed 100 m/s, t0 = 0.01 - 0.5 * 0.01 = 0.005 s
    rows = []
    for k, eks, opens in ((0, [0.0, 5.0, 1.0], [0, 10, 10]), (1, [0.0, 2.0, 3.0], [0, 0, 4])):
        for i, (ek, o) in enumerate(zip(eks, opens)):
            rows.append({"crown": k, "step": i, "time": 0.01 * i, "r_inner": float(k),
                         "r_outer": k + 1.0, "ek": ek, "n_particles": 3, "openings_cum": o})
    out = summarise(pd.DataFrame(rows), None, None, {}, ImpactPoint(0.0, 0.0, 1, "contact"), 1)
    c0, c1 = out["crowns"]
    assert (c0["crown"], c0["h"], c0["ke_peak_time"], c0["ke_peak"]) == (0, 0.0, 0.01, 5.0)
    assert (c1["crown"], c1["h"], c1["ke_peak_time"], c1["ke_peak"]) == (1, 1.0, 0.02, 3.0)
    # crown 0 reaches its 10 openings at t = 0.01; crown 1 its 4 at t = 0.02
    assert (c0["openings_final"], c0["openings_stop_time"]) == (10, 0.01)
    assert (c1["openings_final"], c1["openings_stop_time"]) == (4, 0.02)
    front = out["front"]
    assert front["speed"] == pytest.approx(100.0, rel=1e-9)
    assert front["t0"] == pytest.approx(0.005, rel=1e-9)
    assert front["crowns_used"] == [0, 1] and front["t_crossed"] == 0.02
    assert out["impact"] == {"x": 0.0, "y": 0.0, "step": 1, "source": "contact"}

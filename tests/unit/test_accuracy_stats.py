"""workflows/scripts/accuracy_stats.py: the paired equivalence test against the reference's
seed-to-seed spread, on hand-made numbers whose interval and verdict are known."""

from __future__ import annotations

import math
import sys

import pandas as pd
import pytest

from conftest import REPO

sys.path.insert(0, str(REPO / "workflows" / "scripts"))  # the study's scripts
import accuracy_stats as st  # noqa: E402

#: t(0.975, 2), the 95 % two-sided Student quantile for 3 pairs, in closed form: for 2 degrees of
#: freedom the quantile of probability p is (2p - 1) sqrt(2 / (4 p (1 - p)))
T_975_2 = 0.95 * math.sqrt(2 / (4 * 0.975 * 0.025))


def test_known_differences_give_the_known_interval_and_verdict() -> None:
    refs = [10.0, 20.0, 30.0]             # s_ref = 10
    values = [11.0, 22.0, 33.0]           # d = 1, 2, 3: mean 2, std 1
    res = st.paired_test(values, refs)
    half = T_975_2 / math.sqrt(3)
    assert res["n"] == 3 and res["n_ref"] == 3
    assert res["ref_mean"] == pytest.approx(20.0) and res["ref_std"] == pytest.approx(10.0)
    assert res["mean_diff"] == pytest.approx(2.0) and res["half"] == pytest.approx(half, rel=1e-12)
    assert (res["ci_low"], res["ci_high"]) == (pytest.approx(2 - half), pytest.approx(2 + half))
    assert res["ratio"] == pytest.approx((2 + half) / 10)
    # paired t = 2 / (1 / sqrt 3); two-sided p for 2 dof is 1 - t / sqrt(2 + t^2)
    assert res["p_value"] == pytest.approx(1 - math.sqrt(12 / 14), rel=1e-9)
    assert res["verdict"] == st.INDISTINGUISHABLE


def test_the_same_differences_against_a_narrow_spread_are_refused() -> None:
    refs = [10.0, 12.0, 14.0]             # s_ref = 2 < 2 + 2.48
    res = st.paired_test([11.0, 14.0, 17.0], refs)
    assert res["mean_diff"] == pytest.approx(2.0) and res["ref_std"] == pytest.approx(2.0)
    assert res["verdict"] == st.DIFFERENT and res["ratio"] > 1
    # an interval that only just fits: d = 0, +-1 around 0 with s_ref large enough
    fits = st.paired_test([10.0, 13.0, 13.0], refs)   # d = 0, 1, -1: mean 0, std 1
    assert fits["ci_high"] == pytest.approx(T_975_2 / math.sqrt(3))  # 2.484 > s_ref = 2
    assert fits["verdict"] == st.DIFFERENT            # a zero mean is not enough: the interval counts


def test_a_variant_clearly_outside_the_spread_is_refused() -> None:
    refs = [1.0, 2.0, 3.0, 4.0, 5.0]      # s_ref = 1.58
    values = [r + 5.0 for r in refs]      # a certain shift of 5: std(d) = 0
    res = st.paired_test(values, refs)
    assert res["half"] == 0 and res["mean_diff"] == pytest.approx(5.0)
    assert res["verdict"] == st.DIFFERENT and res["p_value"] == 0.0
    assert res["ratio"] == pytest.approx(5.0 / res["ref_std"])


def test_undefined_values_are_dropped_and_counted() -> None:
    # a restitution: seed 2 has no rebound in the variant, seed 4 none in the reference
    values = [0.30, None, 0.32, 0.31, 0.29]
    refs = [0.31, 0.35, 0.30, math.nan, 0.28]
    res = st.paired_test(values, refs)
    assert res["n"] == 3                  # seeds 1, 3, 5
    assert res["n_ref"] == 4              # the reference's spread: every seed where it is defined
    assert res["ref_std"] == pytest.approx(pd.Series([0.31, 0.35, 0.30, 0.28]).std())
    assert res["mean_diff"] == pytest.approx((-0.01 + 0.02 + 0.01) / 3)
    one = st.paired_test([0.3, None, None], [0.31, 0.35, 0.30])
    assert one["n"] == 1 and one["verdict"] == st.UNDECIDED and math.isnan(one["p_value"])
    with pytest.raises(ValueError, match="one per seed"):
        st.paired_test([1.0, 2.0], [1.0])


def test_identical_runs_and_rounding() -> None:
    same = st.paired_test([5.0, 5.0, 5.0], [5.0, 5.0, 5.0])  # s_ref = 0 and d = 0
    assert same["verdict"] == st.INDISTINGUISHABLE and same["p_value"] == 1.0
    rounding = st.paired_test([5.0 * (1 + 1e-13)] * 3, [5.0] * 3)  # the same frame up to rounding
    assert rounding["verdict"] == st.INDISTINGUISHABLE
    frame = st.paired_test([5.001] * 3, [5.0] * 3)  # another frame while every reference seed agrees
    assert frame["verdict"] == st.DIFFERENT


def _run(restitution, counts=(300, 50), peaks=(1.0, 2.0), grains=(40, 40), speed=1000.0, excess=0.0):
    crowns = {k: {"grains": grains[k], "openings": float(counts[k]), "weak_to_strong": float(counts[k]),
                  "strong_to_weak": float(counts[k]), "ke_peak_time": 0.01 * (k + 1), "ke_peak": peaks[k],
                  "openings_stop_time": 0.4} for k in range(2)}
    return {"crowns": crowns, "front_speed": speed, "restitution": restitution, "energy_excess": excess}


def test_metric_verdicts_per_crown_and_undefined_restitution() -> None:
    refs = [_run(0.30, counts=(300 + 20 * i, 50), peaks=(10.0 + i, 5.0 + i), speed=1000 + 10 * i)
            for i in range(4)]
    # crown 0's peak follows the reference closely; crown 1's is off by 3 s_ref: the metric fails there
    vars_ = [_run(None if i == 1 else 0.30 + 0.001 * i, counts=(300 + 20 * i + (i % 2), 50),
                  peaks=(10.0 + i + 0.01 * (i % 2), 5.0 + i + 4.0), speed=1000 + 10 * i) for i in range(4)]
    res = st.metric_verdicts(vars_, refs, min_crown_grains=20, min_count=100)
    assert res["ke_peak"]["verdict"] == st.DIFFERENT and res["ke_peak"]["crown"] == 1
    assert res["ke_peak"]["mean_diff"] == pytest.approx(4.0)
    assert res["ke_peak_time"]["verdict"] == st.INDISTINGUISHABLE  # identical: d = 0
    # counts: crown 1 has 50 < 100 events in the reference and is not compared
    assert res["openings"]["crown"] == 0 and res["openings"]["verdict"] == st.INDISTINGUISHABLE
    assert res["front_speed"]["crown"] is None and res["front_speed"]["mean_diff"] == 0.0
    # the restitution is compared over the 3 seeds where the variant rebounds too
    assert res["restitution"]["n"] == 3 and res["restitution"]["n_ref"] == 4
    assert res["energy_excess"]["verdict"] == st.INDISTINGUISHABLE
    # a missing seed (None) is left out of every metric
    res = st.metric_verdicts([None, *vars_[1:]], refs, 20, 100)
    assert res["front_speed"]["n"] == 3 and res["restitution"]["n"] == 2


def test_a_crown_too_small_in_one_run_is_not_compared() -> None:
    refs = [_run(0.3, peaks=(10.0 + i, 5.0 + i)) for i in range(3)]
    vars_ = [_run(0.3, peaks=(10.0 + i, 50.0), grains=(40, 5)) for i in range(3)]  # crown 1: 5 grains
    res = st.metric_verdicts(vars_, refs, 20, 100)
    assert res["ke_peak"]["crown"] == 0 and res["ke_peak"]["verdict"] == st.INDISTINGUISHABLE


def test_run_numbers_reads_the_outcome_restitution() -> None:
    crowns = pd.DataFrame([{"crown": 0, "step": s, "n_particles": 30, "openings_cum": c, "weak_to_strong_cum": c,
                            "strong_to_weak_cum": c} for s, c in ((0, 0), (100, 120))])
    summary = {"crowns": [{"crown": 0, "ke_peak_time": 0.01, "ke_peak": 3.0, "openings_stop_time": 0.2}],
               "front": {"speed": 900.0}, "energy": {"max_excess": 0.0},
               "projectile": {"restitution_normal": 0.9, "outcome": {"class": "deflection",
                                                                     "restitution_normal": None}}}
    got = st.run_numbers(summary, crowns)
    assert got["restitution"] is None  # the outcome's value, not the old projectile.restitution_normal
    assert got["crowns"][0] == {"grains": 30, "openings": 120.0, "weak_to_strong": 120.0, "strong_to_weak": 120.0,
                                "ke_peak_time": 0.01, "ke_peak": 3.0, "openings_stop_time": 0.2}
    assert got["front_speed"] == 900.0

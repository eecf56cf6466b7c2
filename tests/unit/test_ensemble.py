"""Ensembles: realisations of a scene (seeds, impact points, run ids) and statistics over
hand-made realisation tables whose mean, spread and confidence interval are known."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from postproc.ensemble import EnsembleError, ensemble, flatten, number_stats, realisations_needed, t_quantile
from postproc.ensemble_plots import ENSEMBLE_FIGURES, make_ensemble_figures
from postproc.realisations import van_der_corput
from postproc.scene import SceneError, deposit_key, deposit_vars, expand_runs, impact_vars

SCENES = Path(__file__).resolve().parents[2] / "workflows" / "scenes"


@pytest.fixture
def scenes(tmp_path: Path) -> Path:
    shutil.copy(SCENES / "_base.yaml", tmp_path / "_base.yaml")
    return tmp_path


def _runs(scenes: Path, text: str, sweeps: dict | None = None):
    (scenes / "ens.yaml").write_text("numerics: {t_end: 0.5}\n" + text)
    config = {"scenes": "ens"} | ({"sweeps": {"ens": sweeps}} if sweeps else {})
    return expand_runs(config, "config", scenes)


def test_van_der_corput_fills_the_unit_interval_in_nested_halves():
    assert [van_der_corput(k) for k in range(1, 8)] == [0.5, 0.25, 0.75, 0.125, 0.625, 0.375, 0.875]
    # the first 2^m - 1 terms are the multiples of 2^-m: evenly spread at every such count
    assert sorted(van_der_corput(k) for k in range(1, 16)) == [i / 16 for i in range(1, 16)]


def test_seed_realisations_have_their_own_deposit_and_keep_the_impact_point(scenes):
    runs = _runs(scenes, "ensemble: {realisations: 3, vary: seed, x_span_rm: 20}\n")
    assert [r.run_id for r in runs] == [f"ens/realisations/r=00{k}" for k in (1, 2, 3)]
    assert [r.scene["sample"]["seed"] for r in runs] == [1, 2, 3]
    assert {r.scene["impact"]["x_offset_rm"] for r in runs} == {0.0}
    assert len({deposit_key(r.scene) for r in runs}) == 3
    assert {r.ensemble_id for r in runs} == {"ens/ensemble"} and [r.realisation for r in runs] == [1, 2, 3]


def test_impact_point_realisations_share_one_deposit(scenes):
    runs = _runs(scenes, "impact: {x_offset_rm: 2.0}\nensemble: {realisations: 4, vary: impact_point, x_span_rm: 16}\n")
    assert [r.scene["impact"]["x_offset_rm"] for r in runs] == [2.0, -2.0, 6.0, -4.0]
    assert len({deposit_key(r.scene) for r in runs}) == 1
    # realisation 1 is the scene itself: it shares the un-varied scene's deposit
    (scenes / "one.yaml").write_text("numerics: {t_end: 0.5}\nimpact: {x_offset_rm: 2.0}\n")
    single = expand_runs({"scenes": "one"}, "config", scenes)[0]
    assert deposit_key(single.scene) == deposit_key(runs[0].scene) and single.run_id == "one"


def test_adding_realisations_keeps_the_earlier_ones(scenes):
    few = _runs(scenes, "ensemble: {realisations: 3, vary: both, x_span_rm: 20}\n")
    many = _runs(scenes, "ensemble: {realisations: 7, vary: both, x_span_rm: 20}\n")
    # the same folders with the same deck arguments: Snakemake does not redo them
    assert [(r.run_id, impact_vars(r.scene), deposit_vars(r.scene)) for r in few] == \
        [(r.run_id, impact_vars(r.scene), deposit_vars(r.scene)) for r in many[:3]]


def test_a_swept_ensemble_puts_the_realisation_last(scenes):
    runs = _runs(scenes, "ensemble: {realisations: 2, vary: both, x_span_rm: 10}\n", {"impact.speed": [10, 20]})
    assert [r.run_id for r in runs] == ["ens/sweep/speed=10/r=001", "ens/sweep/speed=10/r=002",
                                        "ens/sweep/speed=20/r=001", "ens/sweep/speed=20/r=002"]
    assert [r.ensemble_id for r in runs] == ["ens/sweep/speed=10/ensemble"] * 2 + ["ens/sweep/speed=20/ensemble"] * 2
    assert [r.swept for r in runs] == [{"impact.speed": 10}] * 2 + [{"impact.speed": 20}] * 2


@pytest.mark.parametrize("text, message", [
    ("ensemble: {realisations: 3, vary: both, x_span_rm: 200}\n",
     "ensemble.x_span_rm = 200: puts impact points at -50 .. 50 Rm from the middle; they must stay one projectile "
     "diameter inside the walls (|offset| <= 48 Rm)"),
    ("ensemble: {realisations: 0, vary: seed, x_span_rm: 0}\n", "ensemble.realisations = 0: must be >= 1"),
    ("ensemble: {realisations: 2, vary: sometimes, x_span_rm: 0}\n", "ensemble.vary = 'sometimes': must be one of"),
    ("sample: {seed: 99999}\nensemble: {realisations: 5, vary: seed, x_span_rm: 0}\n",
     "ensemble.realisations = 5: needs seeds up to 100003, above the largest, 100000"),
])
def test_bad_ensembles_are_refused_in_one_line(scenes, text, message):
    with pytest.raises(SceneError) as err:
        _runs(scenes, text)
    assert message in str(err.value) and "ens.yaml" in str(err.value) and "\n" not in str(err.value)


def test_number_stats_of_known_values():
    s = number_stats(np.array([1.0, 2.0, 3.0, 4.0, np.nan]))
    assert s["n"] == 4 and s["mean"] == 2.5 and s["min"] == 1.0 and s["max"] == 4.0
    assert s["std"] == pytest.approx(math.sqrt(5.0 / 3.0), rel=1e-15)
    # Student t, 3 degrees of freedom: t(0.975) = 3.182446305284263
    assert t_quantile(4) == pytest.approx(3.182446305284263, rel=1e-12)
    assert s["ci95"] == pytest.approx(3.182446305284263 * math.sqrt(5.0 / 3.0) / 2.0, rel=1e-12)
    assert s["q50"] == 2.5 and s["q05"] == pytest.approx(1.15) and s["q95"] == pytest.approx(3.85)
    one = number_stats(np.array([np.nan, 7.0]))
    assert one["n"] == 1 and one["mean"] == 7.0 and one["std"] is None and one["ci95"] is None
    assert number_stats(np.array([np.nan]))["mean"] is None


def test_realisations_needed_for_a_5_percent_half_width():
    n = realisations_needed(100.0, 10.0)
    assert t_quantile(n) * 10.0 / math.sqrt(n) <= 5.0 < t_quantile(n - 1) * 10.0 / math.sqrt(n - 1)
    assert n == 18
    assert realisations_needed(0.0, 1.0) is None


def _realisation(root: Path, k: int, scale: float, outcome: str, restitution: float | None) -> Path:
    """Hand-made tables of one realisation: crown 0 and 1 at steps 0, 10, 20 (crown 1 missing at
    step 20 in realisation 2), ek = scale * (crown + 1) * step."""
    tables = root / f"r={k:03d}" / "tables"
    tables.mkdir(parents=True)
    rows = [(c, s) for s in (0, 10, 20) for c in (0, 1) if not (k == 2 and c == 1 and s == 20)]
    crowns = pd.DataFrame({"step": [s for _, s in rows], "time": [1e-3 * s for _, s in rows],
                           "crown": [c for c, _ in rows], "r_inner": [1.8 * c for c, _ in rows],
                           "r_outer": [1.8 * (c + 1) for c, _ in rows],
                           "ek": [scale * (c + 1) * s for c, s in rows], "n_particles": [10 + c for c, _ in rows]})
    crowns.to_parquet(tables / "crowns.parquet")
    sample = pd.DataFrame({"step": [0, 10, 20], "time": [0.0, 0.01, 0.02], "w_friction": [0.0, scale, 2 * scale]})
    sample.to_parquet(tables / "sample.parquet")
    summary = {"run": {"scene_name": f"ens/realisations/r={k:03d}", "crown_width_rm": 6.0},
               "front_onset": {"speed": 800.0 + 100.0 * k},
               "projectile": {"outcome": {"class": outcome, "restitution_normal": restitution}},
               "crowns": [{"crown": 0, "h": 0.0, "ke_peak": 10.0 * k}],
               "units": {"front_onset": {"speed": "m/s"}, "crowns[]": {"ke_peak": "J"}}}
    (tables / "summary.json").write_text(json.dumps(summary))
    return tables


def test_ensemble_tables_of_hand_made_realisations(tmp_path: Path):
    dirs = [_realisation(tmp_path, 1, 1.0, "rebound", 0.2), _realisation(tmp_path, 2, 2.0, "deflection", None),
            _realisation(tmp_path, 3, 3.0, "rebound", 0.4)]
    out = tmp_path / "ens" / "ensemble"
    summary = ensemble(dirs, out)
    assert summary["n_realisations"] == 3
    front = summary["headline"]["front_onset.speed"]
    assert (front["n"], front["mean"], front["std"], front["unit"]) == (3, 1000.0, 100.0, "m/s")
    assert front["ci95"] == pytest.approx(t_quantile(3) * 100.0 / math.sqrt(3.0), rel=1e-12)
    # a restitution exists only for a rebound: 2 values, never a zero for the deflection
    e_n = summary["headline"]["projectile.outcome.restitution_normal"]
    assert (e_n["n"], e_n["mean"]) == (2, pytest.approx(0.3))
    assert summary["counts"]["projectile.outcome.class"] == {"deflection": 1, "rebound": 2}
    assert summary["numbers"]["crowns.c0.ke_peak"]["mean"] == 20.0
    crowns = pd.read_parquet(out / "crowns.parquet")
    row = crowns[(crowns.quantity == "ek") & (crowns.crown == 1) & (crowns.step_first == 10)].iloc[0]
    assert (row["n"], row["mean"], row["q50"]) == (3, 40.0, 40.0)  # 2 x (1, 2, 3) x 10
    assert row["std"] == pytest.approx(20.0)
    gap = crowns[(crowns.quantity == "ek") & (crowns.crown == 1) & (crowns.step_first == 20)].iloc[0]
    assert (gap["n"], gap["mean"]) == (2, 80.0)  # realisation 2 has no row there: 2 x 20 x (1, 3) / 2
    assert set(crowns.quantity) == {"ek", "n_particles"}  # r_inner, r_outer are geometry, not statistics
    sample = pd.read_parquet(out / "sample.parquet")
    assert sample[(sample.quantity == "w_friction") & (sample.step_first == 20)]["mean"].item() == 4.0
    rows = pd.read_csv(out / "realisations.csv")
    assert list(rows["realisation"]) == [1, 2, 3] and list(rows["front_onset.speed"]) == [900.0, 1000.0, 1100.0]
    written = make_ensemble_figures(out, out / "figures")
    assert {p.stem for p in written} == set(ENSEMBLE_FIGURES)


def test_flatten_leaves_out_the_run_and_lists():
    flat = flatten({"run": {"x": 1}, "front": {"speed": 1.0, "crowns_used": [1, 2]}, "ok": {"flag": True},
                    "crowns": [{"crown": 3, "ke_peak": 2.0}]})
    assert flat == {"front.speed": 1.0, "ok.flag": 1, "crowns.c3.ke_peak": 2.0}


def test_realisations_on_other_time_steps_are_interpolated_onto_the_first(tmp_path: Path):
    a = _realisation(tmp_path, 1, 1.0, "rebound", 0.2)
    b = _realisation(tmp_path, 3, 1.0, "rebound", 0.2)
    # b's dt is 1.5 x a's and its last row is at 0.015 s: w_friction = 100 t there, 50 t in a
    pd.DataFrame({"step": [0, 10], "time": [0.0, 0.015], "w_friction": [0.0, 1.5]}).to_parquet(b / "sample.parquet")
    pd.DataFrame({"step": [0, 10, 20], "time": [0.0, 0.01, 0.02], "w_friction": [0.0, 0.5, 1.0]}).to_parquet(
        a / "sample.parquet")
    ensemble([a, b], tmp_path / "out")
    w = pd.read_parquet(tmp_path / "out" / "sample.parquet").query("quantity == 'w_friction'").set_index("time")
    assert list(w["step_first"]) == [0, 10, 20]
    assert w.loc[0.01, "n"] == 2 and w.loc[0.01, "mean"] == pytest.approx((0.5 + 1.0) / 2, rel=1e-12)
    assert w.loc[0.02, "n"] == 1 and w.loc[0.02, "mean"] == 1.0  # b does not reach 0.02 s: left out
    with pytest.raises(EnsembleError, match="at least two realisations"):
        ensemble([a], tmp_path / "out")

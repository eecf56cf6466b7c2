"""Rebound statistics on hand-made trajectories: the coefficients and angles of
postproc/rebound.py, the outcome rule of postproc/summary.py for oblique incidence and for
projectile.txt alone, and the tables and figures of postproc/restitution.py. No LIGGGHTS."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from postproc import rebound
from postproc.geometry import ImpactPoint
from postproc.restitution import OUTCOMES, quantile_table, restitution
from postproc.restitution_plots import RESTITUTION_FIGURES, make_restitution_figures
from postproc.summary import emerging_exit, projectile_outcome

IMPACT = ImpactPoint(0.0, 1.0, 1, "test")
S60, C60 = math.sin(math.radians(60)), math.cos(math.radians(60))


# ------------------------------------------------------------------ coefficients and angles
def test_oblique_coefficients_by_hand():
    # in at 60 deg from the normal at 10 m/s: (8.660, -5); out (4, 2): e_n = 2 / 5, e_t = 4 / 8.660,
    # E_trans ratio (16 + 4) / 100, rebound angle atan2(2, 4) = 26.57 deg from the surface
    c = rebound.coefficients((10 * S60, -10 * C60), (4.0, 2.0), ek_in=100.0, ek_out=25.0)
    assert c["restitution_normal"] == pytest.approx(0.4)
    assert c["restitution_tangential"] == pytest.approx(4.0 / (10 * S60))
    assert c["restitution_energy"] == pytest.approx(0.25)
    assert c["restitution_energy_translational"] == pytest.approx(0.2)
    assert c["rebound_angle_deg"] == pytest.approx(math.degrees(math.atan2(2.0, 4.0)))
    assert c["incidence_deg"] == pytest.approx(60.0)


def test_tangential_direction_follows_the_incoming_motion():
    # the same bounce mirrored in x (moving to -x): same coefficients and angle
    a = rebound.coefficients((10 * S60, -10 * C60), (4.0, 2.0), 100.0, 25.0)
    b = rebound.coefficients((-10 * S60, -10 * C60), (-4.0, 2.0), 100.0, 25.0)
    for key in a:
        assert b[key] == pytest.approx(a[key]), key
    # a backward exit: e_t < 0, rebound angle > 90 deg
    back = rebound.coefficients((10 * S60, -10 * C60), (-1.0, 3.0), 100.0, 10.0)
    assert back["restitution_tangential"] == pytest.approx(-1.0 / (10 * S60))
    assert back["rebound_angle_deg"] == pytest.approx(180.0 - math.degrees(math.atan2(3.0, 1.0)))


def test_normal_incidence_has_no_tangential_coefficient():
    c = rebound.coefficients((0.0, -20.0), (-1.0, 3.0), 400.0, 10.0)
    assert c["restitution_tangential"] is None
    assert c["restitution_normal"] == pytest.approx(0.15)
    # measured from the side it leaves towards: 0 .. 90 deg
    assert c["rebound_angle_deg"] == pytest.approx(math.degrees(math.atan2(3.0, 1.0)))


@pytest.mark.parametrize("v_in, v_out, inside", [
    ((0.0, -10.0), (1.0, 3.0), True),            # 18 deg off the vertical
    ((0.0, -10.0), (5.0, 1.0), False),           # 79 deg off the vertical: sideways
    ((0.0, -10.0), (-5.0, 1.0), False),
    ((10 * S60, -10 * C60), (4.0, 2.0), True),   # forward, near the mirror direction (30 deg up)
    ((10 * S60, -10 * C60), (8.0, 0.3), True),   # forward and flat: kept part of its tangential speed
    ((10 * S60, -10 * C60), (-0.8, 10.0), True),  # backward but steep (85 deg from the forward surface)
    ((10 * S60, -10 * C60), (-4.0, 2.0), False),  # flat backwards: sent back by a grain's flank
    ((10 * S60, -10 * C60), (4.0, -1.0), False),  # going down
])
def test_rebound_sector(v_in, v_out, inside):
    assert rebound.in_rebound_sector(*v_in, *v_out) is inside


def test_rebound_sector_at_normal_incidence_is_the_45_degree_cone():
    for deg in (0.0, 30.0, 44.9, 45.1, 60.0, 89.0):
        vx, vy = math.sin(math.radians(deg)), math.cos(math.radians(deg))
        assert rebound.in_rebound_sector(0.0, -1.0, vx, vy) is (deg < 45.0), deg
        assert rebound.in_rebound_sector(0.0, -1.0, -vx, vy) is (deg < 45.0), deg


# ------------------------------------------------------------------ the outcome rule
def _pdf(rows, radius=0.5):
    # rows: (step, vx, vy, n_contacts, y); mass 2 -> ek = v^2
    df = pd.DataFrame(rows, columns=["step", "vx", "vy", "n_contacts", "y"])
    df["time"] = df["step"].astype(float)
    df["y_low"] = df["y"] - radius
    df["ek"] = df["vx"] ** 2 + df["vy"] ** 2
    df["omega"] = 0.0
    return df


def test_oblique_rebound_forward_and_up_is_a_rebound():
    # in at 60 deg, (8.66, -5); leaves at step 2 forward and up (4, 2): 26.6 deg above the surface,
    # 53.4 deg from the vertical (> 45: the normal-incidence rule would call it a deflection)
    vin = (10 * S60, -10 * C60)
    out = projectile_outcome(_pdf([(0, *vin, 0, 1.6), (1, 6.0, -1.0, 1, 1.45), (2, 4.0, 2.0, 0, 1.6)]),
                             IMPACT, 1)
    assert out["class"] == "rebound"
    assert out["incidence_deg"] == pytest.approx(60.0)
    assert out["restitution_normal"] == pytest.approx(0.4)
    assert out["restitution_tangential"] == pytest.approx(4.0 / (10 * S60))
    assert out["restitution_energy"] == pytest.approx(0.2)
    assert out["rebound_angle_deg"] == pytest.approx(26.565, abs=1e-3)
    assert out["rebound_time"] == 2.0


def test_oblique_flat_backward_exit_is_a_deflection():
    vin = (10 * S60, -10 * C60)
    out = projectile_outcome(_pdf([(0, *vin, 0, 1.6), (1, 1.0, -1.0, 1, 1.45), (2, -4.0, 2.0, 0, 1.6)]),
                             IMPACT, 1)
    assert out["class"] == "deflection"
    assert out["restitution_normal"] is None and out["rebound_angle_deg"] is None
    assert out["exit_elevation_deg"] == pytest.approx(180.0 - 26.565, abs=1e-3)


def test_a_moment_free_inside_the_bed_is_no_exit():
    # free at step 2 moving up but with its lowest point (0.8) below the level 1.0, in contact
    # again at step 3; it emerges at step 5: the exit is step 4, the start of that interval
    rows = [(0, 0.0, -10.0, 0, 1.6), (1, 0.0, -2.0, 1, 1.4), (2, 0.5, 1.0, 0, 1.3), (3, 0.0, -0.5, 2, 1.3),
            (4, 0.3, 2.0, 0, 1.45), (5, 0.3, 1.8, 0, 1.55)]
    out = projectile_outcome(_pdf(rows), IMPACT, 1)
    assert out["class"] == "rebound" and out["exit_time"] == 4.0
    assert out["restitution_normal"] == pytest.approx(0.2)


def test_a_rebound_from_the_bottom_of_its_crater():
    # the lowest point is below the level at the exit row (0.9 < 1.0), above it a row later
    rows = [(0, 0.0, -10.0, 0, 1.6), (1, 0.0, -2.0, 1, 1.3), (2, 1.0, 3.0, 0, 1.4), (3, 1.0, 2.9, 0, 1.6)]
    out = projectile_outcome(_pdf(rows), IMPACT, 1)
    assert out["class"] == "rebound" and out["restitution_normal"] == pytest.approx(0.3)


def test_free_and_moving_up_when_the_table_ends_is_an_exit():
    # the decks end a run once the projectile is free and moving up (END_ON_REBOUND): still in
    # its crater at the last row, the exit is that interval's first row; sideways: a deflection.
    # Moving down at the end, it is no exit: a burial
    def rows(vy):
        return [(0, 0.0, -20.0, 0, 1.6), (1, 0.0, -2.0, 1, 1.3), (2, -5.0, vy, 0, 1.3), (3, -5.0, vy, 0, 1.31)]
    out = projectile_outcome(_pdf(rows(0.75)), IMPACT, 1)
    assert out["class"] == "deflection" and out["exit_time"] == 2.0
    assert out["exit_angle_deg"] == pytest.approx(math.degrees(math.atan2(5.0, 0.75)))
    assert projectile_outcome(_pdf(rows(-0.5)), IMPACT, 1)["class"] == "burial"


def test_never_emerging_is_a_burial_without_coefficients():
    rows = [(0, 0.0, -5.0, 0, 1.6), (1, 0.0, -1.0, 1, 1.2), (2, 0.2, 0.3, 0, 1.2), (3, 0.0, 0.0, 3, 1.1),
            (4, 0.0, -0.1, 0, 1.05)]
    out = projectile_outcome(_pdf(rows), IMPACT, 1)
    assert out["class"] == "burial"
    assert out["restitution_normal"] is None and out["v_out"] is None
    assert emerging_exit(np.array([1, 0, 1, 0, 1], bool), np.array([1.1, 0.7, 0.7, 0.6, 0.55]),
                         np.array([-5.0, -1.0, 0.3, 0.0, -0.1]), 1.0, 1) is None


def _txt(rows, force):
    # projectile.txt alone: n_contacts unknown (-1), the contact force (gravity excluded) instead
    df = _pdf([(s, vx, vy, -1, y) for s, vx, vy, y in rows])
    df["fx"] = 0.0
    df["fy"] = force
    return df


def test_projectile_txt_alone_finds_the_impact_and_the_exit():
    # free flight under g = 9.81 (time = step): row 1 is ballistic, row 2 in contact (force),
    # row 3 free and up: v_in is row 1, the last row of free flight
    g = 9.81
    df = _txt([(0, 0.0, -10.0, 1.6), (1, 0.0, -10.0 - g, 1.55), (2, 0.0, -1.0, 1.4), (3, 1.0, 3.0, 1.6)],
              [0.0, 0.0, 500.0, 0.0])
    out = projectile_outcome(df, IMPACT, None, g=g)
    assert out["class"] == "rebound"
    assert out["v_in"] == [0.0, pytest.approx(-10.0 - g)]
    assert out["restitution_normal"] == pytest.approx(3.0 / (10.0 + g))


def test_a_contact_between_two_rows_is_still_the_impact():
    # the first contact starts and ends between rows 1 and 2 (no contact row): row 2's velocity
    # is off free flight, so it is the impact row, v_in is row 1 and row 2 already the exit
    g = 9.81
    df = _txt([(0, 0.0, -10.0, 1.6), (1, 0.0, -10.0 - g, 1.55), (2, 1.0, 3.0, 1.6), (3, 1.0, 3.0 - g, 1.7)],
              [0.0, 0.0, 0.0, 0.0])
    out = projectile_outcome(df, IMPACT, None, g=g)
    assert out["class"] == "rebound" and out["exit_time"] == 2.0
    assert out["v_in"] == [0.0, pytest.approx(-10.0 - g)]


# ------------------------------------------------------------------ tables and figures
def _fake_run(root: Path, v: float, angle: float, k: int, outcome: dict) -> Path:
    run_id = f"fam/sweep/speed={v:g}/angle_deg={angle:g}/r={k:03d}"
    impact = root / "results" / run_id / "impact"
    impact.mkdir(parents=True)
    # the deposit's path relative to the impact folder, as run.json records it
    deposit = root / "results" / "_deposits" / f"d{k}"
    deposit.mkdir(parents=True, exist_ok=True)
    (deposit / "run.json").write_text(json.dumps({"params": {"SEED": 15485863 + k}}))
    params = {"V": v, "ANGLE": angle, "SPIN": 0.0, "X_OFFSET_RM": float(k),
              "DEPOSIT": f"../../../../../../_deposits/d{k}/deposit.restart"}
    (impact / "run.json").write_text(json.dumps({"scene_name": run_id, "params": params}))
    tables = impact.parent / "tables"
    tables.mkdir()
    summary = {"projectile": {"penetration": 0.01, "outcome": outcome}, "run": {"scene_name": run_id}}
    (tables / "summary.json").write_text(json.dumps(summary))
    return tables


def _rebound(e_n, e_t, e_e, angle):
    return {"class": "rebound", "restitution_normal": e_n, "restitution_tangential": e_t,
            "restitution_energy": e_e, "restitution_energy_translational": e_e, "rebound_angle_deg": angle,
            "rebound_time": 0.002, "incidence_deg": 30.0, "v_in": [5.0, -8.66], "v_out": [1.0, 2.0],
            "omega_in": 0.0, "omega_out": 1.0, "exit_time": 0.002, "exit_elevation_deg": angle,
            "mirror_deg": 10.0}


def test_restitution_tables_count_burials_and_never_average_them(tmp_path):
    dirs = [_fake_run(tmp_path, 10, 30, 1, _rebound(0.2, 0.5, 0.1, 40.0)),
            _fake_run(tmp_path, 10, 30, 2, _rebound(0.4, 0.7, 0.3, 60.0)),
            _fake_run(tmp_path, 10, 30, 3, {"class": "burial"}),
            _fake_run(tmp_path, 10, 30, 4, {"class": "deflection", "v_out": [-3.0, 1.0]}),
            _fake_run(tmp_path, 20, 0, 1, _rebound(0.1, None, 0.05, 70.0))]
    table, q = restitution(dirs, tmp_path / "out")
    assert len(table) == 5 and list(table["realisation"][:4]) == [1, 2, 3, 4]
    assert table.loc[3, "vx_out"] == -3.0 and math.isnan(table.loc[3, "e_n"])
    assert list(table["deposit"][:2]) == ["d1", "d2"] and list(table["seed_prime"][:2]) == [15485864, 15485865]
    assert table.loc[1, "x_offset_rm"] == 2.0 and table.loc[0, "run"] == "fam/sweep/speed=10/angle_deg=30/r=001"
    row = q[(q["speed"] == 10) & (q["angle_deg"] == 30)].iloc[0]
    assert (row["n"], row["n_rebound"], row["n_deflection"], row["n_burial"]) == (4, 2, 1, 1)
    assert row["share_burial"] == pytest.approx(0.25)
    assert sum(row[f"share_{k}"] for k in OUTCOMES) == pytest.approx(1.0)
    # the two rebounds only: mean 0.3, std 0.1414, ci95 = t(1) std / sqrt 2 = 12.706 x 0.1
    assert row["e_n_n"] == 2 and row["e_n_mean"] == pytest.approx(0.3)
    assert row["e_n_std"] == pytest.approx(math.sqrt(0.02))
    assert row["e_n_ci95"] == pytest.approx(12.7062 * 0.1, rel=1e-4)
    assert row["e_n_q25"] == pytest.approx(0.25) and row["e_n_q50"] == pytest.approx(0.3)
    normal = q[q["angle_deg"] == 0].iloc[0]
    assert normal["e_t_n"] == 0 and math.isnan(normal["e_t_mean"])
    # files and units
    units = json.loads((tmp_path / "out" / "restitution.units.json").read_text())
    assert units["speed"] == "m/s" and units["rebound_angle_deg"] == "deg" and units["e_n"] == "-"
    qunits = json.loads((tmp_path / "out" / "restitution_quantiles.units.json").read_text())
    assert qunits["rebound_angle_deg_q95"] == "deg" and qunits["e_n_n"] == "-" and qunits["angle_deg"] == "deg"
    assert set(qunits) == set(pd.read_csv(tmp_path / "out" / "restitution_quantiles.csv").columns)
    written = make_restitution_figures(tmp_path / "out", tmp_path / "fig")
    assert {p.stem for p in written} == set(RESTITUTION_FIGURES)


def test_quantile_table_groups_by_spin_too():
    t = pd.DataFrame({"speed": [5.0, 5.0], "angle_deg": [0.0, 0.0], "spin": [0.0, 10.0],
                      "outcome": ["rebound", "rebound"], "e_n": [0.1, 0.2], "e_t": [np.nan, np.nan],
                      "e_E": [0.01, 0.04], "e_E_trans": [0.01, 0.04], "rebound_angle_deg": [80.0, 70.0]})
    q = quantile_table(t)
    assert list(q["spin"]) == [0.0, 10.0] and list(q["e_n_mean"]) == pytest.approx([0.1, 0.2])

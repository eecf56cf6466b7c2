"""A tiny restitution family through Snakemake (rule restitution): 2 speeds x 2 angles x 2
realisations of the projectile-only scene on one deposit of the demo sample, in a temporary
copy of the workflow. About a minute."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from conftest import copy_workflow, snakemake
from postproc.restitution_plots import RESTITUTION_FIGURES

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

SCENE = """\
base: projectile
description: "tiny restitution family (test)"
numerics:
  t_end: 0.1
  end_on_rebound: false
  dump_every: 10
ensemble:
  realisations: 2
  vary: impact_point
  x_span_rm: 4.0
"""
CONFIG = """\
scenes: [tiny-family]
sweeps:
  tiny-family:
    impact.speed: [10, 20]
    impact.angle_deg: [0, 45]
"""


def test_tiny_restitution_family(tmp_path) -> None:
    wf = copy_workflow(tmp_path / "wf")
    (wf / "workflows" / "scenes" / "tiny-family.yaml").write_text(SCENE)
    config = tmp_path / "family.yaml"
    config.write_text(CONFIG)
    proc = snakemake(wf, "--cores", "2", "--configfile", str(config), timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    sweep = wf / "results" / "tiny-family" / "sweep"
    table = pd.read_csv(sweep / "restitution.csv")
    assert len(table) == 8
    assert sorted(set(zip(table["speed"], table["angle_deg"]))) == [(10, 0), (10, 45), (20, 0), (20, 45)]
    assert set(table["realisation"]) == {1, 2} and set(table["deposit"].dropna()) and table["deposit"].nunique() == 1
    # van der Corput impact points: 4 Rm x (1/2 - 1/2) and 4 Rm x (1/4 - 1/2)
    assert sorted(set(table["x_offset_rm"])) == [-1.0, 0.0]
    assert table["seed_prime"].notna().all()
    assert set(table["outcome"]) <= {"rebound", "deflection", "burial"}
    # the incidence as launched, to the flight's gravity (3 mm of gap)
    assert np.allclose(table["incidence_deg"], table["angle_deg"], atol=0.1)
    reb = table[table["outcome"] == "rebound"]
    assert len(reb), "no rebound in the family: nothing to check the coefficients on"
    assert np.allclose(reb["e_n"], -reb["vy_out"] / reb["vy_in"], rtol=1e-9)
    oblique = reb[reb["angle_deg"] == 45]
    assert np.allclose(oblique["e_t"], oblique["vx_out"] / oblique["vx_in"], rtol=1e-9)
    assert reb.loc[reb["angle_deg"] == 0, "e_t"].isna().all()
    # friction is the only dissipation and the bed starts at rest: the projectile cannot gain energy
    assert ((reb["e_E"] > 0) & (reb["e_E"] <= 1.0 + 1e-6)).all()
    assert (table.loc[table["outcome"] != "rebound", "e_n"].isna()).all()
    q = pd.read_csv(sweep / "restitution_quantiles.csv")
    assert len(q) == 4 and (q["n"] == 2).all()
    assert ((q["n_rebound"] + q["n_deflection"] + q["n_burial"]) == q["n"]).all()
    assert (q["e_n_n"] == q["n_rebound"]).all()
    units = json.loads((sweep / "restitution.units.json").read_text())
    assert units["e_n"] == "-" and units["speed"] == "m/s" and units["penetration"] == "m"
    for name in RESTITUTION_FIGURES:
        assert (sweep / "restitution_figures" / f"{name}.png").stat().st_size > 1000, name
    # a restitution family has no per-condition ensemble folder (its band figures would be empty)
    assert not list(sweep.glob("**/ensemble"))
    # every run's deck got its condition
    info = json.loads((sweep / "speed=20" / "angle_deg=45" / "r=002" / "impact" / "run.json").read_text())
    assert info["params"]["V"] == 20 and info["params"]["ANGLE"] == 45 and info["params"]["X_OFFSET_RM"] == -1

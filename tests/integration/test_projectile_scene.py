"""A projectile-only scene writes no dumps and gives the same rebound as the full scene."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import run_deck
from postproc.io.runinfo import write_run_json
from postproc.pipeline import analyse
from postproc.scene import impact_vars, load_scene, table_analyses

SCENE_DIR = Path(__file__).resolve().parents[2] / "workflows" / "scenes"

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]


def _run_scene(name: str, deposit: Path, out: Path, **overrides) -> dict:
    scene = load_scene(SCENE_DIR / f"{name}.yaml")
    variables = {**impact_vars(scene), **overrides}
    run_deck("decks/impact.lig", out, DEPOSIT=deposit / "deposit.restart", **variables)
    write_run_json(out)
    analyse(out, out / "tables", table_analyses(scene))
    return json.loads((out / "tables" / "summary.json").read_text())


def test_projectile_only_scene_matches_the_full_scene(small_deposit: Path, tmp_path: Path) -> None:
    # the test deposit is the demo sample (same size and seed); 0.05 s covers the rebound
    full = _run_scene("demo", small_deposit, tmp_path / "full", T_END=0.05)
    only = _run_scene("projectile", small_deposit, tmp_path / "only")
    assert not (tmp_path / "only" / "particles.dump").exists()
    assert not (tmp_path / "only" / "contacts.dump").exists()
    params = json.loads((tmp_path / "only" / "run.json").read_text())["params"]
    assert params["end_reason"] == "rebound" and params["last_step"] < params["n_steps"]
    assert not (tmp_path / "only" / "tables" / "crowns.parquet").exists()
    f, o = full["projectile"], only["projectile"]
    # same trajectory: projectile.txt prints 15 digits, the particle dump 9
    assert o["rebound_time"] == f["rebound_time"]
    for key in ("restitution_normal", "restitution_energy", "penetration"):
        assert o[key] == pytest.approx(f[key], rel=1e-8), key
    assert o["v_out"] == pytest.approx(f["v_out"], rel=1e-8)
    assert o["v_in"] == f["v_in"] == [0.0, -20.0]

"""Units that travel: Parquet field metadata and DataFrame.attrs read by plain pandas, units in
summary.json and in the collected sweep CSV (a sidecar), Hive sweep folders, `postproc collect
RUN_DIR...` by hand."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from conftest import REPO
from postproc.collect import partitions, read_run
from postproc.geometry import ImpactPoint
from postproc.scene import expand_runs
from postproc.summary import UNITS, summarise
from postproc.tables import column_docs, read_table, sample_table, units, write_json, write_parquet

SCENE_DIR = REPO / "workflows" / "scenes"


def _sample(tmp_path: Path) -> Path:
    df = sample_table(np.array([0, 10]), 1e-5, {"ek_material": np.array([1.5, 2.5]),
                                                "n_particles": np.array([7.0, 7.0])})
    path = tmp_path / "sample.parquet"
    write_parquet(df, path, "sample", extra_metadata={"run": "hand-made"})
    return path


def test_plain_pandas_reads_units_and_meanings_in_attrs(tmp_path):
    path = _sample(tmp_path)
    df = pd.read_parquet(path)
    assert df.attrs["table"] == "sample"
    assert df.attrs["units"] == {"step": "-", "time": "s", "ek_material": "J", "n_particles": "-"}
    assert df.attrs["meanings"]["ek_material"] == column_docs("sample")["ek_material"].meaning
    assert df.attrs["run"] == {"run": "hand-made"}
    assert df["ek_material"].tolist() == [1.5, 2.5]
    back = read_table(path)
    assert back.attrs == df.attrs and units(back)["time"] == "s"


def test_each_parquet_field_carries_its_unit_and_meaning(tmp_path):
    schema = pq.read_schema(_sample(tmp_path))
    field = schema.field("ek_material")
    assert field.metadata[b"unit"] == b"J"
    assert field.metadata[b"meaning"].decode() == column_docs("sample")["ek_material"].meaning
    assert schema.field("time").metadata == {b"unit": b"s", b"meaning": b"step * dt"}


def test_summary_json_has_a_units_map_beside_its_values(tmp_path):
    rows = [{"step": s, "time": s * 0.01, "crown": k, "r_inner": 1.8 * k, "r_outer": 1.8 * (k + 1),
             "ek": float(10 - s) * (k + 1), "n_particles": 3} for s in range(3) for k in range(2)]
    out = summarise(pd.DataFrame(rows), None, None, {}, ImpactPoint(0.0, 0.0, 1, "contact"), 1)
    assert out["units"]["crowns[].ke_peak"] == "J" and out["units"]["front.speed"] == "m/s"
    assert out["units"]["impact.x"] == "m"
    assert not any(k.startswith(("projectile.", "energy.")) for k in out["units"])
    assert set(out["units"]) <= set(UNITS)
    write_json(out, tmp_path / "summary.json")
    assert json.loads((tmp_path / "summary.json").read_text())["units"] == out["units"]


def test_sweep_runs_are_hive_partitions_one_folder_per_key():
    config = {"scenes": ["demo"], "sweeps": {"demo": {"impact.speed": [10, 20], "impact.angle_deg": [0]}}}
    runs = expand_runs(config, "test config", SCENE_DIR)
    assert [r.run_id for r in runs] == ["demo/sweep/speed=10/angle_deg=0", "demo/sweep/speed=20/angle_deg=0"]
    assert partitions(runs[0].run_id) == {"speed": 10, "angle_deg": 0}


def _fake_run(root: Path, run_id: str, v: float) -> Path:
    impact = root / "results" / run_id / "impact"
    impact.mkdir(parents=True)
    (impact / "run.json").write_text(json.dumps({"phase": "impact", "scene_name": run_id}))
    tables = impact.parent / "tables"
    tables.mkdir()
    outcome = {"class": "rebound", "rebound_time": 0.02, "restitution_normal": 0.3 * v / 10,
               "restitution_energy": 0.1}
    summary = {"projectile": {"penetration": 0.05, "outcome": outcome},
               "front": {"speed": 1000.0}, "crowns": [{"crown": 0, "ke_peak_time": 0.003, "ke_peak": 5.0}]}
    (tables / "summary.json").write_text(json.dumps(summary))
    return impact


def test_collect_by_hand_reads_run_json_and_summary(tmp_path):
    dirs = [_fake_run(tmp_path, f"demo/sweep/speed={v}/angle_deg=0", v) for v in (10, 20)]
    assert read_run(dirs[0].parent)[0] == "demo/sweep/speed=10/angle_deg=0"  # results/<run> works too
    out = tmp_path / "sweep" / "summary.csv"
    proc = subprocess.run([sys.executable, "-m", "postproc", "collect", *map(str, dirs), "--out", str(out)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(out)
    assert table["speed"].tolist() == [10, 20] and table["angle_deg"].tolist() == [0, 0]
    assert table["restitution_normal"].tolist() == pytest.approx([0.3, 0.6])
    units_ = json.loads((tmp_path / "sweep" / "summary.units.json").read_text())
    assert units_["speed"] == "m/s" and units_["angle_deg"] == "deg"
    assert units_["front_speed"] == "m/s" and units_["ke_peak_crown0"] == "J"
    assert set(units_) == set(table.columns)


def test_collect_of_a_folder_without_run_json_is_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "postproc", "collect", str(tmp_path), "--out",
                           str(tmp_path / "x.csv")], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0 and "no run.json" in proc.stderr and "Traceback" not in proc.stderr


def test_render_ranges_and_ticks_are_round():
    from postproc.render import nice_ceil, round_axis

    assert [nice_ceil(v) for v in (3.5, 1.93e6, 0.011, 5.0, 7.2)] == [5.0, 2e6, 0.02, 5.0, 10.0]
    lo, hi, n = round_axis(-0.3, 12.3)
    assert (lo, hi, n) == (0.0, 12.0, 7)  # 0, 2, ..., 12 inside the picture's extent
    lo, hi, n = round_axis(-0.3, 7.1)
    assert lo >= -0.3 and hi <= 7.1 and n >= 3
    step = (hi - lo) / (n - 1)
    assert step == nice_ceil(step)

"""postproc/tables.py: column docs in the Parquet metadata, undocumented columns refused, int
columns, atomic writes."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from postproc.tables import (
    column_docs,
    crowns_table,
    projectile_table,
    read_table,
    sample_table,
    write_json,
    write_parquet,
)


def test_column_docs_are_stored_in_the_parquet_metadata(tmp_path):
    steps = np.array([0, 10])
    df = sample_table(steps, 1e-5, {"ek_material": np.array([1.5, 2.5]),
                                    "n_particles": np.array([7.0, 7.0])})
    path = tmp_path / "sample.parquet"
    write_parquet(df, path, "sample", extra_metadata={"run": "hand-made"})
    meta = pq.read_schema(path).metadata
    assert meta[b"postproc.table"] == b"sample"
    docs = json.loads(meta[b"postproc.columns"])
    assert list(docs) == sorted(["step", "time", "ek_material", "n_particles"])
    assert docs["ek_material"] == {"unit": "J", "meaning": column_docs("sample")["ek_material"].meaning}
    assert docs["time"] == {"unit": "s", "meaning": "step * dt"}
    assert json.loads(meta[b"postproc.run"]) == {"run": "hand-made"}
    assert b"pandas" not in meta
    back = read_table(path)
    # time = step * dt: 0 and 10 x 1e-5 = 1e-4 s
    assert back["time"].tolist() == [0.0, 1e-4]
    assert back["ek_material"].tolist() == [1.5, 2.5]
    assert [f.name for f in tmp_path.iterdir()] == ["sample.parquet"]  # no temporary file left


def test_undocumented_column_is_an_error():
    with pytest.raises(ValueError, match=r"table sample: undocumented columns \['colour'\]"):
        sample_table(np.array([0]), 1.0, {"colour": np.array([1.0])})
    with pytest.raises(ValueError, match=r"table projectile: undocumented columns \['z'\]"):
        projectile_table(pd.DataFrame({"step": [0], "z": [0.0]}))


def test_int_columns_and_documented_order():
    # float counts without NaN become int64; with NaN they stay float; other columns stay float
    df = sample_table(np.array([0, 5]), 0.5, {"n_contacts": np.array([3.0, 4.0]),
                                              "n_strong": np.array([1.0, np.nan]),
                                              "ek_material": np.array([1.0, 2.0])})
    assert df["n_contacts"].dtype == np.int64 and df["n_contacts"].tolist() == [3, 4]
    assert df["n_strong"].dtype == np.float64
    assert df["ek_material"].dtype == np.float64
    assert df["time"].tolist() == [0.0, 2.5]  # 5 x 0.5
    # columns follow the declarations, not the input order
    order = [c for c in column_docs("sample") if c in df.columns]
    assert list(df.columns) == order
    ints = {name for name, c in column_docs("sample").items() if c.dtype == "int64"}
    assert {"step", "n_contacts", "n_strong", "openings_cum"} <= ints


def test_crowns_table_is_one_row_per_step_and_crown():
    # 2 frames x 3 crowns of w = 1 m: rows (step, crown) = (0,0) (0,1) (0,2) (10,0) (10,1) (10,2)
    ek = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    df = crowns_table(np.array([0, 10]), 0.1, np.array([0.0, 1.0, 2.0]), np.array([1.0, 2.0, 3.0]),
                      {"ek": ek, "n_particles": np.array([[1.0, 2.0, 0.0], [1.0, 1.0, 1.0]])})
    assert df["step"].tolist() == [0, 0, 0, 10, 10, 10]
    assert df["crown"].tolist() == [0, 1, 2, 0, 1, 2] and df["crown"].dtype == np.int64
    assert df["time"].tolist() == [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
    assert df["r_outer"].tolist() == [1.0, 2.0, 3.0] * 2
    assert df["ek"].tolist() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert df["n_particles"].dtype == np.int64


def test_write_json_sorted_and_nan_as_null(tmp_path):
    path = tmp_path / "summary.json"
    write_json({"b": np.float64("nan"), "a": [np.int64(3), 1.5, float("inf")]}, path)
    assert path.read_text() == '{\n  "a": [\n    3,\n    1.5,\n    null\n  ],\n  "b": null\n}\n'

"""Figures a reader can read (issue 12, item 7): one colour per curve, the run named, the
projectile's outcome in the energy figure. Hand-made tables, no LIGGGHTS."""

from __future__ import annotations

import json

import matplotlib
import numpy as np

matplotlib.use("Agg")

from postproc import tables  # noqa: E402
from postproc.plotting import Tables, _budget, _crown_lines, distinct_colours  # noqa: E402


def _tables(tmp_path, n_crowns=12):
    steps = np.arange(0, 500, 100)
    w = 1.8
    r_in = np.arange(n_crowns) * w
    ek = np.outer(np.arange(1, steps.size + 1), np.arange(1, n_crowns + 1)).astype(float)
    crowns = tables.crowns_table(steps, 1e-4, r_in, r_in + w,
                                 {"ek": ek, "n_particles": np.full((steps.size, n_crowns), 3.0)})
    meta = {"crown_width": w, "crown_width_rm": 6.0, "scene_name": "handmade"}
    tables.write_parquet(crowns, tmp_path / "crowns.parquet", "crowns", meta)
    zero = np.zeros(steps.size)
    sample = tables.sample_table(steps, 1e-4, {k: zero for k in (
        "ek_projectile", "ek_material", "es", "w_friction", "ep_gravity", "e_input", "e_spring_source")})
    tables.write_parquet(sample, tmp_path / "sample.parquet", "sample", meta)
    (tmp_path / "summary.json").write_text(json.dumps({"projectile": {"outcome": {
        "class": "rebound", "rebound_time": 0.0638, "restitution_normal": 0.0373}}}))
    return Tables(tmp_path)


def test_every_curve_has_its_own_colour_and_the_run_is_named(tmp_path):
    t = _tables(tmp_path)
    fig = _crown_lines(t, "fig2b", "E_k", "J", t.crowns_h(), [("ek", "E_k")], t.t_end)
    colours = [tuple(line.get_color()) for line in fig.axes[0].lines]
    assert len(colours) == 12 and len(set(colours)) == 12  # the default cycle repeats after 10
    assert any(text.get_text() == "run: handmade" for text in fig.texts)
    assert len(set(map(tuple, distinct_colours(25)))) == 25


def test_the_energy_figure_says_how_the_projectile_left(tmp_path):
    fig = _budget(_tables(tmp_path))
    title = fig.axes[0].get_title()
    assert "rebound at 63.8 ms, normal restitution 0.037" in title


def test_tables_of_two_passes_are_refused(tmp_path):
    import pytest

    _tables(tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    summary["run"] = {"generation": "b" * 32}  # the summary of a later pass
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    meta = {"crown_width": 1.8, "crown_width_rm": 6.0, "generation": "b" * 32}
    crowns = tables.read_table(tmp_path / "crowns.parquet")
    tables.write_parquet(crowns, tmp_path / "crowns.parquet", "crowns", meta)
    # sample.parquet is still the earlier pass's (no or another generation)
    with pytest.raises(ValueError, match=r"sample.parquet: written by another pass"):
        Tables(tmp_path)
    sample = tables.read_table(tmp_path / "sample.parquet")
    tables.write_parquet(sample, tmp_path / "sample.parquet", "sample", meta)
    assert Tables(tmp_path).summary["run"]["generation"] == "b" * 32  # all of one pass: accepted

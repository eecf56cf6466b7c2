"""postproc on real small impacts (conftest ``impacts_12x8``): KE against LIGGGHTS, crown sums and
the budget, closure, reproducibility, the CLI, both dump parsers, the benchmark's synthetic dumps."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from conftest import REPO
from handmade import assert_parsers_agree
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
from postproc.io.dump import fast_parser_available
from postproc.pipeline import analyse
from postproc.settings import configure

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]


def test_kinetic_energy_matches_liggghts(impacts_12x8, tmp_path):
    analyse(impacts_12x8["friction"], tmp_path)
    s = pd.read_parquet(tmp_path / "sample.parquet")
    both = s.dropna(subset=["ke_liggghts"])
    assert len(both) >= 70  # 0.03 s / (20 dt) frames, all but step 0
    assert np.isnan(s.loc[s["step"] == 0, "ke_liggghts"]).all()
    # m, r, v, omega carry 9 significant digits (rounding <= 5e-9 relative each):
    # 1/2 m v^2 <= 1.5e-8, 1/5 m r^2 w^2 <= 2.5e-8 relative; a sum of positive terms keeps
    # the largest bound; projectile.txt has 15 digits
    ek = both["ek_material"] + both["ek_projectile"]
    np.testing.assert_allclose(ek, both["ke_liggghts"], rtol=2.5e-8, atol=0)


def test_crowns_sum_to_sample_and_budget(impacts_12x8, tmp_path):
    # the distance-only crowns (analysis.crowns = distance) hold every grain; the default bed
    # crowns leave the ejected grains out (test_bed_crowns_and_ejecta_sum_to_sample)
    configure({"crowns": "distance"})
    try:
        analyse(impacts_12x8["friction"], tmp_path)
    finally:
        configure(None)
    c = pd.read_parquet(tmp_path / "crowns.parquet")
    s = pd.read_parquet(tmp_path / "sample.parquet").set_index("step")
    g = c.groupby("step").sum()
    n_grains = json.loads((impacts_12x8["friction"] / "run.json").read_text())["params"]["n_grains"]
    assert (g["n_particles"] == n_grains).all()  # every grain in exactly one crown
    np.testing.assert_allclose(g["ek"], s["ek_material"], rtol=1e-12)
    np.testing.assert_array_equal(g["n_contacts"], s["n_contacts"])
    np.testing.assert_array_equal(g["openings_cum"], s["openings_cum"])
    np.testing.assert_allclose(g["es"] + g["es_projectile"], s["es"], rtol=1e-12)
    assert s["e_input"].iloc[0] > s["e_projectile_release"].iloc[0] > 5.9e4  # 1/2 m 20^2
    assert s["w_friction"].iloc[-1] > 0.05 * s["e_input"].iloc[0]  # friction dissipates
    assert (s["openings_cum"].diff().dropna() >= 0).all()


def test_bed_crowns_and_ejecta_sum_to_sample(impacts_12x8, tmp_path):
    analyse(impacts_12x8["friction"], tmp_path)  # default: analysis.crowns = bed
    c = pd.read_parquet(tmp_path / "crowns.parquet")
    s = pd.read_parquet(tmp_path / "sample.parquet").set_index("step")
    g = c.groupby("step").sum()
    n_grains = json.loads((impacts_12x8["friction"] / "run.json").read_text())["params"]["n_grains"]
    # every grain is in exactly one crown or ejected; the crowns' KE plus the ejecta's is the
    # grains' KE; contacts (never on an ejected grain) are all in crowns
    np.testing.assert_array_equal(g["n_particles"] + s["n_ejecta"], n_grains)
    np.testing.assert_allclose(g["ek"] + s["ek_ejecta"], s["ek_material"], rtol=1e-12)
    np.testing.assert_array_equal(g["n_contacts"], s["n_contacts"])
    np.testing.assert_allclose(g["es_all"], s["es"], rtol=1e-12)  # es_all: every contact
    assert s["n_ejecta"].max() > 0  # the test bed does eject grains


def test_frictionless_closure(impacts_12x8, tmp_path):
    analyse(impacts_12x8["frictionless"], tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    # no dissipation: e_total is conserved to the integration error of dt = 0.1 t_Rayleigh
    # (Hertz contacts resolved by ~tens of steps: (1/30)^2 ~ 1e-3) plus the 6-digit
    # contact-force rounding in es (1e-5); the demo run measures 1.4e-4
    assert summary["energy"]["closure_error"] < 1e-3
    assert summary["energy"]["ke_check"] < 2.5e-8


def test_two_runs_give_identical_tables(impacts_12x8, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    analyse(impacts_12x8["friction"], a)
    analyse(impacts_12x8["friction"], b)
    for name in ("crowns.parquet", "sample.parquet", "projectile.parquet"):
        pd.testing.assert_frame_equal(pd.read_parquet(a / name), pd.read_parquet(b / name))
        assert (a / name).read_bytes() == (b / name).read_bytes()
    assert (a / "summary.json").read_text() == (b / "summary.json").read_text()


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "postproc", *map(str, args)], cwd=REPO,
                          capture_output=True, text=True, timeout=120)


def test_cli_analyse_and_figures(impacts_12x8, tmp_path):
    res = _cli("analyse", impacts_12x8["friction"], "--out", tmp_path / "t", "-q")
    assert res.returncode == 0, res.stderr
    res = _cli("figures", tmp_path / "t", "--out", tmp_path / "f")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "f" / "fig2a.png").stat().st_size > 1000
    assert (tmp_path / "f" / "energy_budget.pdf").is_file()
    # a 12 x 8 Rm sample has crowns h = 0 and 6 Rm only: the h = 12 Rm figures are skipped
    assert not (tmp_path / "f" / "fig5a.png").exists()
    assert "no crown at h = 12 Rm" in res.stderr


def test_cli_missing_run_json_is_one_line_error(impacts_12x8, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(impacts_12x8["friction"], run)
    (run / "run.json").unlink()
    res = _cli("analyse", run, "--out", tmp_path / "t")
    assert res.returncode == 2
    assert "run.json is missing" in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_cli_truncated_dump(impacts_12x8, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(impacts_12x8["friction"], run)
    dump = run / "particles.dump"
    data = dump.read_bytes()
    dump.write_bytes(data[: len(data) - 200])
    res = _cli("analyse", run, "--out", tmp_path / "t")
    assert res.returncode == 2 and "truncated dump" in res.stderr
    assert "last complete step" in res.stderr and "Traceback" not in res.stderr
    res = _cli("analyse", run, "--out", tmp_path / "t", "--allow-truncated", "-q")
    assert res.returncode == 0, res.stderr
    full = int(json.loads((run / "run.json").read_text())["params"]["n_steps"]) // 20 + 1
    assert len(pd.read_parquet(tmp_path / "t" / "sample.parquet")) == full - 1


def test_projectile_only_run(impacts_12x8, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(impacts_12x8["friction"], run)
    (run / "particles.dump").unlink()
    (run / "contacts.dump").unlink()
    analyse(run, tmp_path / "t")
    p = pd.read_parquet(tmp_path / "t" / "projectile.parquet")
    log = np.loadtxt(run / "projectile.txt")
    # fix print starts at DUMP_EVERY: the release row (step 0) comes from the deck's record
    assert len(p) == len(log) + 1
    params = json.loads((run / "run.json").read_text())["params"]
    assert p["step"].iloc[0] == 0 and p["vy"].iloc[0] == params["p_vy0"] == -20.0
    assert p["y"].iloc[0] == params["p_y0"]
    p = p.iloc[1:].reset_index(drop=True)
    np.testing.assert_array_equal(p["vy"], log[:, 4])
    assert (p["n_contacts"] == -1).all()  # unknown without the contact dump
    dt = json.loads((run / "run.json").read_text())["dt"]
    np.testing.assert_array_equal(p["time"], log[:, 0] * dt)
    # fy there is the contact force: projectile.txt's total force minus gravity
    m = 2650 * 4 / 3 * np.pi * 0.3 ** 3
    np.testing.assert_allclose(p["fy"], log[:, 7] + m * 9.81, rtol=1e-12, atol=1e-9 * m * 9.81)


# ------------------------------------------------------------------ both dump parsers, real runs
needs_fast = pytest.mark.skipif(not fast_parser_available(),
                                reason="compiled parser not built (pip install -e .)")


def _tables(run, out, parser, monkeypatch):
    from postproc.pipeline import analyse

    monkeypatch.setenv("POSTPROC_PARSER", parser)
    written = analyse(run, out)
    return {k: pd.read_parquet(v) for k, v in written.items() if v.suffix == ".parquet"}, \
        json.loads(written["summary"].read_text())


@needs_fast
@pytest.mark.liggghts
def test_real_run_tables_identical(impacts_12x8, tmp_path, monkeypatch):
    """Every table of real impacts is the same with both parsers (dumps and projectile log)."""
    for name, run in impacts_12x8.items():
        assert_parsers_agree(run / "particles.dump", PARTICLE_COLUMNS)
        assert_parsers_agree(run / "contacts.dump", CONTACT_COLUMNS)
        fast, sfast = _tables(run, tmp_path / f"{name}_fast", "fast", monkeypatch)
        slow, sslow = _tables(run, tmp_path / f"{name}_pandas", "pandas", monkeypatch)
        assert fast.keys() == slow.keys() and {"crowns", "sample", "projectile"} <= fast.keys()
        for key in fast:
            pd.testing.assert_frame_equal(fast[key], slow[key], check_exact=True)
        sfast.pop("run", None), sslow.pop("run", None)
        assert json.dumps(sfast, sort_keys=True) == json.dumps(sslow, sort_keys=True)


@pytest.mark.liggghts
def test_synthetic_bench_dump_is_analysable(impacts_12x8, tmp_path):
    """The benchmark's synthetic generator writes dumps the pipeline reads (tiny size)."""
    from postproc.pipeline import analyse

    sys.path.insert(0, str(REPO))  # the benchmarks are a development tool of the repository
    from benchmarks.synthetic import write_synthetic

    gen = write_synthetic(impacts_12x8["friction"], tmp_path / "syn", tiles=3, target_bytes=2e5,
                          n_source=4)
    assert gen["frames"] >= 2
    written = analyse(tmp_path / "syn", tmp_path / "t")
    sample = pd.read_parquet(written["sample"])
    assert len(sample) == gen["frames"]
    assert (sample["n_particles"] == gen["particles_per_frame"] - 1).all()  # one projectile

"""Real LIGGGHTS runs: Hertz energy of two spheres, KE against LIGGGHTS, closure, CLI."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from handmade import REPO, needs_liggghts, small_impact, two_sphere_run  # noqa: F401
from postproc.frames import iter_frames
from postproc.geometry import Crowns, ImpactPoint
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
from postproc.io.dump import DumpReader
from postproc.material import Material
from postproc.pipeline import analyse
from postproc.state import FrameState
from postproc.walls import Walls

pytestmark = pytest.mark.liggghts

MAT = Material(youngs=1e11, poisson=0.25)


def _two_sphere_energies(folder):
    pr = DumpReader(folder / "particles.dump", PARTICLE_COLUMNS)
    cr = DumpReader(folder / "contacts.dump", CONTACT_COLUMNS)
    crowns = Crowns(ImpactPoint(0.0, 0.0, None, "test"), 1.0, 1)
    total, es, hertz = [], [], []
    for p, c in iter_frames(pr, cr):
        s = FrameState(p, c, crowns, MAT, Walls.none())
        tr, rot = s.ek_parts
        en, et = s.contact_energy
        total.append(tr.sum() + rot.sum() + en.sum() + et.sum())
        if len(s.c):
            es.append(en.sum())
            hertz.append(MAT.hertz_energy(s.geometry["r_star"], s.c.delta).sum())
    return np.asarray(total), np.asarray(es), np.asarray(hertz)


@needs_liggghts
def test_two_sphere_hertz_energy_and_conservation(tmp_path):
    # contact time t_c = 2.0e-5 s for these spheres; dt = 4e-8 s and 2e-8 s resolve it with
    # N = 500 and 1000 steps
    dev = {}
    for dt in (4e-8, 2e-8):
        total, es, hertz = _two_sphere_energies(two_sphere_run(tmp_path / f"dt{dt}", dt))
        assert es.size > 50  # the collision is resolved by many frames
        assert es.max() > 0.5 * total[0]  # half of the KE is stored at maximum overlap
        # (2/5) Fn delta from the dumped force equals (8/15) Y* sqrt(R*) delta^(5/2) from the
        # dumped overlap: dumps carry 16 digits, so only double rounding remains
        np.testing.assert_allclose(es, hertz, rtol=1e-12)
        dev[dt] = np.abs(total - total[0]).max() / total[0]
    # velocity Verlet: energy error O((dt/t_c)^2) with an O(1) constant: 1/N^2 = 4e-6, 1e-6
    assert dev[4e-8] < 4e-6 and dev[2e-8] < 1e-6
    # ... and second order: halving dt divides it by 4 (3.5-4.5 allows the O(dt^4) remainder)
    assert 3.5 < dev[4e-8] / dev[2e-8] < 4.5


def test_kinetic_energy_matches_liggghts(small_impact, tmp_path):
    analyse(small_impact["friction"], tmp_path)
    s = pd.read_parquet(tmp_path / "sample.parquet")
    both = s.dropna(subset=["ke_liggghts"])
    assert len(both) >= 70  # 0.03 s / (20 dt) frames, all but step 0
    assert np.isnan(s.loc[s["step"] == 0, "ke_liggghts"]).all()
    # m, r, v, omega carry 9 significant digits (rounding <= 5e-9 relative each):
    # 1/2 m v^2 <= 1.5e-8, 1/5 m r^2 w^2 <= 2.5e-8 relative; a sum of positive terms keeps
    # the largest bound; projectile.txt has 15 digits
    ek = both["ek_material"] + both["ek_projectile"]
    np.testing.assert_allclose(ek, both["ke_liggghts"], rtol=2.5e-8, atol=0)


def test_crowns_sum_to_sample_and_budget(small_impact, tmp_path):
    analyse(small_impact["friction"], tmp_path)
    c = pd.read_parquet(tmp_path / "crowns.parquet")
    s = pd.read_parquet(tmp_path / "sample.parquet").set_index("step")
    g = c.groupby("step").sum()
    n_grains = json.loads((small_impact["friction"] / "run.json").read_text())["params"]["n_grains"]
    assert (g["n_particles"] == n_grains).all()  # every grain in exactly one crown
    np.testing.assert_allclose(g["ek"], s["ek_material"], rtol=1e-12)
    np.testing.assert_array_equal(g["n_contacts"], s["n_contacts"])
    np.testing.assert_array_equal(g["openings_cum"], s["openings_cum"])
    np.testing.assert_allclose(g["es"] + g["es_projectile"], s["es"], rtol=1e-12)
    assert s["e_input"].iloc[0] > s["e_projectile_release"].iloc[0] > 5.9e4  # 1/2 m 20^2
    assert s["w_friction"].iloc[-1] > 0.05 * s["e_input"].iloc[0]  # friction dissipates
    assert (s["openings_cum"].diff().dropna() >= 0).all()


def test_frictionless_closure(small_impact, tmp_path):
    analyse(small_impact["frictionless"], tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    # no dissipation: e_total is conserved to the integration error of dt = 0.1 t_Rayleigh
    # (Hertz contacts resolved by ~tens of steps: (1/30)^2 ~ 1e-3) plus the 6-digit
    # contact-force rounding in es (1e-5); the demo run measures 1.4e-4
    assert summary["energy"]["closure_error"] < 1e-3
    assert summary["energy"]["ke_check"] < 2.5e-8


def test_two_runs_give_identical_tables(small_impact, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    analyse(small_impact["friction"], a)
    analyse(small_impact["friction"], b)
    for name in ("crowns.parquet", "sample.parquet", "projectile.parquet"):
        pd.testing.assert_frame_equal(pd.read_parquet(a / name), pd.read_parquet(b / name))
        assert (a / name).read_bytes() == (b / name).read_bytes()
    assert (a / "summary.json").read_text() == (b / "summary.json").read_text()


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "postproc", *map(str, args)], cwd=REPO,
                          capture_output=True, text=True, timeout=120)


def test_cli_analyse_and_figures(small_impact, tmp_path):
    res = _cli("analyse", small_impact["friction"], "--out", tmp_path / "t", "-q")
    assert res.returncode == 0, res.stderr
    res = _cli("figures", tmp_path / "t", "--out", tmp_path / "f")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "f" / "fig2a.png").stat().st_size > 1000
    assert (tmp_path / "f" / "energy_budget.pdf").is_file()
    # a 12 x 8 Rm sample has crowns h = 0 and 6 Rm only: the h = 12 Rm figures are skipped
    assert not (tmp_path / "f" / "fig5a.png").exists()
    assert "no crown at h = 12 Rm" in res.stderr


def test_cli_missing_run_json_is_one_line_error(small_impact, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(small_impact["friction"], run)
    (run / "run.json").unlink()
    res = _cli("analyse", run, "--out", tmp_path / "t")
    assert res.returncode == 2
    assert "run.json is missing" in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_cli_truncated_dump(small_impact, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(small_impact["friction"], run)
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


def test_projectile_only_run(small_impact, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(small_impact["friction"], run)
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

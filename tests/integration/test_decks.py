"""Real LIGGGHTS runs of the decks: the sample, the trimming, the projectile, zero damping, the
dump headers of the column contract, the 3D variant on two MPI ranks."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from conftest import first_frame, last_frame, run_deck
from postproc.io import contract
from postproc.io.runinfo import parse_params

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

RM, MASS_RATIO, RHO = 0.3, 10.0, 2650.0
SIZE_RATIO = MASS_RATIO ** (1 / 3)
RMIN = 2 * RM / (1 + SIZE_RATIO)
RMAX = RMIN * SIZE_RATIO


def _columns(path: Path) -> dict[str, np.ndarray]:
    names, values = last_frame(path)
    return {name: values[:, i] for i, name in enumerate(names)}


def test_deposit_radii_span_the_requested_mass_ratio(small_deposit: Path) -> None:
    p = _columns(small_deposit / "deposit.dump")
    r, m = p["radius"], p["mass"]
    assert RMIN == pytest.approx(0.1902, abs=1e-4) and RMAX == pytest.approx(0.4098, abs=1e-4)
    assert r.min() >= RMIN * (1 - 1e-6) and r.max() <= RMAX * (1 + 1e-6)
    # ~250 uniform draws: the extremes lie within a few (rmax - rmin)/N of the bounds
    assert m.max() / m.min() == pytest.approx(MASS_RATIO, rel=0.08)
    assert r.mean() == pytest.approx(RM, rel=0.03)
    # 10 significant digits: rounding of r (x3 in r^3) and of m stays below 4 * 5e-10
    np.testing.assert_allclose(m, 4 / 3 * math.pi * r**3 * RHO, rtol=2e-9)


def test_deposit_is_a_dense_quasi_2d_packing(small_deposit: Path) -> None:
    p = _columns(small_deposit / "deposit.dump")
    assert np.all(p["z"] == 0.0) and np.all(p["vz"] == 0.0)
    # In-plane packing fraction of the bulk, away from the floor and the free surface.
    # Frictionless polydisperse disks settle close to random close packing (~0.82-0.85);
    # a perfect hexagonal crystal would reach pi/(2 sqrt 3) = 0.907, loose packings < 0.80.
    top = np.sort(p["y"] + p["radius"])[-10:].mean()
    lo, hi = 2 * RMAX, top - 3 * RMAX
    length = 40 * RM
    band = (p["y"] > lo) & (p["y"] < hi)
    phi = np.sum(math.pi * p["radius"][band] ** 2) / (length * (hi - lo))
    assert 0.80 < phi < 0.907
    params, _, _ = parse_params(small_deposit / "params.txt")
    assert params["settled"] == "yes"


def test_trimmed_sample_lies_inside_the_walls_at_z0(impact_40x20: Path) -> None:
    params, _, effects = parse_params(impact_40x20 / "params.txt")
    p = _columns(impact_40x20 / "final.dump")
    grains = p["type"] == 1
    r, x, y = p["radius"][grains], p["x"][grains], p["y"][grains]
    # grains may touch a wall: allow the largest elastic overlap, a tiny fraction of a radius
    tol = 1e-3 * RM
    assert np.all(x - r >= params["wall_xlo"] - tol) and np.all(x + r <= params["wall_xhi"] + tol)
    assert np.all(y - r >= params["wall_ylo"] - tol)
    assert params["wall_xhi"] - params["wall_xlo"] == pytest.approx(40 * RM, rel=1e-9)
    for key in ("z", "vz", "omegax", "omegay"):
        assert np.all(p[key] == 0.0), key
    assert any(e.startswith("wall:") for e in effects) and any(e.startswith("gravity") for e in effects)


def test_trim_keeps_no_particle_above_the_depth(impact_40x20: Path) -> None:
    names, values = first_frame(impact_40x20 / "particles.dump")
    p = {n: values[:, i] for i, n in enumerate(names)}
    grains = p["type"] == 1
    assert np.all(p["y"][grains] + p["radius"][grains] <= 20 * RM + 1e-9)


def test_projectile_starts_just_above_the_surface_with_the_requested_velocity(impact_40x20: Path) -> None:
    names, values = first_frame(impact_40x20 / "particles.dump")
    p = {n: values[:, i] for i, n in enumerate(names)}
    proj = np.flatnonzero(p["type"] == 2)
    assert proj.size == 1
    k = proj[0]
    assert p["radius"][k] == pytest.approx(RM, rel=1e-9)
    assert p["vx"][k] == 0.0 and p["vy"][k] == pytest.approx(-20.0, rel=1e-12)
    assert p["omegaz"][k] == 0.0
    grains = p["type"] == 1
    dx, dy = p["x"][grains] - p["x"][k], p["y"][k] - p["y"][grains]
    reach = p["radius"][grains] + p["radius"][k]
    assert np.all(np.hypot(dx, dy) > reach), "the projectile starts overlapping a grain"
    # falling straight down, it first touches the grain whose drop is smallest:
    # GAP_RM = 0.01 Rm, to the 10 printed digits of the positions
    under = np.abs(dx) < reach
    drop = dy[under] - np.sqrt(reach[under] ** 2 - dx[under] ** 2)
    assert drop.min() == pytest.approx(0.01 * RM, abs=1e-8)
    params, _, _ = parse_params(impact_40x20 / "params.txt")
    assert p["x"][k] == pytest.approx(params["x_impact"], abs=1e-9)
    assert p["x"][k] == pytest.approx(0.5 * (params["wall_xlo"] + params["wall_xhi"]), abs=1e-9)


@pytest.mark.parametrize("dt_frac", [0.1])
def test_head_on_collision_rebounds_without_damping(tmp_path: Path, dt_frac: float) -> None:
    run_deck("tests/decks/two_spheres.lig", tmp_path, V=20, DT_FRAC=dt_frac)
    names, values = last_frame(tmp_path / "particles.dump")
    vx = values[:, names.index("vx")]
    # |v_out| / |v_in| = 1 within 1e-4: the impact deck's law has no damping (e = 1 and no
    # tangential damping); a restitution of even 0.99 would fail by a factor of 100.
    assert np.abs(vx) / 10.0 == pytest.approx([1.0, 1.0], abs=1e-4)
    assert vx[0] < 0 < vx[1]


def test_deck_refuses_a_missing_restart_with_liggghts_error_text(tmp_path: Path) -> None:
    proc = run_deck("decks/impact.lig", tmp_path, check=False, DEPOSIT=tmp_path / "nope.restart")
    assert proc.returncode != 0
    assert re.search(r"ERROR( on proc \d+)?: Cannot open restart file .*nope.restart", proc.stdout), proc.stdout[-500:]
    assert not (tmp_path / "particles.dump").exists()


def test_impact_deck_records_its_parameters_first(impact_40x20: Path) -> None:
    text = (impact_40x20 / "params.txt").read_text().splitlines()
    assert text[0] == "PARAM PHASE impact [-]"
    params, units, _ = parse_params(impact_40x20 / "params.txt")
    assert params["V"] == 20 and units["V"] == "m/s"
    assert params["dt"] == pytest.approx(min(0.1 * params["t_rayleigh"], 0.05 * params["t_hertz"]), rel=1e-12)


def test_run_ends_once_the_grains_kinetic_energy_has_decayed(small_deposit: Path, tmp_path: Path) -> None:
    # the grains' KE rises to ~1e4 J at impact and decays by friction; 2000 J is crossed in 0.1 s
    run_deck("decks/impact.lig", tmp_path, DEPOSIT=small_deposit / "deposit.restart", T_END=1.0,
             KE_END=2000, DUMP_EVERY=100, CHECKPOINT=0, DUMP_CONTACTS=0, L_RM=40, D_RM=20)
    params, _, _ = parse_params(tmp_path / "params.txt")
    assert params["end_reason"] == "ke_end"
    assert params["last_step"] < params["n_steps"]
    names, values = last_frame(tmp_path / "final.dump")
    p = {n: values[:, i] for i, n in enumerate(names)}
    grains = p["type"] == 1
    v2 = p["vx"] ** 2 + p["vy"] ** 2
    ke = 0.5 * np.sum(p["mass"][grains] * v2[grains]) + 0.5 * np.sum(
        0.4 * p["mass"][grains] * p["radius"][grains] ** 2 * p["omegaz"][grains] ** 2)
    assert ke < 2000
    # it stopped at an end check, which is also an output step: projectile.txt ends there
    steps = [int(l.split()[0]) for l in (tmp_path / "projectile.txt").read_text().splitlines()
             if l and not l.startswith("#")]
    assert steps[-1] == params["last_step"]


def test_3d_variant_deposits_and_impacts_with_two_mpi_ranks(tmp_path: Path) -> None:
    import shutil

    if shutil.which("mpirun") is None:
        pytest.fail("mpirun is missing: the Debian liggghts package depends on an MPI runtime")
    sample = {"SLAB2D": 0, "L_RM": 16, "D_RM": 8, "W_RM": 8}

    def mpi(deck: str, out: Path, **variables: object):
        return run_deck(deck, out, check=False, ranks=2, **{**sample, **variables})

    dep = mpi("decks/deposit.lig", tmp_path / "dep", T_MAX=1.5, T_MIN=0.5)
    assert dep.returncode == 0, dep.stdout[-2000:]
    assert "2 by 1 by 1 MPI processor grid" in dep.stdout
    imp = mpi("decks/impact.lig", tmp_path / "imp", DEPOSIT=tmp_path / "dep" / "deposit.restart",
              T_END=0.02, DUMP_CONTACTS=0, CHECKPOINT=0)
    assert imp.returncode == 0, imp.stdout[-2000:]
    names, values = last_frame(tmp_path / "imp" / "final.dump")
    p = {n: values[:, i] for i, n in enumerate(names)}
    width = 8 * RM
    # a real 3D sample: grains in several layers across the width (a slab has all z = 0),
    # all inside the front and back walls
    assert np.ptp(p["z"]) > RMAX
    assert np.all(p["z"] - p["radius"] >= -1e-3 * RM) and np.all(p["z"] + p["radius"] <= width + 1e-3 * RM)
    assert (p["type"] == 2).sum() == 1
    params, _, effects = parse_params(tmp_path / "imp" / "params.txt")
    assert params["p_z0"] == pytest.approx(0.5 * width, rel=1e-9)  # launched at mid-width
    assert not any(e.startswith("slab2d") for e in effects)
    assert any("front and back" in e for e in effects)


def test_real_dump_headers_follow_the_contract(impact_40x20: Path) -> None:
    def header(path: Path, item: str) -> list[str]:
        with open(path) as handle:
            for line in handle:
                if line.startswith(item):
                    return line.split()[2:]
        raise AssertionError(f"{path}: no {item} line")

    assert header(impact_40x20 / "particles.dump", "ITEM: ATOMS") == contract.headers(contract.PARTICLE_COLUMNS)
    assert header(impact_40x20 / "contacts.dump", "ITEM: ENTRIES") == contract.headers(contract.CONTACT_COLUMNS)
    first = (impact_40x20 / "projectile.txt").read_text().splitlines()[0]
    assert first.lstrip("# ").split() == contract.headers(contract.PROJECTILE_COLUMNS)

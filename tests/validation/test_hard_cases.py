"""Hard cases stay numerically stable (issue 6): real LIGGGHTS runs with physical bounds.

Every bound is derived in a comment from the numerics (time step, dump digits, model); none
is fitted to pass. Each test records (case, quantity, bound, measured) through the session
fixture ``hard_cases``, written at session end to the file named by the environment variable
``HARD_CASES_JSON`` if set (``make docs`` sets results/hard_cases.json), else into a temporary
folder; ``python scripts/gen_hard_cases_table.py PATH`` turns it into docs/hard_cases.md.

Energy budget with friction: the post-processed total energy Ek + Es exceeds the input by
~1.8 % (H4, H5) because LIGGGHTS's incremental tangential spring Ft = kt(delta) xi is not a
potential: its energy 1/2 kt |xi|^2 grows by dS = 1/2 |xi|^2 dkt when the overlap grows at
fixed xi (d/dt (Ek + Ft^2/(2 kt)) = Et * ddelta/dt / (2 delta) while sticking), without work
of any force. H2 proves this is the cause on a single contact, H4 that the uncorrected
excess does not depend on dt. The post-processor integrates that source between dump frames
(``e_spring_source``, :mod:`postproc.analysis.energies`) and defines w_friction =
e_input + S - e_total; H4 and H5 assert the corrected budget with their original bounds, at
DUMP_EVERY = 1 (S is a between-frame quadrature; H4 records how it degrades with the dump
interval).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from conftest import REPO, run_deck
from postproc.analysis.energies import kinetic_energy_total, strain_energy_total
from postproc.geometry import Crowns, ImpactPoint
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
from postproc.io.dump import DumpReader
from postproc.io.runinfo import parse_params, write_run_json
from postproc.material import Material, kinetic_energy
from postproc.pipeline import analyse
from postproc.run import DumpSource
from postproc.scene import DT_FRACTION_MAX, load_scene
from postproc.state import FrameState
from postproc.walls import Walls

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

G, NU, RHO = 40e9, 0.25, 2650.0
MAT = Material(youngs=2 * G * (1 + NU), poisson=NU)
MU = math.tan(math.radians(30.0))
#: %g in a dump writes 6 significant digits: relative rounding <= 5e-6 per value
DUMP6 = 5e-6
#: the shared small sample: 20 Rm x 12 Rm, about 70 grains deposited, 49 after trimming
SAMPLE = {"L_RM": 20, "D_RM": 12}
#: environment variable naming the JSON file of the records (unset: a temporary folder)
RESULTS_ENV = "HARD_CASES_JSON"


# ------------------------------------------------------------------ records and fixtures
@pytest.fixture(scope="session")
def hard_cases(tmp_path_factory):
    """``record(case, quantity, bound, measured, ok)``; written to $HARD_CASES_JSON (or a tmp file)."""
    records: dict[tuple[str, str], dict] = {}

    def record(case: str, quantity: str, bound: str, measured: float | str, ok: bool | None = None):
        value = measured if isinstance(measured, str) else float(f"{float(measured):.4g}")
        records[(case, quantity)] = {"case": case, "quantity": quantity, "bound": bound,
                                     "measured": value, "ok": None if ok is None else bool(ok)}
        return ok

    yield record
    if not records:
        return
    env = os.environ.get(RESULTS_ENV)
    results_json = Path(env) if env else tmp_path_factory.mktemp("hard_cases") / "hard_cases.json"
    old = []
    if results_json.is_file():  # merge, so that running a subset updates only its rows
        old = [r for r in json.loads(results_json.read_text())
               if (r["case"], r["quantity"]) not in records]
    results_json.parent.mkdir(parents=True, exist_ok=True)
    rows = sorted(old + list(records.values()), key=lambda r: (r["case"], r["quantity"]))
    results_json.write_text(json.dumps(rows, indent=1) + "\n")


def _timed(case, record, deck, out, **variables):
    t0 = time.perf_counter()
    proc = run_deck(deck, out, **variables)
    record(case, f"wall time {Path(deck).stem} [s]", "-", time.perf_counter() - t0)
    return proc


@pytest.fixture(scope="module")
def deposit(tmp_path_factory, hard_cases) -> Path:
    """A settled 20 x 12 Rm deposit (about 5 s)."""
    out = tmp_path_factory.mktemp("hc_deposit")
    _timed("deposit", hard_cases, "decks/deposit.lig", out, T_MAX=8, **SAMPLE)
    return out / "deposit.restart"


def impact(out: Path, deposit: Path, case: str, record, **variables) -> Path:
    """Run decks/impact.lig on ``deposit`` (no checkpoints), write run.json."""
    _timed(case, record, "decks/impact.lig", out, DEPOSIT=deposit, CHECKPOINT=0,
           **{**SAMPLE, **variables})
    write_run_json(out)
    return out


def sample_table(run: Path, tmp: Path) -> pd.DataFrame:
    analyse(run, tmp)
    return pd.read_parquet(tmp / "sample.parquet")


def read_text_dump(path: Path) -> dict[int, dict[str, np.ndarray]]:
    """{step: {column: values}} of a small text dump (any columns; test helper)."""
    lines = path.read_text().splitlines()
    frames, i = {}, 0
    while i < len(lines):
        step, count = int(lines[i + 1]), int(lines[i + 3])
        cols = lines[i + 8].split()[2:]
        data = np.array([r.split() for r in lines[i + 9:i + 9 + count]], dtype=float)
        data = data.reshape(count, len(cols))
        frames[step] = {c: data[:, k] for k, c in enumerate(cols)}
        i += 9 + count
    return frames


def hertz_tc_dmax(m_star: float, r_star: float, v: float) -> tuple[float, float]:
    """Exact Hertz contact time and peak overlap at approach speed v.

    t_c = 2 (2/5) B(2/5, 1/2) (15/16)^(2/5) (m*^2/(R* E*^2 v))^(1/5) = 2.868 (...)^(1/5),
    delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5).
    """
    beta = math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)
    coef = 2 * 0.4 * beta * (15 / 16) ** 0.4
    e = MAT.y_star
    return (coef * (m_star ** 2 / (r_star * e ** 2 * v)) ** 0.2,
            (15 * m_star * v ** 2 / (16 * e * math.sqrt(r_star))) ** 0.4)


# ------------------------------------------------------------------ H1 two-sphere collision
R2, V2 = 0.3, 20.0
M2 = 4 / 3 * math.pi * R2 ** 3 * RHO


def _two_spheres(out: Path, dt_frac: float, offset: float = 0.0) -> dict:
    # DT_HERTZ_FRAC 1 so that DT_FRAC alone sets dt (the Rayleigh bound)
    run_deck("tests/decks/two_spheres.lig", out, R=R2, V=V2, OFFSET=offset, EVERY=1,
             DT_FRAC=dt_frac, DT_HERTZ_FRAC=1)
    params, _, _ = parse_params(out / "params.txt")
    return {"dt": float(params["dt"]), "p": read_text_dump(out / "particles.dump"),
            "c": read_text_dump(out / "contacts.dump")}


def _collision(run: dict) -> dict[str, float]:
    """Contact duration (raw and interpolated), peak overlap and restitution of a head-on run."""
    p, c, dt = run["p"], run["c"], run["dt"]
    touching = [s for s in sorted(c) if len(c[s]["c_contacts[10]"]) and c[s]["c_contacts[10]"].max() > 0]
    k0, k1 = touching[0], touching[-1]

    def gap(s):  # delta from the centres (12 digits) also where the contact dump has no row
        q = p[s]
        return 2 * R2 - math.hypot(q["x"][1] - q["x"][0], q["y"][1] - q["y"][0])

    # linear interpolation of delta = 0 between the last step apart and the first in contact
    # (and symmetrically at the end); delta'' ~ 0 near delta = 0 (force ~ delta^1.5)
    t0 = (k0 - 1) - gap(k0 - 1) / (gap(k0) - gap(k0 - 1))
    t1 = k1 + gap(k1) / (gap(k1) - gap(k1 + 1))
    last = p[max(p)]
    return {"raw_steps": k1 - k0, "duration": (t1 - t0) * dt,
            "dmax": max(c[s]["c_contacts[10]"].max() for s in touching),
            "restitution": float(np.abs(last["vx"]).max() / (V2 / 2)),
            "restitution_min": float(np.abs(last["vx"]).min() / (V2 / 2)), "dt": dt}


def test_h1_two_sphere_collision_matches_hertz_and_converges(tmp_path, hard_cases):
    tc, dmax = hertz_tc_dmax(M2 / 2, R2 / 2, V2)
    t_start = time.perf_counter()
    res = {f: _collision(_two_spheres(tmp_path / f"dt{f}", f)) for f in (0.1, 0.05, 0.025, 0.02)}
    hard_cases("H1", "wall time 4 runs [s]", "-", time.perf_counter() - t_start)
    r = res[0.02]  # dt = 5.3e-6 s: t_c / dt = 165 steps per contact
    # zero damping: |v_out|/|v_in| = 1; a restitution of 0.9999 would already fail
    e_err = max(abs(r["restitution"] - 1), abs(r["restitution_min"] - 1))
    ok = hard_cases("H1", "restitution |v_out|/|v_in| - 1 (DT_FRAC 0.02)", "<= 1e-4", e_err, e_err <= 1e-4)
    assert ok, e_err
    # the step bracket: the contact starts in (k0-1, k0] and ends in [k1, k1+1), so
    # (k1-k0) dt <= t_c <= (k1-k0+2) dt; at 165 steps per contact this resolves 1.2 %
    assert r["raw_steps"] * r["dt"] <= tc * 1.0001 and tc <= (r["raw_steps"] + 2) * r["dt"] * 1.0001
    dur_err = abs(r["duration"] / tc - 1)
    ok = hard_cases("H1", "contact duration / t_c - 1 (interpolated, DT_FRAC 0.02)", "<= 1 %", dur_err,
                    dur_err <= 0.01)
    assert ok, dur_err
    # peak overlap sampled every step: sampling error <= (1/8) a dt^2 = 1.35 (dt/t_c)^2 delta_max
    # = 5e-5; contact dump %g: 5e-6
    d_err = abs(r["dmax"] / dmax - 1)
    ok = hard_cases("H1", "peak overlap / delta_max - 1 (DT_FRAC 0.02)", "<= 1 %", d_err, d_err <= 0.01)
    assert ok, d_err
    # convergence: velocity Verlet is second order, so the duration error must fall strictly,
    # by ~4 per halving of dt; > 3 leaves room for the O(dt^4) remainder
    errs = [abs(res[f]["duration"] / tc - 1) for f in (0.1, 0.05, 0.025)]
    for f, e in zip((0.1, 0.05, 0.025), errs):
        hard_cases("H1", f"contact duration error, DT_FRAC {f}", "strictly decreasing", e)
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    hard_cases("H1", "duration error ratio per halving of dt", "> 3 (2nd order: 4)", min(ratios),
               min(ratios) > 3)
    assert errs[0] > errs[1] > errs[2], errs
    assert min(ratios) > 3, ratios
    e_errs = [abs(res[f]["restitution"] - 1) for f in (0.1, 0.05, 0.025)]
    assert e_errs[0] > e_errs[1] > e_errs[2], e_errs


# ------------------------------------------------------------------ H2 oblique friction
def _oblique(run: dict) -> dict[str, np.ndarray]:
    """Per step: E = Ek + En + Et, Ek + En, Coulomb slack, and S = int Et d(delta)/(2 delta).

    S is the energy the incremental tangential spring creates: with Ft = kt(delta) xi and
    kt ~ sqrt(delta), d/dt (1/2 kt xi^2) = Ft . vt + Et ddelta/(2 delta); the first term is the
    power Ft takes from the spheres, capping xi at mu Fn only removes energy. So E - S is
    non-increasing in exact arithmetic (it is E0 minus the friction dissipation).
    """
    p, c = run["p"], run["c"]
    out = {k: [] for k in ("E", "EkEn", "S", "slack", "ratio")}
    s_acc, q_prev, d_prev = 0.0, 0.0, 0.0
    for step in sorted(p):
        q = p[step]
        tr, rot = kinetic_energy(q["mass"], q["radius"], q["vx"], q["vy"], q["omegaz"])
        ek, en, et, qk, dk = tr.sum() + rot.sum(), 0.0, 0.0, 0.0, 0.0
        cc = c[step]
        if len(cc["c_contacts[10]"]) and cc["c_contacts[10]"][0] > 0:
            a = int(np.flatnonzero(q["id"] == cc["c_contacts[1]"][0])[0])
            b = int(np.flatnonzero(q["id"] == cc["c_contacts[2]"][0])[0])
            f = np.array([cc["c_contacts[4]"][0], cc["c_contacts[5]"][0], cc["c_contacts[6]"][0]])
            n = np.array([q["x"][b] - q["x"][a], q["y"][b] - q["y"][a], 0.0])
            n /= np.linalg.norm(n)
            fn = abs(f @ n)
            ft = float(np.linalg.norm(f - (f @ n) * n))
            dk = cc["c_contacts[10]"][0]
            rs = q["radius"][a] * q["radius"][b] / (q["radius"][a] + q["radius"][b])
            en = 0.4 * fn * dk
            et = float(MAT.tangential_energy(np.array(ft), np.array(rs), np.array(dk)))
            qk = et / dk
            # rounding of Fn and Ft from 6-digit components: |error| <= 5e-6 sum |F_i| each
            out["slack"].append((ft - MU * fn) / (DUMP6 * (1 + MU) * np.abs(f).sum()))
            out["ratio"].append(ft / (MU * fn))
        s_acc += 0.5 * (q_prev + qk) * (dk - d_prev) / 2  # trapezoid in delta of Et/(2 delta)
        q_prev, d_prev = qk, dk
        out["E"].append(ek + en + et)
        out["EkEn"].append(ek + en)
        out["S"].append(s_acc)
    return {k: np.asarray(v) for k, v in out.items()}


@pytest.mark.parametrize("offset", [0.3, 0.45])
def test_h2_oblique_friction_coulomb_and_energy(tmp_path, hard_cases, offset):
    # offset b: sin(incidence) = b / 2R = 0.5 and 0.75 (tan = 0.58 ~ mu: stick then slip; 1.13
    # > mu: mostly sliding)
    case = f"H2 b={offset} m"
    t_start = time.perf_counter()
    fine = _oblique(_two_spheres(tmp_path / "fine", 0.02, offset))
    coarse = _oblique(_two_spheres(tmp_path / "coarse", 0.04, offset))
    hard_cases(case, "wall time 2 runs [s]", "-", time.perf_counter() - t_start)
    # Coulomb: Ft <= mu Fn up to the rounding of 6-digit force components (slack <= 1 in units
    # of 5e-6 (1 + mu) sum |F_i|); LIGGGHTS caps Ft at mu Fn exactly
    hard_cases(case, "max Ft/(mu Fn) (sliding frames reach 1)", "<= 1 + dump rounding", fine["ratio"].max())
    ok = hard_cases(case, "max (Ft - mu Fn) / rounding bound", "<= 1", fine["slack"].max(),
                    fine["slack"].max() <= 1)
    assert ok
    assert (fine["ratio"] > 1 - 1e-4).sum() > 10  # the case does slide
    E, S = fine["E"], fine["S"]
    e0 = E[0]
    # E - S must not increase. Its discrete violations are Verlet error plus the trapezoid
    # quadrature of S, both O((dt/t_c)^2) = 1/N^2 with O(1) constants: allow 10/N^2
    # (N = 165 steps per contact: 3.7e-4 E0, 80x below the effect explained, below)
    tc, _ = hertz_tc_dmax(M2 / 2, R2 / 2, V2 * math.sqrt(1 - (offset / (2 * R2)) ** 2))
    n_steps = tc / _collision_dt(0.02)
    bound = 10 / n_steps ** 2

    def rise(e, s):
        x = e - s
        return float((x - np.minimum.accumulate(x)).max() / e[0])

    r_fine, r_coarse = rise(E, S), rise(coarse["E"], coarse["S"])
    ok = hard_cases(case, "max rise of E - S (E = Ek + Es) / E0", f"<= 10/N^2 = {bound:.2g}", r_fine,
                    r_fine <= bound)
    assert ok, (r_fine, bound)
    # ... and it is discretisation: it falls by > 3 (2nd order: 4) when dt halves
    ratio = r_coarse / r_fine
    ok = hard_cases(case, "rise of E - S, ratio DT_FRAC 0.04 / 0.02", "> 3", ratio, ratio > 3)
    assert ok, ratio
    # the bound this implies: E(t) - E0 <= S(t) + 10/N^2 E0; S is the non-potential term
    excess = float((E - e0).max() / e0)
    ekn = float((fine["EkEn"] - e0).max() / e0)
    hard_cases(case, "max (Ek + Es - E0)/E0", "<= max S/E0 + 10/N^2", excess)
    hard_cases(case, "max S/E0 (energy created by the tangential spring)", "-", float(S.max() / e0))
    hard_cases(case, "max (Ek + En - E0)/E0", "<= max S/E0 + 10/N^2", ekn)
    assert excess <= S.max() / e0 + bound and ekn <= S.max() / e0 + bound


def _collision_dt(dt_frac: float) -> float:
    """dt of two_spheres.lig with R = 0.3 m: DT_FRAC x Rayleigh time."""
    return dt_frac * math.pi * R2 * math.sqrt(RHO / G) / (0.1631 * NU + 0.8766)


# ------------------------------------------------------------------ H3 elastic bed
def test_h3_elastic_bed_conserves_energy(deposit, tmp_path, hard_cases):
    # frictionless, undamped, no gravity: Ek + Es is conserved exactly in continuous time; the
    # deposit's gravity-loaded strain energy released at step 0 is part of e_input.
    # Numerics: dt = 0.1 t_R resolves the fastest contact (two smallest grains at 20 m/s) with
    # t_H / dt = 33 steps; H1 gives an energy error of 1.3e-4 per collision at that resolution
    # and the contact dump's 6 digits add 1e-5 of es: 0.05 % = 4x the single-collision error.
    closure = {}
    for frac, every in ((0.1, 10), (0.05, 20)):
        run = impact(tmp_path / f"r{frac}", deposit, "H3", hard_cases, FRICTION=0, GRAVITY=0,
                     T_END=0.03, DUMP_EVERY=every, DT_FRAC=frac)
        s = sample_table(run, tmp_path / f"t{frac}")
        closure[frac] = float(((s.e_total - s.e_input).abs() / s.e_input).max())
    ok = hard_cases("H3", "max |e_total - e_input|/e_input (DT_FRAC 0.1)", "<= 0.05 %",
                    closure[0.1], closure[0.1] <= 5e-4)
    assert ok, closure
    # integration error, so second order: halving dt divides it by ~4 (> 3 asserted)
    ratio = closure[0.1] / closure[0.05]
    ok = hard_cases("H3", "closure error ratio DT_FRAC 0.1 / 0.05", "> 3", ratio, ratio > 3)
    assert ok, closure


# ------------------------------------------------------------------ H4 paper physics
#: dump intervals of the H4 runs at DT_FRAC 0.1 (the default dt); 1 is the one asserted
H4_EVERY = (1, 5, 20)


@pytest.fixture(scope="module")
def paper_runs(deposit, tmp_path_factory, hard_cases) -> dict[tuple[float, int], pd.DataFrame]:
    """Friction 30 deg, gravity, zero damping (impact.lig defaults): {(DT_FRAC, DUMP_EVERY): table}.

    DT_FRAC 0.1 at DUMP_EVERY 1, 5, 20 and DT_FRAC 0.05 at DUMP_EVERY 2 (the frame times of
    DT_FRAC 0.1 / DUMP_EVERY 1, so only dt changes).
    """
    base = tmp_path_factory.mktemp("hc_paper")
    out = {}
    for frac, every in [(0.1, e) for e in H4_EVERY] + [(0.05, 2)]:
        run = impact(base / f"r{frac}_{every}", deposit, "H4", hard_cases, T_END=0.05,
                     DUMP_EVERY=every, DT_FRAC=frac)
        out[(frac, every)] = sample_table(run, base / f"t{frac}_{every}")
    return out


def _excess(s: pd.DataFrame, corrected: bool = True) -> float:
    """max (e_total - e_input [- e_spring_source]) / e_input."""
    spring = s.e_spring_source if corrected else 0.0
    return float(((s.e_total - s.e_input - spring) / s.e_input).max())


def _w_drop(s: pd.DataFrame) -> float:
    """Largest decrease of w_friction between consecutive frames / e_input (<= 0: none)."""
    return float(-np.diff(s.w_friction).min() / s.e_input.iloc[0])


def test_h4_energy_never_exceeds_input_by_half_percent(paper_runs, hard_cases):
    s = paper_runs[(0.1, 1)]
    # friction only dissipates: e_total <= e_input + S up to the H3 integration error (2e-4)
    # and the quadrature error of S (bounded by the drop test below)
    excess = _excess(s)
    ok = hard_cases("H4", "max (e_total - e_input - S)/e_input (DUMP_EVERY 1)", "<= 0.5 %",
                    excess, excess <= 5e-3)
    # informative: the uncorrected excess is the model's source, S itself
    hard_cases("H4", "max (e_total - e_input)/e_input", "- (uncorrected: includes S)",
               _excess(s, corrected=False))
    hard_cases("H4", "max |S|/e_input (tangential spring source, DUMP_EVERY 1)", "-",
               float((s.e_spring_source.abs() / s.e_input).max()))
    assert ok, excess


def test_h4_friction_work_never_decreases(paper_runs, hard_cases):
    s = paper_runs[(0.1, 1)]
    # w_friction = e_input + S - e_total; between frames it may fall only by the integration
    # and rounding error of e_total, bounded by H3's closure bound 5e-4 e_input, plus the
    # trapezoid error of S over one frame interval, O((DUMP_EVERY dt / t_c)^2): at
    # DUMP_EVERY 1 the fastest contact (t_c = 33 dt) is sampled every step, so that error is
    # below the Verlet error of the same step (DT_FRAC 0.05 at the same frame times, recorded
    # below, shows both fall together)
    drop = _w_drop(s)
    ok = hard_cases("H4", "largest decrease of w_friction between frames / e_input", "<= 0.05 %",
                    drop, drop <= 5e-4)
    hard_cases("H4", "largest decrease of w_friction, DT_FRAC 0.05 (same frames)", "-",
               _w_drop(paper_runs[(0.05, 2)]))
    assert ok, drop


def test_h4_spring_source_vs_dump_interval(paper_runs, hard_cases):
    # S is a quadrature between frames: its error, seen as decreases of w_friction, grows with
    # the dump interval (second order in DUMP_EVERY dt / t_c while the contacts are resolved);
    # the trajectory is the same, so e_total and the uncorrected excess do not change
    drops, smax = {}, {}
    for every in H4_EVERY:
        s = paper_runs[(0.1, every)]
        drops[every] = _w_drop(s)
        smax[every] = float((s.e_spring_source.abs() / s.e_input).max())
        hard_cases("H4", f"DUMP_EVERY {every}: largest decrease of w_friction / e_input", "-",
                   drops[every])
        hard_cases("H4", f"DUMP_EVERY {every}: max |S|/e_input", "-", smax[every])
        hard_cases("H4", f"DUMP_EVERY {every}: max (e_total - e_input - S)/e_input", "-",
                   _excess(s))
    assert drops[1] < drops[5] < drops[20], drops


def test_h4_energy_excess_does_not_depend_on_dt(paper_runs, hard_cases):
    # if the uncorrected excess were integration error it would fall 4x from DT_FRAC 0.1 to
    # 0.05 (H3); a model property stays put. Allowed change: the H3 closure bound 5e-4
    # (absolute, / e_input). The same holds for S, the model's source that explains it.
    a, b = paper_runs[(0.1, 1)], paper_runs[(0.05, 2)]
    ex = {0.1: _excess(a, corrected=False), 0.05: _excess(b, corrected=False)}
    hard_cases("H4", "max excess at DT_FRAC 0.05", "-", ex[0.05])
    change = abs(ex[0.1] - ex[0.05])
    ok = hard_cases("H4", "change of max excess DT_FRAC 0.1 -> 0.05", "<= 5e-4", change, change <= 5e-4)
    assert ok, ex
    s_change = float(abs((a.e_spring_source.abs().max() - b.e_spring_source.abs().max())
                         / a.e_input.iloc[0]))
    ok = hard_cases("H4", "change of max |S|/e_input DT_FRAC 0.1 -> 0.05", "<= 5e-4", s_change,
                    s_change <= 5e-4)
    assert ok, s_change
    # and it stays far below the instability threshold of postproc.stability (5 %)
    assert ex[0.1] < 0.05


# ------------------------------------------------------------------ H5 and H6: overlaps
def _overlaps(run: Path, e_input: float) -> dict[str, float]:
    """Largest overlap / radius and largest overlap / energy bound over every frame.

    Energy bound: a contact's normal strain energy (8/15) E* sqrt(R*) delta^(5/2) cannot exceed
    the whole energy e_input (all other terms are >= 0 but the potential drop, small here),
    times 1.05 for the up to ~3 % the tangential spring creates (H2):
    delta <= (15 x 1.05 e_input / (8 E* sqrt(R*)))^(2/5).
    """
    params, _, _ = parse_params(run / "params.txt")
    walls = Walls.from_params(params)
    crowns = Crowns(ImpactPoint(0.0, 0.0, None, "test"), 1e3, 1)
    worst = {"delta_over_r": 0.0, "delta_over_bound": 0.0, "finite": 1.0}
    for p, c in DumpSource(DumpReader(run / "particles.dump", PARTICLE_COLUMNS),
                           DumpReader(run / "contacts.dump", CONTACT_COLUMNS)).pairs():
        if not all(np.isfinite(getattr(p, k)).all() for k in ("x", "y", "vx", "vy", "omegaz")):
            worst["finite"] = 0.0
            continue
        s = FrameState(p, c, crowns, MAT, walls)
        deltas, rstar, rmin = [], [], []
        if len(s.c):
            i, j = s.rows
            deltas.append(s.c.delta)
            rstar.append(s.geometry["r_star"])
            rmin.append(np.minimum(p.radius[i], p.radius[j]))
        w = s.wall
        if len(w.delta):
            deltas.append(w.delta)
            rstar.append(p.radius[w.row])
            rmin.append(p.radius[w.row])
        if not deltas:
            continue
        d, rs, rm = map(np.concatenate, (deltas, rstar, rmin))
        bound = (15 * 1.05 * e_input / (8 * MAT.y_star * np.sqrt(rs))) ** 0.4
        worst["delta_over_r"] = max(worst["delta_over_r"], float((d / rm).max()))
        worst["delta_over_bound"] = max(worst["delta_over_bound"], float((d / bound).max()))
    return worst


def test_h5_high_velocity_impact_is_stable(deposit, tmp_path, hard_cases):
    # automatic dt at 100 m/s: min(0.1 t_R, 0.05 t_H(100 m/s)); the Rayleigh bound still governs
    # DUMP_EVERY 1: the spring source S of the budget is integrated between frames (H4)
    run = impact(tmp_path / "fric", deposit, "H5", hard_cases, V=100, T_END=0.03, DUMP_EVERY=1)
    s = sample_table(run, tmp_path / "t")  # a lost atom would have failed the run (lost error)
    e_in = float(s.e_input.iloc[0])
    w = _overlaps(run, e_in)
    hard_cases("H5", "all dumped values finite", "1", w["finite"], w["finite"] == 1.0)
    assert w["finite"] == 1.0
    ok = hard_cases("H5", "max overlap / energy bound", "<= 1", w["delta_over_bound"],
                    w["delta_over_bound"] <= 1)
    assert ok, w
    # Hertz, projectile on an equal free grain at 100 m/s: delta_max / R = 7.2 %; on an
    # immovable target (m* = m) 9.5 %. 10 % of the smaller radius is the bound with margin.
    _, dmax = hertz_tc_dmax(M2 / 2, R2 / 2, 100.0)
    hard_cases("H5", "Hertz delta_max / R, free equal pair at 100 m/s", "-", dmax / R2)
    ok = hard_cases("H5", "max overlap / smaller radius", "<= 10 %", w["delta_over_r"],
                    w["delta_over_r"] <= 0.10)
    assert ok, w
    # closure: frictionless, e_total = e_input (S = 0: no tangential force); dt error as H3,
    # at 24 steps per projectile contact: 1 %
    frl = impact(tmp_path / "frictionless", deposit, "H5", hard_cases, V=100, FRICTION=0,
                 T_END=0.03, DUMP_EVERY=10)
    sf = sample_table(frl, tmp_path / "tf")
    closure = float(((sf.e_total - sf.e_input).abs() / sf.e_input).max())
    ok = hard_cases("H5", "frictionless closure max |e_total - e_input|/e_input", "<= 1 %", closure,
                    closure <= 0.01)
    assert ok, closure
    # with friction: e_total <= e_input + S, and w_friction = e_input + S - e_total does not
    # decrease, both up to the same 1 % (the friction adds no integration error of its own;
    # S's quadrature error at DUMP_EVERY 1 is below the step's Verlet error, H4)
    hard_cases("H5", "frictional max (e_total - e_input)/e_input", "- (uncorrected: includes S)",
               _excess(s, corrected=False))
    hard_cases("H5", "frictional max |S|/e_input", "-",
               float((s.e_spring_source.abs() / s.e_input).max()))
    excess = _excess(s)
    ok = hard_cases("H5", "frictional max (e_total - e_input - S)/e_input", "<= 1 %", excess,
                    excess <= 0.01)
    assert ok, excess
    drop = _w_drop(s)
    ok = hard_cases("H5", "frictional largest decrease of w_friction / e_input", "<= 1 %", drop,
                    drop <= 0.01)
    assert ok, drop


def test_h6_extreme_polydispersity_is_stable(tmp_path, hard_cases):
    # mass ratio 100: rmax/rmin = 4.64, rmin = 0.106 m, rmax = 0.49 m; dt from the smallest grain
    dep = tmp_path / "dep"
    _timed("H6", hard_cases, "decks/deposit.lig", dep, MASS_RATIO=100, T_MAX=8, **SAMPLE)
    params, _, _ = parse_params(dep / "params.txt")
    hard_cases("H6", "deposit settled", "yes", str(params["settled"]))
    # settled deposit, static overlaps: no contact carries more than the sample's weight W, so
    # delta <= (3 W / (4 E* sqrt(R*)))^(2/3); checked on the final deposit dump
    q = read_text_dump(dep / "deposit.dump")
    q = q[max(q)]
    x, y, r, m = q["x"], q["y"], q["radius"], q["mass"]
    weight = float(m.sum() * 9.81)
    dx, dy = x[:, None] - x[None, :], y[:, None] - y[None, :]
    d = (r[:, None] + r[None, :]) - np.hypot(dx, dy)
    iu = np.triu_indices(len(x), 1)
    d, rs = d[iu], (r[:, None] * r[None, :] / (r[:, None] + r[None, :]))[iu]
    touch = d > 0
    bound = (3 * weight / (4 * MAT.y_star * np.sqrt(rs[touch]))) ** (2 / 3)
    ratio = float((d[touch] / bound).max())
    ok = hard_cases("H6", "deposit: max overlap / static weight bound", "<= 1", ratio, ratio <= 1)
    assert ok
    rmin_pair = np.minimum(r[:, None], r[None, :])[iu][touch]
    hard_cases("H6", "deposit: max overlap / smaller radius", "-", float((d[touch] / rmin_pair).max()))
    run = impact(tmp_path / "imp", dep / "deposit.restart", "H6", hard_cases, MASS_RATIO=100,
                 T_END=0.05, DUMP_EVERY=20)
    s = sample_table(run, tmp_path / "t")
    w = _overlaps(run, float(s.e_input.iloc[0]))
    assert w["finite"] == 1.0
    ok = hard_cases("H6", "impact: max overlap / energy bound", "<= 1", w["delta_over_bound"],
                    w["delta_over_bound"] <= 1)
    assert ok, w
    hard_cases("H6", "impact: max overlap / smaller radius", "-", w["delta_over_r"])
    rp, _, _ = parse_params(run / "params.txt")
    hard_cases("H6", "dt [s] (mass ratio 10: 1.79e-5)", "-", float(rp["dt"]))
    hard_cases("H6", "impact max (e_total - e_input)/e_input", "< 5 % (stability)",
               float(((s.e_total - s.e_input) / s.e_input).max()))


# ------------------------------------------------------------------ H7 time-step guard
def _cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "postproc", *map(str, args)], cwd=REPO,
                          capture_output=True, text=True, timeout=120)


def test_h7_scene_above_the_stability_limit_is_refused(tmp_path, hard_cases):
    scene = load_scene(REPO / "workflows" / "scenes" / "demo.yaml")  # the full scene
    scene["numerics"]["dt_fraction"] = 3.0
    path = tmp_path / "too_big_dt.yaml"
    path.write_text(yaml.safe_dump(scene))
    res = _cli("validate", path)
    msg = res.stderr.strip()
    hard_cases("H7", "validate dt_fraction 3: exit code", "2", res.returncode, res.returncode == 2)
    assert res.returncode == 2, res.stderr
    assert len(msg.splitlines()) == 1, msg
    assert "numerics.dt_fraction" in msg and f"{DT_FRACTION_MAX}" in msg, msg


def test_h7_run_bypassing_the_guard_is_a_failed_run(deposit, tmp_path, hard_cases):
    # dt = 2 t_R (= 2 t_H: ~1 step per contact) blows up: energy x 5e5 within 25 steps
    out = tmp_path / "blowup"
    proc = run_deck("decks/impact.lig", out, check=False, DEPOSIT=deposit, CHECKPOINT=0,
                    T_END=0.05, DUMP_EVERY=5, DT_FRAC=2, DT_HERTZ_FRAC=2, **SAMPLE)
    lost = "Lost atoms" in proc.stdout + proc.stderr
    hard_cases("H7", "LIGGGHTS at DT_FRAC 2: exit code (lost atoms)", "!= 0", proc.returncode,
               proc.returncode != 0)
    assert proc.returncode != 0 and lost, proc.stdout[-2000:]
    # the workflow writes run.json only after a successful run: analyse refuses the folder
    res = _cli("analyse", out, "--out", tmp_path / "t1", "-q")
    assert res.returncode == 2 and "run.json" in res.stderr and not (tmp_path / "t1").exists()
    # provenance refuses to mark it complete: its log lacks the deck's final line
    res = _cli("provenance", out)
    assert res.returncode == 2 and "did not finish" in res.stderr and not (out / "run.json").exists()
    # forced (run.json written on the partial dumps anyway): the stability check refuses it
    # in one line naming the run and the step, and writes no table
    write_run_json(out, check_finished=False)
    res = _cli("analyse", out, "--out", tmp_path / "t2", "-q")
    msg = [line for line in res.stderr.splitlines() if not line.startswith(("INFO", "WARNING"))]
    hard_cases("H7", "analyse of the forced blown-up run: exit code", "2", res.returncode,
               res.returncode == 2)
    assert res.returncode == 2, res.stderr
    assert len(msg) == 1 and "numerically unstable" in msg[0] and str(out) in msg[0], msg
    assert "at step" in msg[0]
    assert not (tmp_path / "t2").exists()


# ------------------------------------------------------------------ H8 at rest
def test_h8_settled_sample_stays_at_rest(deposit, tmp_path, hard_cases):
    out = tmp_path / "rest"
    dep_params, _, _ = parse_params(deposit.parent / "params.txt")
    assert dep_params["settled"] == "yes"
    _timed("H8", hard_cases, "tests/decks/at_rest.lig", out, DEPOSIT=deposit, T_RUN=2.0,
           DUMP_EVERY=1000, **SAMPLE)
    params, _, _ = parse_params(out / "params.txt")
    walls = Walls.from_params(params)
    crowns = Crowns(ImpactPoint(0.0, 0.0, None, "test"), 1e3, 1)
    g = float(params["G_ACC"])
    ek, es, ep, y0 = [], [], [], None
    n = 0
    for p, c in DumpSource(DumpReader(out / "particles.dump", PARTICLE_COLUMNS),
                           DumpReader(out / "contacts.dump", CONTACT_COLUMNS)).pairs():
        s = FrameState(p, c, crowns, MAT, walls)
        y0 = p.y.copy() if y0 is None else y0
        n = len(p)
        ek.append(kinetic_energy_total(s))
        es.append(strain_energy_total(s))
        ep.append(g * float((p.mass * (p.y - y0)).sum()))
    ek, es, ep = map(np.asarray, (ek, es, ep))
    assert len(ek) > 100  # 2 s at dt = 1.8e-5 s: 112 frames
    # at rest: the deposit ended with mean KE per grain below KE_STOP = 1e-3 J; released at
    # rest, only that out-of-equilibrium energy (~ kinetic share at stop, equipartition) can
    # move the grains, so KE <= N KE_STOP for the whole 2 s
    ke_bound = n * float(dep_params["KE_STOP"])
    ok = hard_cases("H8", "max KE over 2 s [J]", f"<= N KE_STOP = {ke_bound:.3g}", float(ek.max()),
                    float(ek.max()) <= ke_bound)
    assert ok
    # no energy created: Ek + Es + Ep <= its start value up to the contact dump rounding of es
    # (6 digits: 1e-5 es) and the non-potential tangential term (<= 3 % of the tangential
    # energy, zero at release after a frictionless deposition): 2e-5 es(0)
    e = ek + es + ep
    rise = float((e - e[0]).max())
    ok = hard_cases("H8", "max (E - E0) [J], E = Ek + Es + Ep", f"<= 2e-5 Es0 = {2e-5 * es[0]:.2g}",
                    rise, rise <= 2e-5 * es[0])
    assert ok

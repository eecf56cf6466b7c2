"""Issue 12 definitions on hand-made frames: ejected grains in no crown, the crown's whole strain
energy, the strong/weak threshold choices, gap-tolerant openings, KE onsets, the front fits
and the projectile's outcome (definitions in postproc/state.py, postproc/analysis/*.py,
postproc/summary.py; settings in postproc/settings.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from postproc.analysis.base import Runner
from postproc.analysis.coordination import Coordination
from postproc.analysis.energies import Energies
from postproc.analysis.events import Events
from postproc.analysis.ke_peaks import KePeaks
from postproc.analysis.networks import Networks
from postproc.analysis.projectile import Projectile
from postproc.frames import ContactFrame, ParticleFrame
from postproc.geometry import EJECTED, Crowns, ImpactPoint
from postproc.run import Run
from postproc.settings import AnalysisSettings, configure, resolve
from postproc.summary import front_fit_stderr, fronts, projectile_outcome
from postproc.walls import Walls
from tests.handmade import MAT


def _p(step, x, y, vx=None, vy=None, types=None, mass=None, radius=0.5):
    n = len(x)
    z = np.zeros(n)
    return ParticleFrame(step, np.arange(1, n + 1, dtype=np.int64),
                         np.ones(n, np.int64) if types is None else np.asarray(types, np.int64),
                         np.full(n, radius), np.ones(n) if mass is None else np.asarray(mass, float),
                         np.asarray(x, float), np.asarray(y, float),
                         z.copy() if vx is None else np.asarray(vx, float),
                         z.copy() if vy is None else np.asarray(vy, float), z.copy(), z.copy(), z.copy())


def _c(step, rows):
    """rows: (id1, id2, fx, fy, delta)."""
    a = np.asarray(rows, float).reshape(-1, 5)
    z = np.zeros(len(a))
    return ContactFrame(step, a[:, 0].astype(np.int64), a[:, 1].astype(np.int64), a[:, 2], a[:, 3],
                        z, z, z, z, a[:, 4])


def _run(frames, crowns, analyses, settings=None, impact_step=0, dt=1.0):
    ctx = Run.from_frames(frames, {}, dt, crowns=crowns, impact_step=impact_step, material=MAT,
                          walls=Walls.none())
    return Runner(analyses, settings=settings).run(ctx.frames(), ctx)


# ------------------------------------------------------------------ 1. ejecta in no crown
def _ejecta_frames():
    # grains 1 (0, 0.5) and 2 (0.9, 0.5) touch (delta 0.1): the bed, tops at 1.0; grain 3
    # (mass 2, vy = 3) flies at (0, 2.0): no contact, lowest point 1.5 > 1.0: ejected.
    # Impact point (0, 1), crowns of 1 m: grain 1 at distance 0.5 (crown 0), grain 2 at
    # sqrt(0.81 + 0.25) = 1.03 (crown 1), grain 3 at 1.0 (crown 1 by distance).
    p = _p(0, [0.0, 0.9, 0.0], [0.5, 0.5, 2.0], vy=[0.0, 0.0, 3.0], mass=[1.0, 1.0, 2.0])
    return [(p, _c(0, [(1, 2, -1.0, 0.0, 0.1)]))], Crowns(ImpactPoint(0.0, 1.0, 0, "test"), 1.0, 3)


def test_ejected_grain_is_in_no_crown_by_default_and_in_its_distance_crown_on_request():
    frames, crowns = _ejecta_frames()
    bed = _run(frames, crowns, [Energies(), Coordination()])
    e, c = bed.analyses[0].results.crowns, bed.analyses[1].results.crowns
    # bed (default): crown 1 holds grain 2 only, at rest: KE 0, one grain
    np.testing.assert_array_equal(e["ek"], [[0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(c["n_particles"], [[1, 1, 0]])
    # the whole-sample budget keeps the ejected grain: 1/2 * 2 * 3^2 = 9 J
    assert bed.analyses[0].results.sample["ek_material"][0] == 9.0
    old = _run(frames, crowns, [Energies(), Coordination()], AnalysisSettings(crowns="distance"))
    np.testing.assert_array_equal(old.analyses[0].results.crowns["ek"], [[0.0, 9.0, 0.0]])
    np.testing.assert_array_equal(old.analyses[1].results.crowns["n_particles"], [[1, 2, 0]])


def test_particle_crown_code_of_an_ejected_grain():
    frames, crowns = _ejecta_frames()
    from postproc.state import FrameState

    s = FrameState(*frames[0], crowns, MAT, Walls.none())
    assert s.particle_crown.tolist() == [0, 1, EJECTED] and EJECTED == -3
    assert s.distance_crown.tolist() == [0, 1, 1]
    s2 = FrameState(*frames[0], crowns, MAT, Walls.none())
    s2.settings = AnalysisSettings(crowns="distance")
    assert s2.particle_crown.tolist() == [0, 1, 1]
    # a frame without contact dump: nobody can be called ejected
    s3 = FrameState(frames[0][0], None, crowns, MAT, Walls.none())
    assert not s3.is_ejected.any()


# ------------------------------------------------------------------ 2. the crown's whole Es
def test_es_all_counts_the_projectile_contact_of_the_crown():
    # grain 1 at (0, 0); the projectile (2, type 2) at (0, 0.9) presses with F on 1 = (0, -10):
    # n = (0, 1), Fn = 10, delta 0.1 -> normal energy (2/5) 10 * 0.1 = 0.4 J, Ft = 0; contact
    # point (0, 0.45), 0.55 m from the impact point (0, 1): crown 0. Grain 3 at (0.9, 0)
    # touches grain 1 with F on 1 = (-20, 0): Fn = 20 -> 0.8 J; contact point (0.45, 0) at
    # sqrt(0.45^2 + 1) = 1.097 m: crown 1.
    p = _p(0, [0.0, 0.0, 0.9], [0.0, 0.9, 0.0], types=[1, 2, 1])
    c = _c(0, [(1, 2, 0.0, -10.0, 0.1), (1, 3, -20.0, 0.0, 0.1)])
    res = _run([(p, c)], Crowns(ImpactPoint(0.0, 1.0, 0, "test"), 1.0, 3), [Energies()])
    cr = res.analyses[0].results.crowns
    np.testing.assert_allclose(cr["es_projectile"], [[0.4, 0.0, 0.0]], rtol=1e-12)
    np.testing.assert_allclose(cr["es_grain"], [[0.0, 0.8, 0.0]], rtol=1e-12)
    np.testing.assert_allclose(cr["es_wall"], [[0.0, 0.0, 0.0]])
    np.testing.assert_allclose(cr["es_all"], [[0.4, 0.8, 0.0]], rtol=1e-12)
    np.testing.assert_allclose(cr["es"], [[0.0, 0.8, 0.0]], rtol=1e-12)  # es leaves it out


# ------------------------------------------------------------------ 3. threshold choices
def _threshold_frames():
    # four pairs on the x axis, impact point (0, 0), crowns of 5 m: pairs at x = 0 and 2
    # (contact points 0.45, 2.45: crown 0), at x = 6 and 8 (6.45, 8.45: crown 1). F on id1 =
    # (-Fn, 0). Frame 0 (release): every Fn = 2 (mean 2). Frame 1: Fn = 1, 3 | 10, 20:
    # sample mean 8.5, crown means 2 and 15.
    x = [0.0, 0.9, 2.0, 2.9, 6.0, 6.9, 8.0, 8.9]
    p0, p1 = _p(0, x, np.zeros(8)), _p(1, x, np.zeros(8))
    pairs = [(1, 2), (3, 4), (5, 6), (7, 8)]
    c0 = _c(0, [(a, b, -2.0, 0.0, 0.1) for a, b in pairs])
    c1 = _c(1, [(a, b, -f, 0.0, 0.1) for (a, b), f in zip(pairs, (1.0, 3.0, 10.0, 20.0))])
    return [(p0, c0), (p1, c1)], Crowns(ImpactPoint(0.0, 0.0, 0, "test"), 5.0, 2)


@pytest.mark.parametrize("mode, strong, threshold, sample_threshold, strong_grains", [
    # sample: Fn > 8.5 -> the 10 and 20 contacts (crown 1); grains 5-8 strongly loaded
    ("sample", [0, 2], [8.5, 8.5], 8.5, [0, 4]),
    # crown: Fn > 2 in crown 0 (the 3), > 15 in crown 1 (the 20); grains 3, 4, 7, 8
    ("crown", [1, 1], [2.0, 15.0], np.nan, [2, 2]),
    # release: Fn > 2 -> 3, 10, 20; grains 3-8
    ("release", [1, 2], [2.0, 2.0], 2.0, [2, 4]),
])
def test_strong_threshold_choices(mode, strong, threshold, sample_threshold, strong_grains):
    frames, crowns = _threshold_frames()
    res = _run(frames, crowns, [Networks(), Coordination()], AnalysisSettings(strong_threshold=mode))
    net, coord = res.analyses[0].results, res.analyses[1].results
    np.testing.assert_array_equal(net.crowns["n_strong"][1], strong)
    np.testing.assert_array_equal(net.crowns["n_weak"][1], [2 - strong[0], 2 - strong[1]])
    np.testing.assert_allclose(net.crowns["fn_threshold"][1], threshold)
    np.testing.assert_allclose(net.sample["fn_threshold"][1], sample_threshold)
    assert net.sample["mean_fn"][1] == 8.5  # the whole-sample mean whatever the choice
    np.testing.assert_array_equal(coord.crowns["n_strong_particles"][1], strong_grains)


# ------------------------------------------------------------------ 4. gap-tolerant openings
def _opening_frames():
    # pairs (1, 2) and (3, 4), radius 0.5, touching at frame 0 (delta 0.1). Frame 1: both left
    # the contact list; pair 1-2 is 0.005 m apart (gap < 0.01 Rm = 0.01 m: pending), pair 3-4
    # 0.02 m (> 0.01 m: a real opening). Frame 2: pair 1-2 touches again (chatter, closed).
    x0 = [0.0, 0.9, 5.0, 5.9]
    x1 = [0.0, 1.005, 5.0, 6.02]
    x2 = [0.0, 0.95, 5.0, 6.02]
    f = [(_p(0, x0, np.zeros(4)), _c(0, [(1, 2, -1.0, 0.0, 0.1), (3, 4, -1.0, 0.0, 0.1)])),
         (_p(1, x1, np.zeros(4)), _c(1, [])),
         (_p(2, x2, np.zeros(4)), _c(2, [(1, 2, -1.0, 0.0, 0.05)]))]
    return f, Crowns(ImpactPoint(0.0, 0.0, 0, "test"), 10.0, 1)


def test_gap_tolerant_openings_separate_chatter_from_real_openings():
    frames, crowns = _opening_frames()
    s = _run(frames, crowns, [Networks(), Events()]).analyses[1].results.sample
    np.testing.assert_array_equal(s["openings_cum"], [0, 2, 2])        # raw: both at frame 1
    np.testing.assert_array_equal(s["openings_real_cum"], [0, 1, 1])   # 3-4 at frame 1
    np.testing.assert_array_equal(s["openings_closed_cum"], [0, 0, 1])  # 1-2 back at frame 2
    np.testing.assert_array_equal(s["openings_pending"], [0, 1, 0])
    # a tolerance of 0.001 Rm: 1-2's 0.005 m gap is already real at frame 1; no chatter
    s = _run(frames, crowns, [Networks(), Events()],
             AnalysisSettings(opening_gap_rm=0.001)).analyses[1].results.sample
    np.testing.assert_array_equal(s["openings_real_cum"], [0, 2, 2])
    np.testing.assert_array_equal(s["openings_closed_cum"], [0, 0, 0])


# ------------------------------------------------------------------ 5. onsets and fronts
def test_ke_onset_is_the_first_time_a_fraction_of_the_peak_is_reached():
    # grain 1 (mass 2) touches grain 2 (at rest; a contact-free grain over no bed would be
    # ejected, in no crown), both in crown 0: KE = v^2 = 0, 1, 4, 9, 4 J at steps 0..4 (dt = 0.01 s: inside
    # the 0.1 s peak window)
    ks = [0.0, 1.0, 4.0, 9.0, 4.0]  # peak 9 at step 3
    frames = [(_p(i, [0.0, 0.9], [0.0, 0.0], vx=[np.sqrt(k), 0.0], mass=[2.0, 1.0]),
               _c(i, [(1, 2, -1.0, 0.0, 0.1)])) for i, k in enumerate(ks)]
    crowns = Crowns(ImpactPoint(0.0, 1.0, 0, "test"), 5.0, 1)
    # first KE >= 0.9 J: step 1; >= 3.6 J: step 2; >= 8.55 J: step 3
    for fraction, onset in ((0.1, 1), (0.4, 2), (0.95, 3)):
        peaks = _run(frames, crowns, [KePeaks()], AnalysisSettings(onset_fraction=fraction),
                     dt=0.01).analyses[0].results.peaks
        assert peaks["ke_peak_step"].tolist() == [3]
        assert peaks["ke_onset_step"].tolist() == [onset]
        assert peaks["ke_onset_time"].tolist() == [onset * 0.01]


def test_front_fits_skip_crown_zero_and_thin_crowns_with_a_standard_error():
    # crowns of 1 m, mid-distances 0.5 .. 4.5. Peaks: crown 0 late (0.5 s, a later collision),
    # crowns 1-3 at 0.025, 0.036, 0.045 s, crown 4 holds 5 grains (< 10): left out.
    # Fit on (1.5, .025), (2.5, .036), (3.5, .045): mean d 2.5, mean t 0.0353333, Sxy = 0.02,
    # Sxx = 2 -> slope 0.01 s/m, c = 100 m/s; residuals -1/3, +2/3, -1/3 ms: SSR = 6.667e-7,
    # se(slope) = sqrt(6.667e-7 / 1 / 2) = 5.7735e-4, se(c) = 5.7735e-4 / 0.01^2 = 5.7735 m/s.
    # Onsets 0.02, 0.03, 0.04: exactly 100 m/s, standard error 0.
    rows = [{"crown": k, "step": 0, "time": 0.0, "r_inner": float(k), "r_outer": k + 1.0,
             "ek": 1.0, "n_particles": 5 if k == 4 else 20} for k in range(5)]
    peaks = pd.DataFrame({"crown": range(5), "ke_peak": [1.0] * 5,
                          "ke_peak_time": [0.5, 0.025, 0.036, 0.045, 0.9],
                          "ke_onset_time": [0.0, 0.02, 0.03, 0.04, 0.8]})
    out = fronts(pd.DataFrame(rows), peaks, AnalysisSettings())
    fp, fo = out["front_peak"], out["front_onset"]
    assert fp["crowns_used"] == [1, 2, 3] and fo["crowns_used"] == [1, 2, 3]
    assert fp["speed"] == pytest.approx(100.0, rel=1e-9)
    assert fp["speed_stderr"] == pytest.approx(5.773502692, rel=1e-6)
    assert fo["speed"] == pytest.approx(100.0, rel=1e-9)
    assert fo["speed_stderr"] == pytest.approx(0.0, abs=1e-6)
    # two crowns: a speed but no standard error
    two = front_fit_stderr(np.array([1.5, 2.5]), np.array([0.025, 0.035]))
    assert two["speed"] == pytest.approx(100.0) and two["speed_stderr"] is None


# ------------------------------------------------------------------ 6. projectile outcome
def _pdf(rows):
    # rows: (step, vx, vy, n_contacts, y); radius 0.5 -> y_low = y - 0.5; mass 2 -> ek = v^2
    df = pd.DataFrame(rows, columns=["step", "vx", "vy", "n_contacts", "y"])
    df["time"] = df["step"].astype(float)
    df["y_low"] = df["y"] - 0.5
    df["ek"] = df["vx"] ** 2 + df["vy"] ** 2
    return df


IMPACT = ImpactPoint(0.0, 1.0, 1, "test")


def test_outcome_rebound_has_a_restitution():
    # in at (0, -10); contact at step 1; at step 2 free, (1, 3): 18.4 deg from the vertical,
    # lowest point 1.6 - 0.5 = 1.1 > 1.0: rebound, e_n = 3 / 10 = 0.3, e_E = 10 / 100 = 0.1
    out = projectile_outcome(_pdf([(0, 0.0, -10.0, 0, 1.6), (1, 0.0, -1.0, 1, 1.4),
                                   (2, 1.0, 3.0, 0, 1.6)]), IMPACT, 1)
    assert out["class"] == "rebound"
    assert out["restitution_normal"] == pytest.approx(0.3)
    assert out["restitution_energy"] == pytest.approx(0.1)
    assert out["exit_angle_deg"] == pytest.approx(np.degrees(np.arctan2(1.0, 3.0)))


def test_outcome_deflection_sideways_has_no_restitution():
    # at step 2 free, (5, 1): 78.7 deg from the vertical (> 45): a deflection although it moves
    # up; angle to the incoming (0, -10): cos = -10 / (10 sqrt 26) -> 101.31 deg
    out = projectile_outcome(_pdf([(0, 0.0, -10.0, 0, 1.6), (1, 0.0, -1.0, 1, 1.4),
                                   (2, 5.0, 1.0, 0, 1.6)]), IMPACT, 1)
    assert out["class"] == "deflection" and out["restitution_normal"] is None
    assert out["deflection_deg"] == pytest.approx(np.degrees(np.arccos(-1 / np.sqrt(26))))


def test_a_sideways_exit_that_bounces_later_is_a_deflection():
    # first exit at step 2 sideways (5, 1), 78.7 deg from the vertical; at step 4 it bounces
    # straight up (0, 2) off the surface, far from the impact: still a deflection, no restitution
    out = projectile_outcome(_pdf([(0, 0.0, -10.0, 0, 1.6), (1, 0.0, -1.0, 1, 1.4),
                                   (2, 5.0, 1.0, 0, 1.6), (3, 4.0, -1.0, 1, 1.5),
                                   (4, 0.0, 2.0, 0, 1.7)]), IMPACT, 1)
    assert out["class"] == "deflection" and out["restitution_normal"] is None
    assert out["exit_angle_deg"] == pytest.approx(np.degrees(np.arctan2(5.0, 1.0)))


def test_outcome_burial():
    # always in contact after the impact, the centre ends at 0.7 < 1.0
    out = projectile_outcome(_pdf([(0, 0.0, -10.0, 0, 1.6), (1, 0.0, -1.0, 1, 1.0),
                                   (2, 0.0, 0.0, 3, 0.7)]), IMPACT, 1)
    assert out["class"] == "burial" and out["restitution_normal"] is None
    assert out["deflection_deg"] is None


def test_first_grain_touched_and_its_offset():
    # grain 1 at (0, 0); the projectile (type 2) at (0.3, 0.9) touches it at step 1 only:
    # dx = -0.3, dy = -0.9, offset atan2(0.3, 0.9) = 18.43 deg from the downward vertical
    f0 = (_p(0, [0.0, 0.3], [0.0, 1.2], types=[1, 2]), _c(0, []))
    f1 = (_p(1, [0.0, 0.3], [0.0, 0.9], types=[1, 2]), _c(1, [(1, 2, -1.0, -3.0, 0.05)]))
    fc = _run([f0, f1], Crowns(ImpactPoint(0.0, 1.0, 0, "test"), 5.0, 1), [Projectile()]
              ).analyses[0].results.first_contact
    assert fc["grain_id"].tolist() == [1] and fc["step"].tolist() == [1]
    assert fc["dx"].iloc[0] == pytest.approx(-0.3) and fc["dy"].iloc[0] == pytest.approx(-0.9)
    assert fc["offset_deg"].iloc[0] == pytest.approx(np.degrees(np.arctan2(0.3, 0.9)))


# ------------------------------------------------------------------ settings
def test_settings_are_checked_and_resolved():
    with pytest.raises(ValueError, match="strong_threshold"):
        AnalysisSettings(strong_threshold="median")
    with pytest.raises(ValueError, match="unknown analysis settings"):
        AnalysisSettings.from_mapping({"gap": 1})
    run = type("R", (), {"info": {"scene": {"analysis": {"crowns": "distance"}}}})()
    assert resolve(run).crowns == "distance"
    try:
        configure('{"opening_gap_rm": 0.05}')
        assert resolve(run).opening_gap_rm == 0.05 and resolve(run).crowns == "bed"
    finally:
        configure(None)
    assert resolve(None) == AnalysisSettings()

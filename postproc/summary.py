"""Headline numbers of a run, computed from the tables only (summary.json).

* ``crowns[k]``: ``h`` (inner distance, m), ``ke_peak_time`` (s) and ``ke_peak`` (J): time and
  value of the largest crown kinetic energy within the propagation window, the first
  :data:`PEAK_WINDOW` seconds (from the ``peaks`` table of the ke_peaks analysis, which sees
  every frame fed, when it ran; else from the crowns table's rows) (the paper's Fig. 2b
  peaks; later maxima come from the projectile falling back or the sample rearranging during
  the balance recovery); ``openings_stop_time`` (s): the earliest dump time
  after which the crown's cumulative openings grow by less than 1 % of their final value
  (None without openings).
* ``front``: a least-squares line ``t_peak = t0 + d / c`` through (crown mid-distance
  (k + 1/2) w, KE-peak time) of the crowns that hold grains; ``speed`` c (m/s), ``t0`` (s),
  ``crowns_used``; ``t_crossed`` = latest KE-peak time (s), when the front has crossed the
  sample (used for the "short" figures).
* ``front_peak`` and ``front_onset``: the same line fitted, by least squares, through the
  KE-peak times and through the KE-onset times (``peaks.ke_onset_time``: first time a crown's
  KE reaches ``analysis.onset_fraction`` of its peak) of the crowns k >= 1 whose largest grain
  count is at least ``analysis.front_min_grains`` (crown 0 holds the impact itself, and its late
  maxima come from later collisions); ``speed`` (m/s), ``speed_stderr`` (m/s, from the slope's
  standard error, None with fewer than 3 crowns), ``t0``, ``crowns_used``. ``front`` keeps the
  older fit through every crown holding grains (crown 0 included), for comparison.
* ``openings``: ``raw``, ``real``, ``closed`` (whole-sample final counts) and
  ``chatter_share`` = closed / raw (see :mod:`postproc.analysis.events`).
* ``projectile.outcome`` (:func:`projectile_outcome`): ``class`` rebound / deflection / burial
  for normal and oblique incidence, with the restitution coefficients (``restitution_normal``
  e_n, ``restitution_tangential`` e_t, ``restitution_energy`` e_E, ``..._translational``) and the
  ``rebound_angle_deg`` only for a rebound (:mod:`postproc.rebound`), the exit's velocity and
  angles after the first contact and the first grain touched with its lateral offset.
* ``projectile``: ``penetration`` (m): max depth of its lowest point below the impact point;
  ``v_in`` (m/s): velocity at the last frame before the first impact frame (the release
  velocity if none); ``v_out``: velocity at the first later frame where it has no contact and
  moves up (vy > 0), None if it never leaves; ``restitution_normal`` = -vy_out / vy_in;
  ``restitution_energy`` = ek_out / ek_in (the older numbers, whatever the outcome: a
  deflection gets them too; ``projectile.outcome`` holds the ones to quote).
* ``energy``: ``max_excess`` = max (e_total - e_input - e_spring_source) / e_input (<= 0
  physically when friction is the only dissipation and S = e_spring_source, the energy the
  tangential spring's stiffness change injects, is accounted for: positive values are
  integration error and the between-frame quadrature error of S); ``max_excess_uncorrected`` =
  max (e_total - e_input) / e_input (informative: ~1.8 % in a frictional bed);
  ``spring_source_max`` = max |e_spring_source| / e_input (the size of S);
  ``w_friction_max_drop`` = the largest decrease of w_friction between consecutive analysed
  frames over the run, / e_input (friction only dissipates: a decrease is budget error);
  ``closure_error`` = max |e_total - e_input| / e_input, an independent check available only
  for frictionless runs (FRICTION == 0, DAMPING == 0) where w_friction must vanish; otherwise
  None (w_friction is defined as the residual, so e_total + w_friction = e_input holds by
  construction and checks nothing); ``ke_check`` = max |ek_material + ek_projectile -
  ke_liggghts| / ke_liggghts over the steps where projectile.txt has a line.
"""

from __future__ import annotations

import logging
from typing import Any, Mapping

import numpy as np
import pandas as pd

from postproc import rebound
from postproc.geometry import FREE_FLIGHT_RTOL, ImpactPoint
from postproc.material import gravity_of
from postproc.rebound import REBOUND_MAX_ANGLE

log = logging.getLogger(__name__)

OPENINGS_STOP_FRACTION = 0.01
#: [s] window after release searched for the kinetic-energy peak of each crown. The front
#: crosses 100 Rm at ~1000 m/s in ~0.03 s; 0.1 s leaves room for slower, softer samples.
PEAK_WINDOW = 0.1


def openings_stop_time(time: np.ndarray, cum: np.ndarray,
                       fraction: float = OPENINGS_STOP_FRACTION) -> float | None:
    """Earliest time after which ``cum`` grows by less than ``fraction`` of its final value.

    Parameters
    ----------
    time, cum : numpy.ndarray
        Shape ``(n,)``: times (s) and a non-decreasing cumulative count.
    """
    if cum.size == 0 or cum[-1] <= 0:
        return None
    remaining = cum[-1] - cum
    ok = np.flatnonzero(remaining < fraction * cum[-1])
    return float(time[ok[0]])


def front_fit(mid: np.ndarray, t_peak: np.ndarray) -> dict[str, Any]:
    """Fit ``t = t0 + d / c``; returns speed c (m/s) and t0 (s) (None with < 2 points)."""
    if mid.size < 2 or np.ptp(mid) == 0:
        return {"speed": None, "t0": None}
    slope, t0 = np.polyfit(mid, t_peak, 1)
    return {"speed": float(1.0 / slope) if slope > 0 else None, "t0": float(t0),
            "slope": float(slope)}


def front_fit_stderr(mid: np.ndarray, t: np.ndarray) -> dict[str, Any]:
    """:func:`front_fit` with the standard error of the speed: se(c) = se(slope) / slope^2,
    se(slope)^2 = sum(residual^2) / (n - 2) / sum((d - mean d)^2) (None with < 3 points)."""
    out = front_fit(mid, t)
    out["speed_stderr"] = None
    if mid.size >= 3 and np.ptp(mid) > 0 and out.get("slope", 0) > 0:
        slope, t0 = out["slope"], out["t0"]
        resid = t - (t0 + slope * mid)
        se_slope = float(np.sqrt((resid ** 2).sum() / (mid.size - 2) / ((mid - mid.mean()) ** 2).sum()))
        out["speed_stderr"] = se_slope / slope ** 2
        out["slope_stderr"] = se_slope
    return out


def fronts(cdf: pd.DataFrame, peaks: pd.DataFrame | None, settings: Any) -> dict[str, Any]:
    """``front_peak`` and ``front_onset`` (see the module docstring)."""
    min_grains = int(getattr(settings, "front_min_grains", 10))
    out: dict[str, Any] = {}
    geo = cdf.groupby("crown", sort=True).agg(r_inner=("r_inner", "first"), r_outer=("r_outer", "first"))
    if "n_particles" in cdf:
        geo["grains"] = cdf.groupby("crown", sort=True)["n_particles"].max()
    else:
        geo["grains"] = np.inf
    if peaks is not None:
        times = peaks.set_index("crown")
    else:  # no peaks table: peak times from the crowns table's rows (no onsets)
        rows = []
        for k, g in cdf.groupby("crown", sort=True):
            early = g["time"].to_numpy() <= PEAK_WINDOW
            i = int(np.argmax(np.where(early, g["ek"].to_numpy(), -np.inf)))
            rows.append({"crown": k, "ke_peak_time": float(g["time"].iloc[i]),
                         "ke_peak": float(g["ek"].iloc[i])})
        times = pd.DataFrame(rows).set_index("crown")
    for name, col in (("front_peak", "ke_peak_time"), ("front_onset", "ke_onset_time")):
        if col not in times:
            out[name] = {"speed": None, "t0": None, "speed_stderr": None, "crowns_used": []}
            continue
        use = [int(k) for k in geo.index if k >= 1 and geo.loc[k, "grains"] >= min_grains
               and k in times.index and times.loc[k, "ke_peak"] > 0
               and np.isfinite(times.loc[k, col])]
        mid = np.array([0.5 * (geo.loc[k, "r_inner"] + geo.loc[k, "r_outer"]) for k in use])
        t = np.array([float(times.loc[k, col]) for k in use])
        fit = front_fit_stderr(mid, t)
        fit["crowns_used"] = use
        fit["min_grains"] = min_grains
        out[name] = fit
    return out


def openings_summary(sdf: pd.DataFrame) -> dict[str, Any]:
    """Final raw, real and closed openings of the sample and the share of chatter."""
    raw = float(sdf["openings_cum"].iloc[-1])
    real = float(sdf["openings_real_cum"].iloc[-1])
    closed = float(sdf["openings_closed_cum"].iloc[-1])
    return {"raw": int(raw), "real": int(real), "closed": int(closed),
            "pending": int(sdf["openings_pending"].iloc[-1]) if "openings_pending" in sdf else None,
            "chatter_share": closed / raw if raw > 0 else None}


def contact_free(pdf: pd.DataFrame, ek_ref: float | None = None) -> np.ndarray:
    """Rows where the projectile touches nothing: ``n_contacts == 0`` when the table counts
    contacts; from projectile.txt alone (``n_contacts`` = -1) where the contact force (gravity
    excluded) vanishes, |F| <= 1e-9 max(1, |ek_ref|) N (projectile.txt prints 15 digits)."""
    n_c = pdf["n_contacts"].to_numpy()
    if (n_c >= 0).all():
        return n_c == 0
    ref = abs(float(pdf["ek"].iloc[0])) if ek_ref is None else abs(ek_ref)
    return np.hypot(pdf["fx"].to_numpy(float), pdf["fy"].to_numpy(float)) <= 1e-9 * max(1.0, ref)


def emerging_exit(free: np.ndarray, y_low: np.ndarray, vy: np.ndarray, level: float,
                  first_row: int | None) -> int | None:
    """Row of the projectile's exit from the bed: the first row of the first contact-free
    interval (consecutive free rows from ``first_row``, the first row of the impact, on) in
    which it *emerges*: its lowest point rises above ``level`` (the surface at the impact point)
    before it touches anything again, or, for an interval still running at the table's end, it
    moves up there (the decks' own rebound test, END_ON_REBOUND: a run stopped by it ends in
    such an interval; a run that must be judged on emergence alone should not stop early). None
    if it never emerges. A moment free inside the bed, between two collisions with grains (the
    bed is elastic: a grain pushed down comes back up), is no exit, whatever the rows' spacing."""
    if first_row is None:
        return None
    rows = np.flatnonzero(free & (np.arange(free.size) >= first_row))
    if not rows.size:
        return None
    # split into intervals of consecutive rows
    breaks = np.flatnonzero(np.diff(rows) > 1)
    for a, b in zip(np.r_[0, breaks + 1], np.r_[breaks, rows.size - 1]):
        i, k = int(rows[a]), int(rows[b])
        if (y_low[i:k + 1] > level).any():
            return i
        if k == free.size - 1 and vy[k] > 0:
            return i
    return None


def first_impact_row(pdf: pd.DataFrame, free: np.ndarray, impact_step: int | None, g: float) -> int | None:
    """Row of the impact: the first row at or after the impact frame ``impact_step``; without it
    (projectile.txt alone) the first row in contact or whose velocity departs from free flight
    since the first row (|v - v_ballistic| > FREE_FLIGHT_RTOL |v_0|: a contact shorter than the
    rows' spacing leaves no contact row). None if the projectile never hits anything."""
    steps = pdf["step"].to_numpy()
    if impact_step is not None:
        rows = np.flatnonzero(steps >= impact_step)
    else:
        vx, vy = pdf["vx"].to_numpy(float), pdf["vy"].to_numpy(float)
        t = pdf["time"].to_numpy(float) - float(pdf["time"].iloc[0])
        off = np.hypot(vx - vx[0], vy - (vy[0] - g * t))
        rows = np.flatnonzero(~free | (off > FREE_FLIGHT_RTOL * max(float(np.hypot(vx[0], vy[0])), 1e-12)))
    return int(rows[0]) if rows.size else None


def projectile_outcome(pdf: pd.DataFrame, impact: ImpactPoint, impact_step: int | None,
                       first_contact: pd.DataFrame | None = None, g: float = 9.81
                       ) -> dict[str, Any]:
    """Classify the projectile's outcome from its table (rows at the snapshot frames), for
    normal and oblique incidence (conventions and coefficients: :mod:`postproc.rebound`).

    The incoming velocity ``v_in`` is the row before the impact row (:func:`first_impact_row`:
    the first row from the impact frame, or, from projectile.txt alone, the first row in contact
    or off free flight); the *exit* is the first row of the first contact-free interval
    (:func:`contact_free`) from the impact row on in which the projectile emerges above the
    surface level at the impact point (``impact.y``), or which is still running, moving up, at
    the table's end (:func:`emerging_exit`); ``v_out`` is its velocity there. ``g`` (m/s2) is
    the run's gravity (the free flight before the impact).

    * ``rebound``: at the exit the projectile moves up in the rebound sector (exit elevation
      beta from the surface, forward: ``max(0, 45 - theta_in) < beta < 135`` deg; at normal
      incidence within 45 deg of the vertical). Restitution coefficients (e_n, e_t, e_E,
      e_E_trans) and the rebound angle are reported for a rebound only.
    * ``deflection``: the exit lies outside the rebound sector (sent sideways at normal
      incidence, flat backwards at oblique incidence: by the flank of a grain). Judged at the
      first exit only: a projectile sent sideways that bounces up later is a deflection.
    * ``burial``: no exit before the run ends (it stays in, or on, the bed).

    Always reported (None without an exit): ``v_in``, ``v_out`` (m/s), ``omega_in``,
    ``omega_out`` (rad/s), ``incidence_deg``, ``exit_time`` (s), ``exit_elevation_deg``,
    ``mirror_deg`` (the exit's angle from the mirror direction), ``deflection_deg`` (from the
    incoming velocity), ``exit_angle_deg`` (from the upward vertical), and the first grain
    touched (``first_grain``, ``first_grain_dx`` (m), ``first_grain_offset_deg``, from the
    ``first_contact`` table).
    """
    vx, vy = pdf["vx"].to_numpy(float), pdf["vy"].to_numpy(float)
    om = pdf["omega"].to_numpy(float) if "omega" in pdf else np.zeros(len(pdf))
    ek = pdf["ek"].to_numpy(float)
    free = contact_free(pdf)
    first_row = first_impact_row(pdf, free, impact_step, g)
    i_in = max(first_row - 1, 0) if first_row is not None else 0
    out: dict[str, Any] = {"class": None, "restitution_normal": None, "restitution_tangential": None,
                           "restitution_energy": None, "restitution_energy_translational": None,
                           "rebound_angle_deg": None, "rebound_time": None,
                           "incidence_deg": rebound.incidence_deg(vx[i_in], vy[i_in]),
                           "v_in": [float(vx[i_in]), float(vy[i_in])], "omega_in": float(om[i_in]),
                           "v_out": None, "omega_out": None, "exit_time": None,
                           "exit_elevation_deg": None, "mirror_deg": None,
                           "deflection_deg": None, "exit_angle_deg": None,
                           "criterion": "exit: the first contact-free interval after the first contact "
                                        "in which the projectile emerges above the impact level; rebound: "
                                        "at the exit, moving up within the rebound sector (at most "
                                        f"{REBOUND_MAX_ANGLE:g} deg flatter than the mirror direction forward, "
                                        f"{REBOUND_MAX_ANGLE:g} deg past the normal backward); burial: no exit "
                                        "before the run ends; else deflection"}
    # the exit: the first row of the first contact-free interval after the first contact in
    # which the projectile emerges from the bed (:func:`emerging_exit`)
    j = emerging_exit(free, pdf["y_low"].to_numpy(float), vy, impact.y, first_row)
    is_rebound = False
    if j is not None:
        v_in = np.array([vx[i_in], vy[i_in]])
        v_out = np.array([vx[j], vy[j]])
        cos = float(v_in @ v_out / (np.linalg.norm(v_in) * np.linalg.norm(v_out) or 1.0))
        out.update({"v_out": [float(vx[j]), float(vy[j])], "omega_out": float(om[j]),
                    "exit_time": float(pdf["time"].iloc[j]),
                    "exit_elevation_deg": rebound.exit_elevation_deg(vx[i_in], vy[i_in], vx[j], vy[j]),
                    "mirror_deg": rebound.mirror_deg(vx[i_in], vy[i_in], vx[j], vy[j]),
                    "deflection_deg": float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))),
                    "exit_angle_deg": float(np.degrees(np.arctan2(abs(vx[j]), vy[j])))})
        # judged at the first exit only: a projectile sent sideways that bounces up later
        # (rolling over the surface, hitting it again) was deflected, not rebounded
        is_rebound = rebound.in_rebound_sector(vx[i_in], vy[i_in], vx[j], vy[j])
    if is_rebound:
        out["class"] = "rebound"
        out["rebound_time"] = out["exit_time"]
        out.update(rebound.coefficients((vx[i_in], vy[i_in]), (vx[j], vy[j]), ek[i_in], ek[j]))
    else:
        out["class"] = "burial" if j is None else "deflection"
    if first_contact is not None and len(first_contact):
        fc = first_contact.iloc[0]
        out.update({"first_grain": int(fc["grain_id"]), "first_grain_dx": float(fc["dx"]),
                    "first_grain_offset_deg": float(fc["offset_deg"]),
                    "first_contact_time": float(fc["time"])})
    else:
        out.update({"first_grain": None, "first_grain_dx": None, "first_grain_offset_deg": None,
                    "first_contact_time": None})
    return {k: (float(v) if isinstance(v, np.floating) else v) for k, v in out.items()}


def _crowns_summary(cdf: pd.DataFrame, peaks: pd.DataFrame | None = None
                    ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    out = []
    mids, peaks_t, used = [], [], []
    by_crown = peaks.set_index("crown") if peaks is not None else None
    for k, g in cdf.groupby("crown", sort=True):
        g = g.sort_values("step")
        row: dict[str, Any] = {"crown": int(k), "h": float(g["r_inner"].iloc[0])}
        if by_crown is not None and k in by_crown.index:
            # the peaks analysis followed every frame fed (every step in a live run)
            row["ke_peak_time"] = float(by_crown.loc[k, "ke_peak_time"])
            row["ke_peak"] = float(by_crown.loc[k, "ke_peak"])
        elif "ek" in g:
            early = g["time"].to_numpy() <= PEAK_WINDOW
            i = int(np.argmax(np.where(early, g["ek"].to_numpy(), -np.inf)))
            row["ke_peak_time"] = float(g["time"].iloc[i])
            row["ke_peak"] = float(g["ek"].iloc[i])
        if "ke_peak" in row:
            has_grains = "n_particles" not in g or g["n_particles"].max() > 0
            if has_grains and row["ke_peak"] > 0:
                mids.append(0.5 * (g["r_inner"].iloc[0] + g["r_outer"].iloc[0]))
                peaks_t.append(row["ke_peak_time"])
                used.append(int(k))
        if "openings_cum" in g:
            row["openings_final"] = int(g["openings_cum"].iloc[-1])
            row["openings_stop_time"] = openings_stop_time(g["time"].to_numpy(),
                                                           g["openings_cum"].to_numpy(float))
        out.append(row)
    front = front_fit(np.asarray(mids), np.asarray(peaks_t))
    front["crowns_used"] = used
    front["t_crossed"] = float(max(peaks_t)) if peaks_t else None
    return out, front


def _projectile_summary(pdf: pd.DataFrame, impact: ImpactPoint, impact_step: int | None
                        ) -> dict[str, Any]:
    out: dict[str, Any] = {"penetration": float(np.max(impact.y - pdf["y_low"].to_numpy()))}
    steps = pdf["step"].to_numpy()
    before = np.flatnonzero(steps < impact_step) if impact_step is not None else np.array([0])
    i_in = int(before[-1]) if before.size else 0
    vx_in, vy_in = float(pdf["vx"].iloc[i_in]), float(pdf["vy"].iloc[i_in])
    out["v_in"] = [vx_in, vy_in]
    ek_in = float(pdf["ek"].iloc[i_in])
    free = contact_free(pdf, ek_in)
    start = impact_step if impact_step is not None else steps[0]
    cand = np.flatnonzero(free & (pdf["vy"].to_numpy() > 0) & (steps > start))
    if cand.size:
        j = int(cand[0])
        out["v_out"] = [float(pdf["vx"].iloc[j]), float(pdf["vy"].iloc[j])]
        out["rebound_time"] = float(pdf["time"].iloc[j])
        out["restitution_normal"] = -out["v_out"][1] / vy_in if vy_in != 0 else None
        out["restitution_energy"] = float(pdf["ek"].iloc[j]) / ek_in if ek_in > 0 else None
    else:
        out.update({"v_out": None, "rebound_time": None, "restitution_normal": None,
                    "restitution_energy": None})
    return out


def _energy_summary(sdf: pd.DataFrame, params: Mapping[str, Any]) -> dict[str, Any]:
    e_in = sdf["e_input"].to_numpy()
    rel = (sdf["e_total"].to_numpy() - e_in) / e_in
    spring = (sdf["e_spring_source"].to_numpy() if "e_spring_source" in sdf.columns
              else np.zeros(len(sdf)))
    out: dict[str, Any] = {"e_input": float(e_in[0]),
                           "e_projectile_release": float(sdf["e_projectile_release"].iloc[0]),
                           "max_excess": float((rel - spring / e_in).max()),
                           "max_excess_uncorrected": float(rel.max()),
                           "spring_source_max": float(np.abs(spring / e_in).max()),
                           "w_friction_final": float(sdf["w_friction"].iloc[-1])}
    if "w_friction_drop" in sdf.columns:
        # friction only dissipates: its largest decrease between analysed frames is the error
        # of the budget (every step in a live run, between dump frames otherwise)
        out["w_friction_max_drop"] = float(sdf["w_friction_drop"].max() / e_in[0])
    frictionless = int(params.get("FRICTION", 1)) == 0 and int(params.get("DAMPING", 0)) == 0
    out["closure_error"] = float(np.abs(rel).max()) if frictionless else None
    ek = (sdf["ek_material"] + sdf["ek_projectile"]).to_numpy()
    ref = sdf["ke_liggghts"].to_numpy()
    ok = np.isfinite(ref) & (ref > 0)
    out["ke_check"] = float(np.max(np.abs(ek[ok] - ref[ok]) / ref[ok])) if ok.any() else None
    return out


#: unit of every number of summary.json, by dotted path (``crowns[].h``: the key ``h`` of each
#: entry of the list ``crowns``); written beside the values as ``units`` (:func:`summarise`)
UNITS: dict[str, str] = {
    "impact.x": "m", "impact.y": "m", "impact.step": "-", "impact.source": "-",
    "crowns[].crown": "-", "crowns[].h": "m", "crowns[].ke_peak_time": "s", "crowns[].ke_peak": "J",
    "crowns[].openings_final": "-", "crowns[].openings_stop_time": "s",
    "front.speed": "m/s", "front.t0": "s", "front.slope": "s/m", "front.crowns_used": "-",
    "front.t_crossed": "s",
    "projectile.penetration": "m", "projectile.v_in": "m/s", "projectile.v_out": "m/s",
    "projectile.rebound_time": "s", "projectile.restitution_normal": "-",
    "projectile.restitution_energy": "-",
    "projectile.outcome.restitution_normal": "-", "projectile.outcome.restitution_tangential": "-",
    "projectile.outcome.restitution_energy": "-", "projectile.outcome.restitution_energy_translational": "-",
    "projectile.outcome.rebound_angle_deg": "deg", "projectile.outcome.rebound_time": "s",
    "projectile.outcome.incidence_deg": "deg", "projectile.outcome.v_in": "m/s",
    "projectile.outcome.v_out": "m/s", "projectile.outcome.omega_in": "rad/s",
    "projectile.outcome.omega_out": "rad/s", "projectile.outcome.exit_time": "s",
    "projectile.outcome.exit_elevation_deg": "deg", "projectile.outcome.mirror_deg": "deg",
    "projectile.outcome.deflection_deg": "deg", "projectile.outcome.exit_angle_deg": "deg",
    "energy.e_input": "J", "energy.e_projectile_release": "J", "energy.max_excess": "-",
    "energy.max_excess_uncorrected": "-", "energy.spring_source_max": "-",
    "energy.w_friction_final": "J", "energy.closure_error": "-", "energy.ke_check": "-",
}


def summary_units(summary: Mapping[str, Any]) -> dict[str, str]:
    """The :data:`UNITS` of the sections ``summary`` holds."""
    return {path: unit for path, unit in UNITS.items() if path.split(".")[0].removesuffix("[]") in summary}


def summarise(cdf: pd.DataFrame | None, sdf: pd.DataFrame | None, pdf: pd.DataFrame | None,
              params: Mapping[str, Any], impact: ImpactPoint, impact_step: int | None,
              peaks: pd.DataFrame | None = None, settings: Any = None,
              first_contact: pd.DataFrame | None = None) -> dict[str, Any]:
    """Summary dictionary (see module docstring); any table may be None. ``peaks`` (the
    ke_peaks analysis's table) gives the KE-peak times when present; ``settings`` (the
    :class:`~postproc.settings.AnalysisSettings`) the front fit's grain count; ``first_contact``
    (the projectile analysis's table) the first grain touched."""
    out: dict[str, Any] = {"impact": {"x": impact.x, "y": impact.y, "step": impact_step,
                                      "source": impact.source}}
    if cdf is not None:
        out["crowns"], out["front"] = _crowns_summary(cdf, peaks)
        if "ek" in cdf or peaks is not None:
            out.update(fronts(cdf, peaks, settings))
    if sdf is not None and "openings_real_cum" in sdf and len(sdf):
        out["openings"] = openings_summary(sdf)
    if pdf is not None and len(pdf):
        out["projectile"] = _projectile_summary(pdf, impact, impact_step)
        out["projectile"]["outcome"] = projectile_outcome(pdf, impact, impact_step, first_contact,
                                                          gravity_of(params))
    if sdf is not None and "e_total" in sdf:
        out["energy"] = _energy_summary(sdf, params)
    out["units"] = summary_units(out)
    return out

"""Rebound statistics of a restitution family: the projectile's restitution coefficients and
rebound angle over realisations, per incidence condition (speed, angle, spin).

``postproc restitution TABLES_DIR... --out DIR [--figures DIR]`` reads each run's
``summary.json`` (its ``projectile.outcome``, :func:`postproc.summary.projectile_outcome`; the
conventions of :mod:`postproc.rebound`) and ``impact/run.json`` beside it, and writes into DIR:

``restitution.csv``
    One row per run (realisation): the condition as launched (``speed`` m/s, ``angle_deg`` deg
    from the inward normal, ``spin`` rad/s: the deck's V, ANGLE, SPIN), ``realisation``,
    ``deposit`` (the sample's hash), ``seed_prime``, ``x_offset_rm``, ``outcome``
    (rebound / deflection / burial), the coefficients ``e_n``, ``e_t``, ``e_E``, ``e_E_trans``
    and ``rebound_angle_deg`` (empty unless a rebound; ``e_t`` also at normal incidence),
    ``rebound_time``, ``penetration``, and the exit kinematics of every run that leaves contact
    (``incidence_deg``, ``vx_in``... ``omega_out``, ``exit_time``, ``exit_elevation_deg``):
    the table to fit a stochastic rebound model to. Units in ``restitution.units.json``.
``restitution_quantiles.csv``
    One row per condition: ``n`` runs, ``n_rebound``, ``n_deflection``, ``n_burial`` and their
    shares, and for each coefficient ``C`` of :data:`COEFFICIENTS`: ``C_n`` (rebounds where it
    is defined), ``C_mean``, ``C_std`` (ddof 1), ``C_ci95`` (half-width of the 95 % confidence
    interval of the mean, Student t), ``C_q05`` ... ``C_q95`` (:data:`QUANTILES`, linear
    interpolation). A burial or deflection has no coefficient: it is counted, never averaged as
    zero. Units in ``restitution_quantiles.units.json``.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from postproc.ensemble import number_stats
from postproc.io.atomic import atomic_write_text

log = logging.getLogger(__name__)

#: outcome classes, in the order of the tables and figures
OUTCOMES = ("rebound", "deflection", "burial")
#: coefficient column -> (outcome key, unit, meaning)
COEFFICIENTS: dict[str, tuple[str, str, str]] = {
    "e_n": ("restitution_normal", "-", "normal restitution -v_out.n / v_in.n"),
    "e_t": ("restitution_tangential", "-", "tangential restitution v_out.t / v_in.t (none at normal incidence)"),
    "e_E": ("restitution_energy", "-", "energetic restitution E_out / E_in, kinetic energy with rotation"),
    "e_E_trans": ("restitution_energy_translational", "-", "E_out / E_in of the translational energy only"),
    "rebound_angle_deg": ("rebound_angle_deg", "deg", "rebound angle from the surface, forward (> 90: backward)"),
}
#: quantiles of restitution_quantiles.csv
QUANTILES = {"q05": 0.05, "q25": 0.25, "q50": 0.5, "q75": 0.75, "q95": 0.95}
#: condition columns (from the deck's parameters) -> (run.json param, unit, meaning)
CONDITION: dict[str, tuple[str, str, str]] = {
    "speed": ("V", "m/s", "incidence speed as launched"),
    "angle_deg": ("ANGLE", "deg", "incidence angle from the inward normal as launched (+: moving to +x)"),
    "spin": ("SPIN", "rad/s", "initial spin about z (+: counter-clockwise)"),
}
#: other columns of restitution.csv -> (unit, meaning)
COLUMNS: dict[str, tuple[str, str]] = {
    "run": ("-", "run id (results/RUN)"),
    **{name: (unit, meaning) for name, (_, unit, meaning) in CONDITION.items()},
    "realisation": ("-", "realisation k of the condition"),
    "deposit": ("-", "deposit folder (hash of the sample)"),
    "seed_prime": ("-", "LIGGGHTS seed of the deposit"),
    "x_offset_rm": ("Rm", "impact abscissa from the sample middle"),
    "outcome": ("-", "rebound / deflection / burial (postproc/README.md)"),
    **{name: (unit, meaning) for name, (_, unit, meaning) in COEFFICIENTS.items()},
    "rebound_time": ("s", "time of the exit from contact (rebounds)"),
    "penetration": ("m", "largest depth of the projectile's lowest point below the impact level"),
    "incidence_deg": ("deg", "incidence angle of the velocity just before the first contact"),
    "vx_in": ("m/s", "velocity x before the first contact"),
    "vy_in": ("m/s", "velocity y before the first contact"),
    "omega_in": ("rad/s", "spin before the first contact"),
    "exit_time": ("s", "time of the first exit from contact (any outcome but burial)"),
    "vx_out": ("m/s", "velocity x at the first exit from contact"),
    "vy_out": ("m/s", "velocity y at the first exit from contact"),
    "omega_out": ("rad/s", "spin at the first exit from contact"),
    "exit_elevation_deg": ("deg", "angle of the exit velocity from the surface, forward"),
    "mirror_deg": ("deg", "angle of the exit velocity from the mirror direction"),
}


class RestitutionError(ValueError):
    """Runs that cannot make a restitution table (no projectile outcome)."""


def _json(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text()) if path.is_file() else {}


def run_row(tables_dir: Path) -> dict[str, Any]:
    """One row of restitution.csv from a run's tables folder (module docstring)."""
    tables_dir = Path(tables_dir)
    if not (tables_dir / "summary.json").is_file():
        raise RestitutionError(f"{tables_dir}: no summary.json (the run is not analysed)")
    summary = json.loads((tables_dir / "summary.json").read_text())
    impact = tables_dir.parent / "impact"
    info = _json(impact / "run.json")
    params = info.get("params", {})
    outcome = (summary.get("projectile") or {}).get("outcome")
    if not outcome or outcome.get("class") not in OUTCOMES:
        raise RestitutionError(f"{tables_dir}: summary.json has no projectile outcome (run the projectile analysis)")
    run_id = str(info.get("scene_name") or (summary.get("run") or {}).get("scene_name") or tables_dir.parent)
    row: dict[str, Any] = {"run": run_id}
    for name, (param, _, _) in CONDITION.items():
        row[name] = float(params[param]) if param in params else math.nan
    last = Path(run_id).name
    row["realisation"] = int(last[2:]) if last.startswith("r=") and last[2:].isdigit() else None
    # the deposit's path is recorded relative to the impact folder (postproc/io/runinfo.py)
    deposit = (impact / str(params["DEPOSIT"])).parent if params.get("DEPOSIT") else None
    row["deposit"] = deposit.name if deposit is not None else None
    row["seed_prime"] = _json(deposit / "run.json").get("params", {}).get("SEED") if deposit is not None else None
    row["x_offset_rm"] = _number(params.get("X_OFFSET_RM"))
    row["outcome"] = outcome["class"]
    for name, (key, _, _) in COEFFICIENTS.items():
        row[name] = _number(outcome.get(key))
    row["rebound_time"] = _number(outcome.get("rebound_time"))
    row["penetration"] = _number((summary.get("projectile") or {}).get("penetration"))
    row["incidence_deg"] = _number(outcome.get("incidence_deg"))
    v_in, v_out = outcome.get("v_in") or [None, None], outcome.get("v_out") or [None, None]
    row.update({"vx_in": _number(v_in[0]), "vy_in": _number(v_in[1]), "omega_in": _number(outcome.get("omega_in")),
                "exit_time": _number(outcome.get("exit_time")),
                "vx_out": _number(v_out[0]), "vy_out": _number(v_out[1]),
                "omega_out": _number(outcome.get("omega_out")),
                "exit_elevation_deg": _number(outcome.get("exit_elevation_deg")),
                "mirror_deg": _number(outcome.get("mirror_deg"))})
    return row


def _number(value: Any) -> float:
    return math.nan if value is None else float(value)


def restitution_table(tables_dirs: list[Path]) -> pd.DataFrame:
    """restitution.csv's rows, sorted by condition then realisation."""
    rows = [run_row(Path(d)) for d in tables_dirs]
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    return table.sort_values([*CONDITION, "realisation", "run"], na_position="last").reset_index(drop=True)


def coefficient_stats(values: np.ndarray) -> dict[str, float | int | None]:
    """n, mean, std, ci95 (:func:`postproc.ensemble.number_stats`) and :data:`QUANTILES` of one
    coefficient over the rebounds of a condition (NaN = undefined: no rebound, or e_t at normal
    incidence)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    base = number_stats(v)
    out: dict[str, float | int | None] = {k: base[k] for k in ("n", "mean", "std", "ci95")}
    out |= {k: (float(np.quantile(v, q)) if v.size else None) for k, q in QUANTILES.items()}
    return out


def quantile_table(table: pd.DataFrame) -> pd.DataFrame:
    """restitution_quantiles.csv: one row per condition (module docstring)."""
    rows = []
    for cond, group in table.groupby(list(CONDITION), sort=True, dropna=False):
        row: dict[str, Any] = dict(zip(CONDITION, cond))
        row["n"] = int(len(group))
        counts = group["outcome"].value_counts()
        for kind in OUTCOMES:
            row[f"n_{kind}"] = int(counts.get(kind, 0))
        for kind in OUTCOMES:
            row[f"share_{kind}"] = row[f"n_{kind}"] / row["n"]
        rebounds = group[group["outcome"] == "rebound"]
        for name in COEFFICIENTS:
            for key, value in coefficient_stats(rebounds[name].to_numpy(float)).items():
                row[f"{name}_{key}"] = value
        rows.append(row)
    return pd.DataFrame(rows)


def quantile_units(columns: list[str]) -> dict[str, str]:
    """Units of restitution_quantiles.csv's columns."""
    units: dict[str, str] = {}
    for col in columns:
        if col in CONDITION:
            units[col] = CONDITION[col][1]
            continue
        coeff = next((c for c in COEFFICIENTS if col.startswith(c + "_") and col[len(c) + 1:] in
                      ("n", "mean", "std", "ci95", *QUANTILES)), None)
        if coeff is None:
            units[col] = "-"
        else:
            units[col] = "-" if col.endswith("_n") else COEFFICIENTS[coeff][1]
    return units


def restitution(tables_dirs: list[Path], out: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Write restitution.csv and restitution_quantiles.csv (with their units) into ``out``."""
    if not tables_dirs:
        raise RestitutionError("no run given")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = restitution_table(tables_dirs)
    quantiles = quantile_table(table)
    units = {name: unit for name, (unit, _) in COLUMNS.items()}
    atomic_write_text(out / "restitution.units.json", json.dumps(units, indent=1) + "\n")
    atomic_write_text(out / "restitution.csv", table.to_csv(index=False))
    atomic_write_text(out / "restitution_quantiles.units.json",
                      json.dumps(quantile_units(list(quantiles.columns)), indent=1) + "\n")
    atomic_write_text(out / "restitution_quantiles.csv", quantiles.to_csv(index=False))
    log.info("wrote %s: %d runs, %d conditions", out, len(table), len(quantiles))
    return table, quantiles

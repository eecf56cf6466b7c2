"""Statistics over the realisations of an ensemble (:mod:`postproc.realisations`).

``postproc ensemble TABLES_DIR... --out DIR`` reads the tables of each realisation
(``results/<run>/tables``: summary.json, and crowns.parquet / sample.parquet where the scene's
analyses write them) and writes into DIR (``results/SCENE/ensemble``):

``realisations.csv``
    One row per realisation: ``realisation``, ``run``, ``deposit``, ``seed_prime``, ``x_offset_rm``,
    ``wall_time_s`` (the impact's) and every
    number of its summary.json, flattened to dotted names (``front_onset.speed``,
    ``projectile.outcome.restitution_normal``, ``crowns.c2.ke_peak_time`` for crown 2, ...);
    units in ``realisations.units.json``. The table to fit a stochastic model to.
``summary.json``
    Per number: ``n`` (realisations where it is defined: a normal restitution exists only for a
    rebound), ``mean``, ``std`` (ddof 1), ``ci95`` (half-width of the 95 % confidence interval of
    the mean, Student t with n - 1 degrees of freedom), ``q05``, ``q50``, ``q95``, ``min``, ``max``
    and ``n_for_5pct`` (realisations needed for a ci95 of 5 % of the mean at this spread); per
    text value (``projectile.outcome.class``): the count of each value. ``headline`` holds the
    numbers the README and the reproduction report quote.
``crowns.parquet``, ``sample.parquet``
    Long tables of the time series over realisations: ``[crown,] time, step_first, quantity, n,
    mean, std, q05, q50, q95`` (SI units of the realisations' columns, postproc/README.md). The
    realisations' dt differ slightly (a fraction of the Rayleigh time of each sample's smallest
    grain), so each is interpolated linearly onto the first realisation's times
    (``step_first``: its step numbers); a realisation that does not cover a time, or lacks the
    crown, is left out of that row's ``n``.

Memory holds one realisation's table and the statistics' matrices (realisations x rows per
quantity), never every table at once.
"""

from __future__ import annotations

import json
import logging
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from scipy import stats

from postproc.io.atomic import atomic_write, atomic_write_text
from postproc.layout import SUMMARY, table_path

log = logging.getLogger(__name__)

#: Quantiles of the series tables and of summary.json (the 5-95 % band and the median).
QUANTILES = {"q05": 0.05, "q50": 0.5, "q95": 0.95}
#: Confidence level of ``ci95``.
CONFIDENCE = 0.95
#: Relative half-width behind ``n_for_5pct``.
TARGET_RELATIVE_HALF_WIDTH = 0.05
#: Sections of summary.json that describe the run rather than measure it.
NOT_MEASURED = ("run", "units")
#: Numbers quoted by the README and the reproduction report, with their units.
HEADLINE: dict[str, str] = {
    "front_onset.speed": "m/s",
    "front_peak.speed": "m/s",
    "projectile.outcome.restitution_normal": "-",
    "projectile.outcome.restitution_energy": "-",
    "projectile.outcome.exit_angle_deg": "deg",
    "projectile.outcome.deflection_deg": "deg",
    "projectile.outcome.first_grain_offset_deg": "deg",
    "projectile.penetration": "m",
    "openings.raw": "-",
    "openings.real": "-",
    "openings.chatter_share": "-",
    "energy.w_friction_final": "J",
    "energy.max_excess": "-",
}
#: Keys of the series tables (not quantities).
SERIES_KEYS = ("crown", "step", "time", "step_first")
#: Columns of the crowns table that describe the crown, not the grains (same in every realisation).
CROWN_GEOMETRY = ("r_inner", "r_outer")


class EnsembleError(ValueError):
    """Realisations that cannot be put together (too few, missing tables)."""


# --------------------------------------------------------------------------- summary numbers

def flatten(summary: dict[str, Any]) -> dict[str, Any]:
    """Numbers and texts of a summary.json as ``dotted.name -> value``; the per-crown list
    ``crowns`` becomes ``crowns.c<k>.<field>``; lists of numbers and the run's description
    (:data:`NOT_MEASURED`) are left out."""
    out: dict[str, Any] = {}

    def walk(node: Any, prefix: str) -> None:
        if isinstance(node, dict):
            for key, value in node.items():
                walk(value, f"{prefix}{key}.")
        elif isinstance(node, bool):
            out[prefix[:-1]] = int(node)
        elif isinstance(node, (int, float, str)) or node is None:
            out[prefix[:-1]] = node

    for section, value in summary.items():
        if section in NOT_MEASURED:
            continue
        if section == "crowns" and isinstance(value, list):
            for row in value:
                k = row.get("crown")
                walk({key: v for key, v in row.items() if key != "crown"}, f"crowns.c{k}.")
            continue
        walk(value, f"{section}.")
    return out


def units_of(summary: dict[str, Any]) -> dict[str, str]:
    """Units of the flattened names, from summary.json's ``units`` section."""
    units: dict[str, str] = {}
    for section, fields in (summary.get("units") or {}).items():
        if not isinstance(fields, dict):
            continue
        if section == "crowns[]":
            for key, unit in fields.items():
                units[f"crowns.*.{key}"] = unit
            continue
        for key, unit in fields.items():
            units[f"{section}.{key}"] = unit
    return units


def unit_of(name: str, units: dict[str, str]) -> str:
    """Unit of a flattened name ('' when summary.json gives none)."""
    if name.endswith(("ke_onset_time", "ke_peak_time")):
        return "s"
    if name in HEADLINE:
        return HEADLINE[name]
    if name.startswith("crowns.c"):
        return units.get("crowns.*." + name.split(".", 2)[2], "")
    return units.get(name, "")


def t_quantile(n: int) -> float:
    """Two-sided Student t quantile of :data:`CONFIDENCE` for a mean of ``n`` values (nan if n < 2)."""
    return float(stats.t.ppf(0.5 + CONFIDENCE / 2, n - 1)) if n >= 2 else math.nan


def number_stats(values: np.ndarray) -> dict[str, float | int | None]:
    """Statistics of one number over realisations (NaN = undefined in that realisation).

    Parameters
    ----------
    values : ndarray, shape (n_realisations,)
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = int(v.size)
    out: dict[str, float | int | None] = {"n": n}
    if n == 0:
        return out | {k: None for k in ("mean", "std", "ci95", *QUANTILES, "min", "max", "n_for_5pct")}
    mean = float(v.mean())
    std = float(v.std(ddof=1)) if n > 1 else math.nan
    ci = t_quantile(n) * std / math.sqrt(n) if n > 1 else math.nan
    out |= {"mean": mean, "std": std, "ci95": ci}
    out |= {k: float(np.quantile(v, q)) for k, q in QUANTILES.items()}
    out |= {"min": float(v.min()), "max": float(v.max()), "n_for_5pct": realisations_needed(mean, std)}
    return {k: (None if isinstance(x, float) and not math.isfinite(x) else x) for k, x in out.items()}


def realisations_needed(mean: float, std: float, relative: float = TARGET_RELATIVE_HALF_WIDTH) -> int | None:
    """Smallest n whose 95 % confidence half-width t(n-1) std / sqrt(n) is at most ``relative``
    x |mean| (None for a zero mean or an unknown spread)."""
    if not (math.isfinite(std) and math.isfinite(mean)) or mean == 0:
        return None
    target = relative * abs(mean)
    if std == 0:
        return 2
    n = max(2, math.ceil((1.96 * std / target) ** 2))
    while t_quantile(n) * std / math.sqrt(n) > target:
        n += 1
    return n


def summary_stats(rows: pd.DataFrame, units: dict[str, str]) -> dict[str, Any]:
    """The ensemble's summary.json from :func:`realisation_rows`'s table."""
    numbers, texts = {}, {}
    for name in rows.columns:
        if name in ("realisation", "run", "deposit", "seed_prime"):
            continue
        col = rows[name]
        if col.map(lambda x: isinstance(x, str)).any():
            texts[name] = {str(k): int(v) for k, v in col.dropna().astype(str).value_counts().sort_index().items()}
        else:
            numbers[name] = number_stats(pd.to_numeric(col, errors="coerce").to_numpy(dtype=float))
            numbers[name]["unit"] = unit_of(name, units)
    headline = {name: numbers[name] for name in HEADLINE if name in numbers}
    return {"n_realisations": int(len(rows)), "confidence": CONFIDENCE, "headline": headline,
            "counts": texts, "numbers": numbers}


# --------------------------------------------------------------------------- realisations

def read_realisation(tables_dir: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(summary, description)`` of one realisation's tables folder; the description holds
    ``run``, ``realisation``, ``deposit`` (its folder: the sample's hash), ``seed_prime`` (the
    deposit's LIGGGHTS seed), ``x_offset_rm`` and ``wall_time_s`` from the run.json files."""
    tables_dir = Path(tables_dir)
    path = tables_dir / SUMMARY
    if not path.is_file():
        raise EnsembleError(f"{path}: no summary.json (the realisation is not analysed)")
    summary = json.loads(path.read_text())
    run = summary.get("run") or {}
    name = str(run.get("scene_name") or tables_dir.parent)
    desc: dict[str, Any] = {"run": name, "realisation": _realisation_index(name)}
    impact = tables_dir.parent / "impact"
    info = _json(impact / "run.json")
    params = info.get("params", {})
    # the deck's DEPOSIT: relative to the impact folder (postproc checkpoint writes it so)
    deposit = (impact / str(params.get("DEPOSIT", ""))).parent if params.get("DEPOSIT") else Path()
    desc["deposit"] = deposit.name or None
    desc["seed_prime"] = _json(deposit / "run.json").get("params", {}).get("SEED") if deposit.name else None
    desc["x_offset_rm"] = params.get("X_OFFSET_RM")
    # the impact's own wall time (live: LIGGGHTS and the analyses; files: LIGGGHTS alone)
    desc["wall_time_s"] = info.get("live_wall_time_s", info.get("wall_time_s"))
    return summary, desc


def _json(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text()) if path.is_file() else {}


def peak_numbers(tables_dir: Path) -> dict[str, float]:
    """The KE onset and peak times of each crown from the realisation's peaks table (per step in
    the live mode): ``crowns.c<k>.ke_onset_time`` and ``crowns.c<k>.ke_peak_time``."""
    path = Path(tables_dir) / "peaks.parquet"  # the ke_peaks analysis' table
    if not path.is_file():
        return {}
    peaks = pd.read_parquet(path, columns=["crown", "ke_onset_time", "ke_peak_time"])
    return {f"crowns.c{int(row.crown)}.{name}": float(getattr(row, name))
            for row in peaks.itertuples() for name in ("ke_onset_time", "ke_peak_time")}


def _realisation_index(name: str) -> int | None:
    last = Path(name).name
    return int(last[2:]) if last.startswith("r=") and last[2:].isdigit() else None


def realisation_rows(tables_dirs: list[Path]) -> tuple[pd.DataFrame, dict[str, str]]:
    """One row per realisation (its description and flattened summary) and the units."""
    rows, units = [], {}
    for d in tables_dirs:
        summary, desc = read_realisation(d)
        rows.append(desc | flatten(summary) | peak_numbers(Path(d)))
        units = units or units_of(summary)
    frame = pd.DataFrame(rows)
    return frame.sort_values(["realisation", "run"], na_position="last").reset_index(drop=True), units


# --------------------------------------------------------------------------- time series

def _grid(paths: list[Path], by_crown: bool) -> pd.DataFrame:
    """The rows of the statistics: the first realisation's ``[crown,] time`` (its steps)."""
    keys = ["crown", "step", "time"] if by_crown else ["step", "time"]
    grid = pd.read_parquet(paths[0], columns=keys).drop_duplicates(subset=keys[:-2] + ["time"])
    return grid.sort_values(keys[:-2] + ["time"]).reset_index(drop=True).rename(columns={"step": "step_first"})


def _resampled(frame: pd.DataFrame, grid: pd.DataFrame, name: str, by_crown: bool) -> np.ndarray:
    """Column ``name`` of one realisation on the grid's times: linear between its own rows,
    NaN outside its time range (or where it lacks the crown)."""
    out = np.full(len(grid), np.nan)
    groups = grid.groupby("crown").indices if by_crown else {None: np.arange(len(grid))}
    own = frame.groupby("crown") if by_crown else None
    for crown, at in groups.items():
        if by_crown:
            if crown not in own.groups:
                continue
            rows = own.get_group(crown)
        else:
            rows = frame
        rows = rows.sort_values("time")
        t = rows["time"].to_numpy(dtype=float)
        y = pd.to_numeric(rows[name], errors="coerce").to_numpy(dtype=float)
        want = grid["time"].to_numpy(dtype=float)[at]
        inside = (want >= t[0] - 1e-12 * abs(t[0])) & (want <= t[-1] + 1e-12 * abs(t[-1]))
        out[at[inside]] = np.interp(want[inside], t, y)
    return out


def series_stats(paths: list[Path], by_crown: bool) -> pd.DataFrame:
    """Long table of statistics over realisations, one row per grid time (and crown) and quantity.

    The realisations' time steps differ (dt is a fraction of the Rayleigh time of each sample's
    smallest grain), so their rows do not fall at the same times: each is interpolated
    linearly onto the first realisation's times (``step_first`` keeps its step numbers), and
    left out (``n``) where it does not cover a time.

    Parameters
    ----------
    paths : list of Path
        The same table (crowns.parquet or sample.parquet) of every realisation.
    by_crown : bool
        Whether the table has a ``crown`` column (the crowns table).
    """
    grid = _grid(paths, by_crown)
    keys = ["crown", "step", "time"] if by_crown else ["step", "time"]
    names = [c for c in pq.read_schema(paths[0]).names if c not in SERIES_KEYS and c not in CROWN_GEOMETRY]
    matrices = {name: np.full((len(paths), len(grid)), np.nan) for name in names}
    for i, p in enumerate(paths):
        # one realisation at a time: memory is one table plus the statistics' matrices
        frame = pd.read_parquet(p, columns=[*keys, *names])
        for name in names:
            matrices[name][i] = _resampled(frame, grid, name, by_crown)
    return pd.concat([_column_stats(grid, name, m) for name, m in matrices.items()], ignore_index=True)


def _column_stats(union: pd.DataFrame, name: str, matrix: np.ndarray) -> pd.DataFrame:
    """Rows ``union`` x one quantity: n, mean, std, quantiles over the realisations (axis 0)."""
    n = np.isfinite(matrix).sum(axis=0)
    # a row no realisation has is NaN by design: silence numpy's all-NaN-slice warnings
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(matrix, axis=0)
        std = np.where(n > 1, np.nanstd(matrix, axis=0, ddof=1), np.nan)
        qs = {k: np.nanquantile(matrix, q, axis=0) for k, q in QUANTILES.items()}
    out = union.copy()
    out["quantity"] = name
    out["n"] = n.astype(np.int64)
    out["mean"], out["std"] = mean, std
    for k, v in qs.items():
        out[k] = v
    return out


# --------------------------------------------------------------------------- the command

def ensemble(tables_dirs: list[Path], out: Path) -> dict[str, Any]:
    """Write the ensemble's tables (module docstring) into ``out``; returns its summary.

    Raises
    ------
    EnsembleError
        With fewer than two realisations, or realisations that are not one ensemble.
    """
    tables_dirs = [Path(d) for d in tables_dirs]
    if len(tables_dirs) < 2:
        raise EnsembleError(f"an ensemble needs at least two realisations, got {len(tables_dirs)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows, units = realisation_rows(tables_dirs)
    for name, by_crown in (("crowns", True), ("sample", False)):
        paths = [table_path(d, name) for d in tables_dirs]
        have = [p.is_file() for p in paths]
        if not any(have):
            continue
        if not all(have):
            missing = [str(p) for p, h in zip(paths, have) if not h]
            raise EnsembleError(f"{missing[0]}: missing, while other realisations have a {name} table")
        table = series_stats(paths, by_crown)
        atomic_write(table_path(out, name), lambda tmp, t=table: t.to_parquet(tmp, index=False))
        log.info("wrote %s (%d rows)", table_path(out, name), len(table))
    flat_units = {c: unit_of(c, units) for c in rows.columns if c not in ("run",)}
    flat_units |= {"realisation": "-", "deposit": "-", "seed_prime": "-", "x_offset_rm": "Rm", "wall_time_s": "s"}
    atomic_write_text(out / "realisations.csv", rows.to_csv(index=False))
    atomic_write_text(out / "realisations.units.json", json.dumps(flat_units, indent=1, sort_keys=True) + "\n")
    summary = summary_stats(rows, units)
    first = json.loads((tables_dirs[0] / SUMMARY).read_text()).get("run") or {}
    summary["crown_width_rm"] = first.get("crown_width_rm")
    summary["name"] = out.parent.name if out.name == "ensemble" else out.name
    described = ["realisation", "run", "deposit", "seed_prime", "x_offset_rm", "wall_time_s"]
    summary["realisations"] = json.loads(rows[described].to_json(orient="records"))
    # summary.json last: its presence marks a complete ensemble folder
    atomic_write_text(out / SUMMARY, json.dumps(summary, indent=1, allow_nan=False) + "\n")
    return summary

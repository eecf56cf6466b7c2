"""Accuracy-cost study (issue 6), report: the errors of each variant against its family's
reference, its costs, the table, the Pareto figure and docs/accuracy.md.

    python workflows/scripts/accuracy_report.py MANIFEST --out DIR [--docs docs]

(the ``accuracy_report`` rule of ``workflows/rules/accuracy.smk``). The planning (variants,
references, deck variables) is ``accuracy_plan.py`` beside this file.

Metrics (:func:`metric_errors`), each a relative error ``|v - r| / |r|`` against the
reference unless said otherwise:

* ``ke_peak_time``, ``ke_peak``: max over the crowns present in both runs with at least
  ``min_crown_grains`` grains (max over time of ``n_particles``, in both runs) of the error of
  ``summary.json`` ``crowns[k].ke_peak_time`` / ``ke_peak``;
* ``front_speed``: ``front.speed``;
* ``openings``, ``weak_to_strong``, ``strong_to_weak``: last row per crown of
  ``crowns.parquet`` ``openings_cum`` / ``weak_to_strong_cum`` / ``strong_to_weak_cum``, max
  over the crowns present in both whose reference count is at least ``min_count``;
* ``openings_stop_time``: ``crowns[k].openings_stop_time``, max over the crowns present in
  both whose reference openings count is at least ``min_count``;
* ``restitution``: ``projectile.outcome.restitution_normal`` (defined for a rebound only);
* ``energy_excess``: ``energy.max_excess`` of the variant itself, an absolute number (the
  largest relative energy surplus, <= 0 physically), not compared with the reference.

A metric the reference lacks (None) is NaN for every variant of the family; a metric the
variant lacks while the reference has it is +inf (a failure). These relative errors are the
*deterministic* comparison, on seed 1 (:func:`build_table`). With ``realisations`` > 1 the
verdicts are paired equivalence tests against the reference's seed-to-seed spread
(``accuracy_stats.py``, :func:`build_ensemble_table`), on the same metrics' values.

Costs come from Snakemake ``benchmark:`` files (wall ``s``, ``cpu_time``, ``max_rss``) of seed
1's impact and analyse jobs (medians over its repeats; the other seeds, timed once, are in the
``*_s_seeds`` columns) and from the sizes of seed 1's dumps.
"""
from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))  # accuracy_plan, however this is started

# the paired test against the spread
from accuracy_stats import (  # noqa: E402
    DIFFERENT,
    INDISTINGUISHABLE,
    UNDECIDED,
    metric_verdicts,
    run_numbers,
)

# DEFAULTS and load_study are re-exported: the study is one module to its callers and tests
from accuracy_plan import DEFAULTS, FAMILIES, _fmt, load_study, run_key, value_label  # noqa: E402, F401

log = logging.getLogger(__name__)

METRICS = ("ke_peak_time", "ke_peak", "front_speed", "openings", "weak_to_strong", "strong_to_weak",
           "openings_stop_time", "restitution", "energy_excess")
#: Metrics grouped for the Pareto panels.
METRIC_GROUPS = {
    "KE peak (time, value)": ("ke_peak_time", "ke_peak"),
    "front speed": ("front_speed",),
    "event counts (openings, transfers)": ("openings", "weak_to_strong", "strong_to_weak"),
    "openings stop time": ("openings_stop_time",),
    "projectile restitution": ("restitution",),
    "energy excess (absolute)": ("energy_excess",),
}
#: Per-contact event metrics: chaotic (they diverge between trajectories that differ at all).
EVENT_METRICS = ("openings", "weak_to_strong", "strong_to_weak", "openings_stop_time")
_COUNTS = {"openings": "openings_cum", "weak_to_strong": "weak_to_strong_cum",
           "strong_to_weak": "strong_to_weak_cum"}


# --------------------------------------------------------------------------- metrics

def rel_error(value: Any, ref: Any) -> float:
    """``|value - ref| / |ref|``; NaN when the reference is missing, inf when only the value is."""
    if ref is None or not math.isfinite(float(ref)):
        return math.nan
    if value is None or not math.isfinite(float(value)):
        return math.inf
    ref, value = float(ref), float(value)
    if ref == 0.0:
        return 0.0 if value == 0.0 else math.inf
    return abs(value - ref) / abs(ref)


def _max_or_nan(errors: Sequence[float]) -> float:
    return float(max(errors)) if len(errors) else math.nan


def crown_grains(crowns: pd.DataFrame) -> pd.Series:
    """Largest number of grains each crown holds over the run (crown -> count)."""
    return crowns.groupby("crown")["n_particles"].max()


def final_counts(crowns: pd.DataFrame) -> pd.DataFrame:
    """Last row (largest step) of each crown: its cumulative event counts (index = crown)."""
    cols = [c for c in _COUNTS.values() if c in crowns]
    return crowns.sort_values("step").groupby("crown")[cols].last()


def _by_crown(summary: Mapping[str, Any]) -> dict[int, dict[str, Any]]:
    return {int(c["crown"]): c for c in summary.get("crowns", [])}


def metric_errors(var: Mapping[str, Any], ref: Mapping[str, Any], var_crowns: pd.DataFrame,
                  ref_crowns: pd.DataFrame, min_crown_grains: int, min_count: int) -> dict[str, float]:
    """Errors of one variant against its reference (module docstring for the definitions).

    Parameters
    ----------
    var, ref : dict
        ``summary.json`` of the variant and of the reference.
    var_crowns, ref_crowns : pandas.DataFrame
        Their ``crowns.parquet`` tables (``crown``, ``step``, ``n_particles`` and the
        ``*_cum`` event columns).
    """
    vc, rc = _by_crown(var), _by_crown(ref)
    vg, rg = crown_grains(var_crowns), crown_grains(ref_crowns)
    peaked = [k for k in sorted(set(vc) & set(rc))
              if vg.get(k, 0) >= min_crown_grains and rg.get(k, 0) >= min_crown_grains]
    out = {m: _max_or_nan([rel_error(vc[k].get(m), rc[k].get(m)) for k in peaked])
           for m in ("ke_peak_time", "ke_peak")}
    out["front_speed"] = rel_error(var.get("front", {}).get("speed"), ref.get("front", {}).get("speed"))
    vf, rf = final_counts(var_crowns), final_counts(ref_crowns)
    for name, col in _COUNTS.items():
        if col not in rf:
            out[name] = math.nan
            continue
        ks = [k for k in rf.index if rf.at[k, col] >= min_count and k in vf.index]
        out[name] = _max_or_nan([rel_error(vf[col].get(k), rf.at[k, col]) if col in vf else math.inf
                                 for k in ks])
    if "openings_cum" in rf:
        ks = [k for k in rf.index if rf.at[k, "openings_cum"] >= min_count and k in rc and k in vc]
        out["openings_stop_time"] = _max_or_nan(
            [rel_error(vc.get(k, {}).get("openings_stop_time"), rc[k].get("openings_stop_time")) for k in ks])
    else:
        out["openings_stop_time"] = math.nan
    out["restitution"] = rel_error(_restitution(var), _restitution(ref))
    excess = var.get("energy", {}).get("max_excess")
    out["energy_excess"] = math.inf if excess is None else float(excess)
    return out


def _restitution(summary: Mapping[str, Any]) -> float | None:
    """The projectile outcome's normal restitution (None unless it rebounds)."""
    return ((summary.get("projectile") or {}).get("outcome") or {}).get("restitution_normal")


def worst(errors: Mapping[str, float]) -> tuple[str | None, float]:
    """The largest error (energy_excess counted by its value); NaN metrics are skipped."""
    items = [(m, errors[m]) for m in METRICS if m in errors and not math.isnan(errors[m])]
    if not items:
        return None, math.nan
    return max(items, key=lambda kv: kv[1])


def within(errors: Mapping[str, float], tolerance: float, metrics: Sequence[str] = METRICS) -> bool:
    """Every defined metric within ``tolerance`` (the energy excess as an absolute bound)."""
    return all(math.isnan(errors[m]) or errors[m] <= tolerance for m in metrics if m in errors)


# --------------------------------------------------------------------------- costs

def read_benchmark(path: Path) -> dict[str, float]:
    """Wall ``s`` and ``cpu_time`` (s, medians over the repeats) and ``max_rss`` (MB, max) of a
    Snakemake benchmark file (NaN if absent), and the number of repeats ``n``."""
    path = Path(path)
    if not path.is_file():
        return {"s": math.nan, "cpu_time": math.nan, "max_rss": math.nan, "n": 0}
    rows = pd.read_csv(path, sep="\t")

    def col(key: str) -> pd.Series:
        return pd.to_numeric(rows[key], errors="coerce") if key in rows else pd.Series([math.nan])

    return {"s": float(col("s").median()), "cpu_time": float(col("cpu_time").median()),
            "max_rss": float(col("max_rss").max()), "n": int(len(rows))}


def read_cpu(path: Path) -> dict[str, float]:
    """``runs/KEY/cpu_{impact,analyse}.txt``: one line ``wall user sys`` [s] per timed execution
    (bash's ``time``, children included); the medians of the wall time and of user + sys, and the
    number of lines ``n`` (NaN, 0 if absent)."""
    path = Path(path)
    rows = []
    if path.is_file():
        for line in path.read_text().splitlines():
            parts = line.split()
            if len(parts) == 3:
                try:
                    rows.append([float(x) for x in parts])
                except ValueError:
                    continue
    if not rows:
        return {"wall": math.nan, "cpu": math.nan, "n": 0}
    arr = np.array(rows)
    return {"wall": float(np.median(arr[:, 0])), "cpu": float(np.median(arr[:, 1] + arr[:, 2])), "n": len(rows)}


def setting_costs(out: Path, variant: Mapping[str, Any]) -> dict[str, float]:
    """Costs of one setting, seed 1's: wall times the medians over its ``timing_repeats``
    repetitions (Snakemake benchmark), CPU times (user + sys of the job, children included)
    from ``cpu_*.txt`` when it was recorded (else the benchmark's sampled ``cpu_time``), RSS the
    max; for information the medians of the wall and CPU times over every seed
    (``*_s_seeds``, ``*_cpu_s_seeds``). A live run's analyses are inside its impact job."""
    per = []
    for k in variant.get("seeds", [1]):
        run_dir = Path(out) / "runs" / run_key(variant["key"], k)
        imp = read_benchmark(run_dir / "benchmark_impact.tsv")
        ana = read_benchmark(run_dir / "benchmark_analyse.tsv")
        for bench, name in ((imp, "impact"), (ana, "analyse")):
            cpu = read_cpu(run_dir / f"cpu_{name}.txt")
            if cpu["n"]:
                bench["cpu_time"] = cpu["cpu"]
        if variant.get("live"):
            ana = {"s": 0.0, "cpu_time": 0.0, "max_rss": 0.0, "n": imp["n"]}
        per.append((k, imp, ana))
    _, imp, ana = next((p for p in per if p[0] == 1), per[0])

    def med(rows: list[dict[str, float]], key: str) -> float:
        vals = [r[key] for r in rows if math.isfinite(r[key])]
        return float(np.median(vals)) if vals else math.nan

    return {"liggghts_s": imp["s"], "liggghts_cpu_s": imp["cpu_time"], "liggghts_max_rss_mb": imp["max_rss"],
            "analyse_s": ana["s"], "analyse_cpu_s": ana["cpu_time"], "analyse_max_rss_mb": ana["max_rss"],
            "timing_repeats": imp["n"], "liggghts_s_seeds": med([p[1] for p in per], "s"),
            "analyse_s_seeds": med([p[2] for p in per], "s"),
            "liggghts_cpu_s_seeds": med([p[1] for p in per], "cpu_time"),
            "analyse_cpu_s_seeds": med([p[2] for p in per], "cpu_time"),
            "timed_seeds": int(sum(p[1]["n"] > 0 for p in per))}


def dump_bytes(impact_dir: Path) -> int:
    """Bytes of the dumps a run wrote (particles, contacts, final, projectile.txt)."""
    impact_dir = Path(impact_dir)
    files = [*impact_dir.glob("*.dump"), impact_dir / "projectile.txt"]
    return int(sum(f.stat().st_size for f in files if f.is_file()))


# --------------------------------------------------------------------------- table and report

def build_table(manifest: Mapping[str, Any], root: Path = Path(".")) -> pd.DataFrame:
    """One row per (family, variant): parameters, every metric error on seed 1 (the
    deterministic comparison), every cost (:func:`setting_costs`)."""
    out = Path(root) / manifest["out"]
    cache: dict[str, tuple[dict, pd.DataFrame]] = {}

    def load(key: str) -> tuple[dict, pd.DataFrame]:
        if key not in cache:
            tables = out / "runs" / key / "tables"
            summary = json.loads((tables / "summary.json").read_text())
            cache[key] = (summary, pd.read_parquet(tables / "crowns.parquet"))
        return cache[key]

    rows = []
    for v in manifest["variants"]:
        summary, crowns = load(run_key(v["key"], 1))
        ref_summary, ref_crowns = load(run_key(v["reference_key"], 1))
        errors = metric_errors(summary, ref_summary, crowns, ref_crowns,
                               manifest["min_crown_grains"], manifest["min_count"])
        run_dir = out / "runs" / run_key(v["key"], 1)
        run = json.loads((run_dir / "impact" / "run.json").read_text())
        s = v["setting"]
        worst_metric, worst_error = worst(errors)
        smooth = {m: e for m, e in errors.items() if m not in EVENT_METRICS}
        worst_metric_ne, worst_error_ne = worst(smooth)
        row = {"family": v["family"], "variant": value_label(v["family"], v["value"]),
               "is_reference": bool(v["is_reference"]), "run": v["key"], "reference": v["reference_key"],
               "dt_fraction": s["dt_fraction"], "dump_every": s["dump_every"], "g_scale": s["g_scale"],
               "length_rm": s["size_rm"][0], "depth_rm": s["size_rm"][1],
               "dt": float(run.get("dt", math.nan)),
               **{f"err_{m}": errors[m] for m in METRICS if m != "energy_excess"},
               "energy_excess": errors["energy_excess"],
               "worst_metric": worst_metric, "worst_error": worst_error,
               "within_tolerance": within(errors, manifest["tolerance"]),
               "worst_metric_no_events": worst_metric_ne, "worst_error_no_events": worst_error_ne,
               "within_tolerance_no_events": within(smooth, manifest["tolerance"]),
               **setting_costs(out, v), "dump_bytes": dump_bytes(run_dir / "impact")}
        row["total_s"] = row["liggghts_s"] + row["analyse_s"]
        row["total_cpu_s"] = row["liggghts_cpu_s"] + row["analyse_cpu_s"]
        dep = manifest.get("deposits", {}).get(run_key(v["key"], 1))
        row["deposit"] = dep
        row["deposit_s"] = read_benchmark(out / "deposits" / dep / "benchmark.tsv")["s"] if dep else math.nan
        rows.append(row)
    table = pd.DataFrame(rows)
    # the cost is CPU time (user + sys, LIGGGHTS + analyse): on a shared machine a job's wall time
    # depends on the others' load and its priority; the wall times stay in the table
    ref_total = table[table["is_reference"]].set_index("family")["total_cpu_s"]
    table["speedup_vs_reference"] = table["family"].map(ref_total) / table["total_cpu_s"]
    return table


# --------------------------------------------------------------------------- against the spread

#: Metric names of the verdict tables.
METRIC_NAMES = {"ke_peak_time": "KE peak t", "ke_peak": "KE peak", "front_speed": "front c",
                "openings": "openings", "weak_to_strong": "w->s", "strong_to_weak": "s->w",
                "openings_stop_time": "open. stop t", "restitution": "restit.", "energy_excess": "energy excess"}


def ensemble_variants(manifest: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The non-reference variants run on more than one seed: those the paired test judges."""
    return [v for v in manifest["variants"] if not v["is_reference"] and len(v.get("seeds", [1])) > 1]


def build_ensemble_table(manifest: Mapping[str, Any], root: Path = Path(".")) -> pd.DataFrame:
    """One row per (ensemble variant, metric): the paired test of ``accuracy_stats.py`` over the
    seeds the variant and its reference share (n pairs, mean difference and its 95 % CI, the
    reference's seed-to-seed spread, paired t-test p, verdict; the crown shown for a per-crown
    metric is the one nearest to failing)."""
    out = Path(root) / manifest["out"]
    cache: dict[str, dict[str, Any] | None] = {}

    def numbers(key: str) -> dict[str, Any] | None:
        if key not in cache:
            tables = out / "runs" / key / "tables"
            if (tables / "summary.json").is_file() and (tables / "crowns.parquet").is_file():
                cache[key] = run_numbers(json.loads((tables / "summary.json").read_text()),
                                         pd.read_parquet(tables / "crowns.parquet"))
            else:
                log.warning("%s: no tables; seed left out", tables)
                cache[key] = None
        return cache[key]

    rows = []
    for v in ensemble_variants(manifest):
        ref = next(r for r in manifest["variants"] if r["family"] == v["family"] and r["is_reference"])
        planned = [k for k in v["seeds"] if k in ref["seeds"]]
        # a seed whose tables are missing (a study still running) is left out, and counted
        seeds = [k for k in planned if numbers(run_key(v["key"], k)) and numbers(run_key(ref["key"], k))]
        results = metric_verdicts([numbers(run_key(v["key"], k)) for k in seeds],
                                  [numbers(run_key(ref["key"], k)) for k in seeds],
                                  manifest["min_crown_grains"], manifest["min_count"])
        for metric, res in results.items():
            rows.append({"family": v["family"], "variant": value_label(v["family"], v["value"]),
                         "reference": value_label(ref["family"], ref["value"]), "metric": metric,
                         "seeds": len(seeds), "seeds_planned": len(planned), **{k: res.get(k) for k in (
                             "crown", "n", "n_ref", "ref_mean", "ref_std", "mean_diff", "ci_low", "ci_high",
                             "half", "margin", "ratio", "p_value", "verdict")}})
    return pd.DataFrame(rows)


def verdict_table(ens: pd.DataFrame, table: pd.DataFrame) -> pd.DataFrame:
    """One row per ensemble variant: its verdict on every metric (``all``: indistinguishable on
    every metric with a verdict; ``smooth``: the same without :data:`EVENT_METRICS`), the metrics
    it fails and those without a verdict, and its costs from ``table``."""
    if ens.empty:
        return pd.DataFrame()
    costs = table.set_index(["family", "variant"])
    rows = []
    for (family, variant), g in ens.groupby(["family", "variant"], sort=False):
        verdicts = dict(zip(g["metric"], g["verdict"]))
        failed = [m for m in METRICS if verdicts.get(m) == DIFFERENT]
        undecided = [m for m in METRICS if verdicts.get(m) == UNDECIDED]
        c = costs.loc[(family, variant)]
        rows.append({"family": family, "variant": variant, **{f"verdict_{m}": verdicts.get(m) for m in METRICS},
                     "indistinguishable": not failed,
                     "indistinguishable_no_events": not [m for m in failed if m not in EVENT_METRICS],
                     "failed": ",".join(failed), "undecided": ",".join(undecided),
                     "worst_ratio": float(g["ratio"].max(skipna=True)) if g["ratio"].notna().any() else math.nan,
                     "seeds": int(g["seeds"].iloc[0]), "total_s": float(c["total_s"]),
                     "cpu_s": float(c["total_cpu_s"]),
                     "reference_cpu_s": float(c["total_cpu_s"] * c["speedup_vs_reference"]),
                     "speedup_vs_reference": float(c["speedup_vs_reference"]),
                     **{k: c[k] for k in ("dt_fraction", "dump_every", "g_scale", "length_rm", "depth_rm")}})
    return pd.DataFrame(rows)


def _rel(x: float, ref: float) -> str:
    """``x`` as a percentage of |ref| (absolute when ref is 0 or undefined)."""
    if x is None or not math.isfinite(x):
        return "n/a"
    if ref is None or not math.isfinite(ref) or ref == 0:
        return f"{x:.2g} (abs.)"
    return f"{100 * x / abs(ref):+.2g} %"


def ensemble_markdown(ens: pd.DataFrame) -> str:
    """The long verdict table: per variant and metric the paired test's numbers, in % of the
    reference ensemble's mean."""
    heads = ["family", "variant", "metric", "crown", "n", "mean diff", "95 % CI of the diff",
             "ref. spread s_ref", "paired t p", "(abs(mean)+half)/s_ref", "verdict"]
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for r in ens.itertuples():
        crown = "" if r.crown is None or (isinstance(r.crown, float) and math.isnan(r.crown)) else f"{int(r.crown)}"
        ci = "n/a" if not math.isfinite(r.half) else f"[{_rel(r.ci_low, r.ref_mean)}, {_rel(r.ci_high, r.ref_mean)}]"
        p = "n/a" if not math.isfinite(r.p_value) else f"{r.p_value:.2g}"
        ratio = "n/a" if not math.isfinite(r.ratio) else f"{r.ratio:.2g}"
        verdict = {DIFFERENT: f"**{DIFFERENT}**", UNDECIDED: "n/a (n < 2)"}.get(r.verdict, r.verdict)
        spread = _rel(r.ref_std, r.ref_mean).lstrip("+")
        lines.append("| " + " | ".join([r.family, r.variant, METRIC_NAMES[r.metric], crown, f"{r.n}",
                                         _rel(r.mean_diff, r.ref_mean), ci, spread, p, ratio, verdict]) + " |")
    return "\n".join(lines) + "\n"


def verdict_markdown(verdicts: pd.DataFrame) -> str:
    """The compact verdict matrix: variant x metric, with costs."""
    sym = {INDISTINGUISHABLE: "yes", DIFFERENT: "**no**", UNDECIDED: "n/a", None: ""}
    heads = ["family", "variant", *(METRIC_NAMES[m] for m in METRICS), "all", "CPU [s]", "ref. CPU [s]",
             "speed-up"]
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for r in verdicts.itertuples():
        cells = [r.family, r.variant, *(sym.get(getattr(r, f"verdict_{m}"), "") for m in METRICS),
                 "yes" if r.indistinguishable else "**no**", f"{r.cpu_s:.1f}", f"{r.reference_cpu_s:.1f}",
                 f"{r.speedup_vs_reference:.2f}x"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def indistinguishable_sentence(verdicts: pd.DataFrame, events: bool = True) -> str:
    """The cheapest setting statistically indistinguishable from its family's finest on every
    metric (``events=False``: on every metric but :data:`EVENT_METRICS`), in numbers."""
    if verdicts.empty:
        return "No family was run on more than one seed: no verdict against the spread."
    col = "indistinguishable" if events else "indistinguishable_no_events"
    what = "every metric" if events else "every metric but the event counts and the openings stop time"
    lo, hi = int(verdicts["seeds"].min()), int(verdicts["seeds"].max())
    n_seeds = f"{lo}" if lo == hi else f"{lo} to {hi}"

    def numbers(r: Any) -> str:
        extra = f"; no verdict (fewer than 2 pairs) on {r.undecided.replace(',', ', ')}" if r.undecided else ""
        return (f"{r.family} = {r.variant} ({_setting_text(r)}), {r.cpu_s:.1f} s of CPU time (LIGGGHTS + "
                f"post-processing) against {r.reference_cpu_s:.1f} s for its family's finest: "
                f"{r.speedup_vs_reference:.1f}x faster{extra}.")

    ok = verdicts[verdicts[col].astype(bool)]
    head = f"Over {n_seeds} paired seeds, "
    if len(ok):
        r = next(ok.sort_values("cpu_s").itertuples())
        verb, whose = ("is", "its") if len(ok) == 1 else ("are", "their")
        return (f"{head}{len(ok)} of the {len(verdicts)} settings tested {verb} statistically indistinguishable "
                f"from {whose} family's finest on {what}; the cheapest is {numbers(r)}")
    def counted(failed: str) -> list[str]:
        return [m for m in failed.split(",") if m and (events or m not in EVENT_METRICS)]

    key = verdicts.assign(n_failed=verdicts["failed"].map(lambda f: len(counted(f))))
    r = next(key.sort_values(["n_failed", "worst_ratio", "cpu_s"]).itertuples())
    return (f"{head}none of the {len(verdicts)} settings tested is statistically indistinguishable from its "
            f"family's finest on {what}; the closest, different on {', '.join(counted(r.failed))} only, is "
            f"{numbers(r)}")


def _pct(x: float) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if math.isinf(x):
        return "missing"
    return f"{100 * x:.2g} %" if abs(x) < 0.01 else f"{100 * x:.1f} %"


def markdown_table(table: pd.DataFrame) -> str:
    """The table for people: errors in %, costs in s and MB."""
    heads = ["family", "variant", "dt [s]", "KE peak t", "KE peak", "front c", "openings",
             "w->s", "s->w", "open. stop t", "restit.", "energy excess", "within", "LIGGGHTS [s]",
             "analyse [s]", "CPU [s]", "dumps [MB]", "RSS [MB]", "speed-up"]
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for r in table.itertuples():
        variant = f"**{r.variant}** (ref.)" if r.is_reference else r.variant
        cells = [r.family, variant, f"{r.dt:.3g}", *(_pct(getattr(r, f"err_{m}")) for m in
                 ("ke_peak_time", "ke_peak", "front_speed", "openings", "weak_to_strong", "strong_to_weak",
                  "openings_stop_time", "restitution")),
                 f"{r.energy_excess:.2g}", "yes" if r.within_tolerance else "no",
                 f"{r.liggghts_s:.1f}", f"{r.analyse_s:.1f}", f"{r.liggghts_cpu_s + r.analyse_cpu_s:.1f}",
                 f"{r.dump_bytes / 1e6:.1f}", f"{max(r.liggghts_max_rss_mb, r.analyse_max_rss_mb):.0f}",
                 f"{r.speedup_vs_reference:.2f}x"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _setting_text(r: Any) -> str:
    return (f"dt = {r.dt_fraction:g} t_R, dumps every {r.dump_every:g} steps, G x{r.g_scale:g}, "
            f"{r.length_rm:g} x {r.depth_rm:g} Rm")


def cheapest_sentence(table: pd.DataFrame, tolerance: float, events: bool = True) -> str:
    """Which non-reference setting is cheapest within ``tolerance`` on every metric, in numbers
    (``events=False``: on every metric but the per-contact event ones, :data:`EVENT_METRICS`)."""
    sfx = "" if events else "_no_events"
    what = "every metric" if events else "every metric but the event counts and the openings stop time"
    cands = table[~table["is_reference"]]
    tol = f"{100 * tolerance:g} %"
    ok = cands[cands[f"within_tolerance{sfx}"].astype(bool)]
    refs = table[table["is_reference"]].set_index("family")

    def numbers(r: Any) -> str:
        ref = refs.loc[r.family]
        return (f"{r.family} = {r.variant} ({_setting_text(r)}): worst error "
                f"{_pct(getattr(r, f'worst_error{sfx}'))} ({getattr(r, f'worst_metric{sfx}')}), "
                f"{r.total_cpu_s:.1f} s of CPU time (LIGGGHTS + post-processing) against {ref.total_cpu_s:.1f} s "
                f"for its reference ({r.family} = {ref.variant}), {r.speedup_vs_reference:.1f}x faster.")

    if len(ok):
        r = next(ok.sort_values("total_cpu_s").itertuples())
        verb = "stays" if len(ok) == 1 else "stay"
        return (f"Of the {len(cands)} non-reference variants, {len(ok)} {verb} within {tol} of their "
                f"family's reference on {what}; the cheapest is {numbers(r)}")
    valid = cands[cands[f"worst_error{sfx}"].notna()]
    if not len(valid):
        return f"No non-reference variant has a defined error: nothing to compare within {tol}."
    r = next(valid.sort_values([f"worst_error{sfx}", "total_cpu_s"]).itertuples())
    return (f"None of the {len(cands)} non-reference variants stays within {tol} of its family's "
            f"reference on {what}; the closest is {numbers(r)}")


def pareto_figure(table: pd.DataFrame, path: Path, tolerance: float, dpi: int = 110) -> Path:
    """Error vs CPU time (LIGGGHTS + analyse), one log-log panel per metric group."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    from postproc.io.atomic import atomic_write

    floor = 1e-6
    fig, axes = plt.subplots(2, 3, figsize=(12, 7), sharex=True)
    markers = dict(zip(FAMILIES, "osD^"))
    cands = table[~table["is_reference"]]
    for ax, (title, metrics) in zip(axes.flat, METRIC_GROUPS.items()):
        for family, g in cands.groupby("family", sort=False):
            cols = [f"err_{m}" if m != "energy_excess" else m for m in metrics]
            err = g[cols].replace(np.inf, np.nan).abs().max(axis=1, skipna=True)
            ok = err.notna()
            ax.scatter(g["total_cpu_s"][ok], np.maximum(err[ok], floor), marker=markers.get(family, "o"),
                       label=family)
            for x, y, lab in zip(g["total_cpu_s"][ok], np.maximum(err[ok], floor), g["variant"][ok]):
                ax.annotate(lab, (x, y), fontsize=6, xytext=(2, 2), textcoords="offset points")
        ax.axhline(tolerance, color="grey", lw=0.8, ls="--")
        _log_cost_axes(ax, title)
    for ax in axes[-1]:
        ax.set_xlabel("CPU time, LIGGGHTS + analyse [s]")
    for ax in axes[:, 0]:
        ax.set_ylabel("error vs reference")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"accuracy vs cost (dashed: {100 * tolerance:g} %; errors below {floor:g} drawn at it)",
                 fontsize=10)
    fig.tight_layout()
    try:
        atomic_write(Path(path), lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))
    finally:
        plt.close(fig)
    return Path(path)


def _log_cost_axes(ax, title: str) -> None:
    """Log-log axes of an error-against-cost panel, the cost axis labelled 1, 2, 5 per decade."""
    import matplotlib.ticker

    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="major", lw=0.3)
    ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x:g}"))
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())


def spread_figure(ens: pd.DataFrame, verdicts: pd.DataFrame, path: Path, dpi: int = 110) -> Path:
    """(|mean d| + 95 % half-width) / s_ref vs CPU time, one log-log panel per metric group: a
    setting is indistinguishable on a group when its marker is at or below the line at 1."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    from postproc.io.atomic import atomic_write

    floor = 1e-3
    fig, axes = plt.subplots(2, 3, figsize=(12, 7), sharex=True)
    markers = dict(zip(FAMILIES, "osD^"))
    cost = verdicts.set_index(["family", "variant"])["cpu_s"] if not verdicts.empty else pd.Series(dtype=float)
    for ax, (title, metrics) in zip(axes.flat, METRIC_GROUPS.items()):
        part = ens[ens["metric"].isin(metrics)] if not ens.empty else ens
        for family, g in (part.groupby("family", sort=False) if not part.empty else []):
            worst_ratio = g.groupby("variant", sort=False)["ratio"].max()
            worst_ratio = worst_ratio[worst_ratio.notna()]
            xs = [cost.loc[(family, v)] for v in worst_ratio.index]
            ys = np.clip(worst_ratio.replace(np.inf, np.nan).fillna(1e6).to_numpy(), floor, None)
            ax.scatter(xs, ys, marker=markers.get(family, "o"), label=family)
            for x, y, lab in zip(xs, ys, worst_ratio.index):
                ax.annotate(lab, (x, y), fontsize=6, xytext=(2, 2), textcoords="offset points")
        ax.axhline(1.0, color="grey", lw=0.8, ls="--")
        _log_cost_axes(ax, title.replace(" (absolute)", ""))
    for ax in axes[-1]:
        ax.set_xlabel("CPU time, LIGGGHTS + analyse [s] (seed 1)")
    for ax in axes[:, 0]:
        ax.set_ylabel("(|mean d| + 95 % half-width) / s_ref")
    if axes.flat[0].get_legend_handles_labels()[0]:
        axes.flat[0].legend(fontsize=7)
    fig.suptitle("paired difference against the reference's seed-to-seed spread (dashed: 1; at or below it: "
                 f"indistinguishable; below {floor:g} drawn at it)", fontsize=10)
    fig.tight_layout()
    try:
        atomic_write(Path(path), lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))
    finally:
        plt.close(fig)
    return Path(path)


def _seed_count(verdicts: pd.DataFrame, manifest: Mapping[str, Any]) -> str:
    """The seeds the verdicts rest on: the planned number, or 'k to N of the planned P'."""
    planned = int(manifest.get("realisations", 1))
    if verdicts.empty:
        return f"{planned}"
    lo, hi = int(verdicts["seeds"].min()), int(verdicts["seeds"].max())
    if lo == hi == planned:
        return f"{planned}"
    return f"{lo}{'' if lo == hi else f' to {hi}'} (of the {planned} planned)"


def summary_text(table: pd.DataFrame, ens: pd.DataFrame, manifest: Mapping[str, Any], png_name: str) -> str:
    """docs/accuracy_summary.md, quoted by the README: the verdicts against the spread in brief."""
    verdicts = verdict_table(ens, table)
    return f"""<!-- generated by `python workflows/scripts/accuracy_report.py {manifest['out']}/manifest.json
     --docs docs` (workflows/rules/accuracy.smk); do not edit by hand -->

Scene `{manifest['scene']}`, t_end = {manifest['t_end']:g} s; each family's members against its finest member
(smallest dt, real G, largest sample) on the same {_seed_count(verdicts, manifest)} sample seeds. A setting
is *indistinguishable* on a metric when the 95 % confidence interval of its mean paired difference from the
finest lies within +- one seed-to-seed standard deviation of the finest's ensemble (an equivalence test whose
margin is the natural variability; conservative with few seeds).

**{indistinguishable_sentence(verdicts)}**

{indistinguishable_sentence(verdicts, events=False)}

{verdict_markdown(verdicts) if not verdicts.empty else ""}
The paired tests (mean difference, its interval, the spread, p), the deterministic seed-1 table
(relative errors, the dump family) and the costs are in `docs/accuracy.md`.
"""


def reference_facts(manifest: Mapping[str, Any], root: Path = Path(".")) -> dict[str, float]:
    """Numbers the docs quote, over every seed of the references: the earliest openings stop
    time of their crowns as a fraction of t_end, the projectile outcome's normal restitution
    (range) and how many reference runs rebound at all."""
    out = Path(root) / manifest["out"]
    stops, rest, runs = [], [], 0
    keys = sorted({run_key(v["key"], k) for v in manifest["variants"] if v["is_reference"]
                   for k in v.get("seeds", [1])})
    for key in keys:
        path = out / "runs" / key / "tables" / "summary.json"
        if not path.is_file():
            continue
        summary = json.loads(path.read_text())
        runs += 1
        stops += [c["openings_stop_time"] for c in summary.get("crowns", []) if c.get("openings_stop_time")]
        r = _restitution(summary)
        if r is not None:
            rest.append(r)
    return {"stop_fraction_min": min(stops) / manifest["t_end"] if stops else math.nan,
            "restitution_min": min(rest) if rest else math.nan,
            "restitution_max": max(rest) if rest else math.nan,
            "rebounds": len(rest), "reference_runs": runs}


def deposit_costs(manifest: Mapping[str, Any], root: Path = Path(".")) -> dict[float, float]:
    """Wall time of a deposit per G factor: the median over its seeds."""
    out = Path(root) / manifest["out"]
    by_g: dict[float, list[float]] = {}
    for v in manifest["variants"]:
        for k in v.get("seeds", [1]):
            dep = manifest.get("deposits", {}).get(run_key(v["key"], k))
            if dep:
                by_g.setdefault(float(v["setting"]["g_scale"]), []).append(dep)
    costs = {}
    for g, deps in by_g.items():
        times = [read_benchmark(out / "deposits" / d / "benchmark.tsv")["s"] for d in sorted(set(deps))]
        times = [t for t in times if math.isfinite(t)]
        costs[g] = float(np.median(times)) if times else math.nan
    return costs


TEST_TEXT = """A setting is **indistinguishable** from its family's finest on a metric when the 95 %
confidence interval of the mean paired difference lies inside +- one seed-to-seed standard deviation of
the reference ensemble on that metric. Member and reference run on the same seeds (seed k: the same
deposit and impact point), so the differences d_k = v_k - r_k hold the effect of the setting, not of the
sample; the interval is mean(d) +- t(0.975, n - 1) std(d) / sqrt(n) (Student t). This is an equivalence
test (two one-sided tests at 2.5 % each) whose margin is the natural variability: a setting whose error
is inside what a new sample changes anyway cannot be told from the finest by any study of this impact.
The burden is on showing equivalence, so the test is conservative at small n (t(0.975, n - 1) / sqrt(n)
is 1.24 for 5 pairs, 0.72 for 10): "different" may mean too few seeds, "indistinguishable" does not. The
paired t-test p (H0: no mean difference) is given for information only; a large p is not equivalence.
Per-crown metrics are tested crown by crown and pass only if every crown passes (intersection-union);
the table shows the crown nearest to failing. Numbers a seed does not define (a normal restitution needs
a rebound; crowns with too few grains or events) are compared over the seeds where both runs define
them (n); fewer than 2 pairs give no verdict (n/a), which does not count against the setting. Differences
and spreads are in % of the reference ensemble's mean (absolute when that mean is 0)."""


LIVE_NOTE = ("The dump family ran on seed 1 only: live, its members are one trajectory analysed at every "
             "step, so a comparison between them is exact and the seed adds nothing (its table is the "
             "deterministic one below).")


def docs_text(table: pd.DataFrame, manifest: Mapping[str, Any], png_name: str,
              facts: Mapping[str, float] | None = None, ens: pd.DataFrame | None = None,
              dep_costs: Mapping[float, float] | None = None) -> str:
    """docs/accuracy.md: generated, not hand-edited."""
    facts = facts or {}
    ens = pd.DataFrame() if ens is None else ens
    verdicts = verdict_table(ens, table)
    deposits = ", ".join(f"G x{g:g} {t:.0f} s" for g, t in sorted((dep_costs or {}).items()))
    stop = facts.get("stop_fraction_min", math.nan)
    repeats = int(manifest.get("timing_repeats", 1))
    live_family = any(v.get("live") for v in manifest["variants"] if v["family"] == "dump_every")
    ens_families = sorted({v["family"] for v in ensemble_variants(manifest)}, key=FAMILIES.index)
    dump_note = ("The dump family runs in the live mode (`postproc live`): every step is analysed "
                 "whatever its interval, which sets only the table rows; events, KE peaks and the "
                 "spring source come from every step, so what it measures is what the tables store "
                 "(row-resolved metrics such as the openings stop time and the rebound frame), not "
                 "what is counted. Its costs include the analysis (inside the timed run)."
                 if live_family else
                 "The dump family changes only the sampling of one trajectory: there, events "
                 "between two frames are missed, and counts fall as dumps get sparser.")
    stop_note = (f"In the references every crown's `openings_stop_time` (99 % of its count at t_end) is at "
                 f"least {100 * stop:.0f} % of t_end = {manifest['t_end']:g} s: "
                 "the openings have not stopped "
                 f"by t_end, and this metric's small errors say little." if stop >= 0.8 else
                 f"`openings_stop_time` is the time at which a crown reaches 99 % of its count at t_end "
                 f"(earliest in the references: {100 * stop:.0f} % of t_end).")
    rest = (f" ({facts['restitution_min']:.3g} to {facts['restitution_max']:.3g} in the "
            f"{facts['rebounds']} of {facts['reference_runs']} reference runs where the projectile rebounds)"
            if math.isfinite(facts.get("restitution_min", math.nan)) else
            " (undefined: the projectile rebounds in no reference run)")
    d = manifest["defaults"]
    size = "x".join(_fmt(s) for s in d["size_rm"])
    hertz = manifest.get("dt_hertz_fraction")
    sampling = ("keep the defaults' dump interval in physical time, so their KE peaks fall on the same frames"
                if manifest.get("dump_fixed_time", True)
                else "dump every dump_every steps, so their sampling in time changes with dt")
    short = (f"**Reduced study**: t_end = {manifest['t_end']:g} s, not the paper's 3 s. "
             if manifest["t_end"] < 3 else "")
    if verdicts.empty:
        spread = ("## Verdicts against the seed-to-seed spread\n\nNo family was run on more than one seed "
                  "(`accuracy.realisations`): no verdict against the spread.\n")
    else:
        spread = f"""## Verdicts against the seed-to-seed spread

The {', '.join(ens_families)} families ran on {_seed_count(verdicts, manifest)} sample seeds each
(seed k = the scene's seed + k - 1, a deposit per G and seed; the size family trims seed k's full-size
deposit). A softer G is another packing: the G family's members share the reference's seed (the same
grains poured), not its deposit.
{LIVE_NOTE if live_family else ""}

{TEST_TEXT}

**{indistinguishable_sentence(verdicts)}**

{indistinguishable_sentence(verdicts, events=False)}

Verdict per metric ("yes": indistinguishable; costs as in the deterministic table):

{verdict_markdown(verdicts)}
![paired difference against the spread](accuracy_spread.png)

The paired tests:

{ensemble_markdown(ens)}"""
    return f"""# What accuracy costs in time

<!-- generated by `python workflows/scripts/accuracy_report.py {manifest['out']}/manifest.json --docs docs`
     (workflows/rules/accuracy.smk); do not edit by hand -->

{short}Scene `{manifest['scene']}` (20 m/s normal impact), every variant simulated for
{manifest['t_end']:g} s after release. One family is varied at a time, the others at the defaults
(dt = {_fmt(d['dt_fraction'])} t_R, dumps every {_fmt(d['dump_every'])} steps, G x{_fmt(d['g_scale'])},
{size} Rm). The reference of each family is its finest member with the others at the defaults
(smallest dt, densest dumps, the real G, the largest sample), so that each family's error is
its own and all its members share one deposit per seed (the G family needs one deposit per G and seed).
{f"The Hertz bound on dt is lifted to {hertz:g} t_H so that dt_fraction alone sets dt." if hertz else ""}

{spread}
## Deterministic comparison (seed 1)

Every family on seed 1, as a single trajectory. Errors are relative, |v - r| / |r|, against the family's
reference: KE-peak time and value are the max over the crowns with at least {manifest['min_crown_grains']}
grains in both runs; event counts (openings, weak->strong, strong->weak, final cumulative values per crown)
and the openings stop time are the max over the crowns whose reference count is at least
{manifest['min_count']}; the energy excess is the variant's own `energy.max_excess` (absolute); "within" is
within {100 * manifest['tolerance']:g} % on every metric.

{cheapest_sentence(table, manifest['tolerance'])}

{cheapest_sentence(table, manifest['tolerance'], events=False)}

{markdown_table(table)}
![error vs CPU time, seed 1]({png_name})

Reading the tables:

* DEM granular flows are chaotic: a different dt (or G, or sample) gives a different sequence
  of contacts, so per-contact event counts (openings, transfers) diverge between such variants
  even when the energy propagation agrees; on one seed their errors are the divergence of two equally
  valid trajectories, not a convergence error, and no setting stays within {100 * manifest['tolerance']:g} %
  on them. Against the spread the question is whether that divergence is larger than what a new sample
  changes. {dump_note}
* The dt and G families {sampling}.
  In the files mode a KE-peak time is known to one dump interval: at {_fmt(d['dump_every'])} steps that is a
  large part of the few-ms peak times of the inner crowns, and its seed-to-seed spread can be one frame.
* Per-crown errors are the max over crowns, often set by an outer, low-energy crown; the
  projectile's normal restitution (`projectile.outcome`) is small{rest}, so a small change in it is a large
  relative error.
* {stop_note}
* `energy excess` is the largest (e_total - e_input) / e_input of the variant (0 at release, so
  0 means no surplus ever); in the deterministic table it is absolute, not relative to the reference.
* Costs (both tables) are seed 1's. The speed-up is the ratio of CPU times, reference / variant, of
  LIGGGHTS + `postproc analyse` (user + sys of each job with its children, bash's `time`, medians over
  {repeats} repetition(s)): the study ran on a 2-core machine shared with other studies, at a lower
  priority than theirs, so a job's wall time measured mostly the others' load (the "LIGGGHTS [s]" and
  "analyse [s]" wall times are in the table, and the other seeds' medians in the `*_seeds` columns of
  accuracy.csv); a 1-rank run's CPU time is what it would take on a free core. A live run's CPU time
  includes its analysis workers. RSS is the larger peak; "dumps" is what seed 1's run wrote (particles,
  contacts, projectile). The deposits are not counted in the rows (one per G and seed, shared by the
  other families; one rank each, two at a time; median wall time over seeds): {deposits}.
"""


def write_report(manifest_path: Path, out: Path, docs: Path | None = None,
                 root: Path = Path(".")) -> dict[str, Path]:
    """accuracy.csv (seed 1), accuracy_ensemble.csv (paired tests), accuracy_verdicts.csv,
    accuracy.md, pareto.png (seed 1), spread.png (against the spread) in ``out``; with ``docs``
    also docs/accuracy.md, docs/accuracy_summary.md (quoted by the README) and their figures."""
    from postproc.io.atomic import atomic_write_text

    manifest = json.loads(Path(manifest_path).read_text())
    table = build_table(manifest, root)
    ens = build_ensemble_table(manifest, root)
    verdicts = verdict_table(ens, table)
    out = Path(out)
    written = {}
    atomic_write_text(out / "accuracy.csv", table.to_csv(index=False))
    written["csv"] = out / "accuracy.csv"
    atomic_write_text(out / "accuracy_ensemble.csv", ens.to_csv(index=False))
    written["ensemble_csv"] = out / "accuracy_ensemble.csv"
    atomic_write_text(out / "accuracy_verdicts.csv", verdicts.to_csv(index=False))
    written["verdicts_csv"] = out / "accuracy_verdicts.csv"
    md = (f"# Accuracy study: {manifest['scene']}, t_end {manifest['t_end']:g} s\n\n"
          f"{indistinguishable_sentence(verdicts)}\n\n"
          + (f"{verdict_markdown(verdicts)}\n{ensemble_markdown(ens)}\n" if not verdicts.empty else "")
          + f"Seed 1: {cheapest_sentence(table, manifest['tolerance'])}\n\n"
          f"{cheapest_sentence(table, manifest['tolerance'], events=False)}\n\n{markdown_table(table)}")
    atomic_write_text(out / "accuracy.md", md)
    written["md"] = out / "accuracy.md"
    written["png"] = pareto_figure(table, out / "pareto.png", manifest["tolerance"])
    written["spread_png"] = spread_figure(ens, verdicts, out / "spread.png")
    if docs is not None:
        docs = Path(docs)
        written["docs_png"] = pareto_figure(table, docs / "accuracy_pareto.png", manifest["tolerance"],
                                            dpi=80)
        written["docs_spread_png"] = spread_figure(ens, verdicts, docs / "accuracy_spread.png", dpi=80)
        atomic_write_text(docs / "accuracy.md", docs_text(table, manifest, "accuracy_pareto.png",
                                                           reference_facts(manifest, root), ens,
                                                           deposit_costs(manifest, root)))
        written["docs_md"] = docs / "accuracy.md"
        atomic_write_text(docs / "accuracy_summary.md", summary_text(table, ens, manifest, "accuracy_spread.png"))
        written["docs_summary"] = docs / "accuracy_summary.md"
    return written


def main(argv: list[str] | None = None) -> int:
    """accuracy.csv, accuracy.md, pareto.png in --out (and --docs/accuracy.md + png)."""
    p = argparse.ArgumentParser(prog="accuracy_report.py", description=main.__doc__)
    p.add_argument("manifest", help="manifest.json written by workflows/rules/accuracy.smk")
    p.add_argument("--out", required=True, help="folder of accuracy.csv, accuracy.md, pareto.png")
    p.add_argument("--docs", help="also write DOCS/accuracy.md, accuracy_summary.md and their figures")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    written = write_report(Path(args.manifest), Path(args.out), Path(args.docs) if args.docs else None)
    for path in written.values():
        log.info("wrote %s", path)
    return 0


if __name__ == "__main__":
    sys.exit(main())

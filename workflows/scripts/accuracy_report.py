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
* ``restitution``: ``projectile.restitution_normal``;
* ``energy_excess``: ``energy.max_excess`` of the variant itself, an absolute number (the
  largest relative energy surplus, <= 0 physically), not compared with the reference.

A metric the reference lacks (None) is NaN for every variant of the family; a metric the
variant lacks while the reference has it is +inf (a failure). Costs come from Snakemake
``benchmark:`` files (wall ``s``, ``cpu_time``, ``max_rss``) of the impact and analyse jobs
and from the sizes of the dumps.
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

# DEFAULTS and load_study are re-exported: the study is one module to its callers and tests
from accuracy_plan import DEFAULTS, FAMILIES, _fmt, load_study, value_label  # noqa: E402, F401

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
    out["restitution"] = rel_error(var.get("projectile", {}).get("restitution_normal"),
                                   ref.get("projectile", {}).get("restitution_normal"))
    excess = var.get("energy", {}).get("max_excess")
    out["energy_excess"] = math.inf if excess is None else float(excess)
    return out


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


def dump_bytes(impact_dir: Path) -> int:
    """Bytes of the dumps a run wrote (particles, contacts, final, projectile.txt)."""
    impact_dir = Path(impact_dir)
    files = [*impact_dir.glob("*.dump"), impact_dir / "projectile.txt"]
    return int(sum(f.stat().st_size for f in files if f.is_file()))


# --------------------------------------------------------------------------- table and report

def build_table(manifest: Mapping[str, Any], root: Path = Path(".")) -> pd.DataFrame:
    """One row per (family, variant): parameters, every metric error, every cost."""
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
        summary, crowns = load(v["key"])
        ref_summary, ref_crowns = load(v["reference_key"])
        errors = metric_errors(summary, ref_summary, crowns, ref_crowns,
                               manifest["min_crown_grains"], manifest["min_count"])
        run_dir = out / "runs" / v["key"]
        run = json.loads((run_dir / "impact" / "run.json").read_text())
        imp = read_benchmark(run_dir / "benchmark_impact.tsv")
        ana = read_benchmark(run_dir / "benchmark_analyse.tsv")
        if v.get("live"):  # postproc live: the analyses run inside the timed impact job
            ana = {"s": 0.0, "cpu_time": 0.0, "max_rss": 0.0, "n": imp["n"]}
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
               "liggghts_s": imp["s"], "liggghts_cpu_s": imp["cpu_time"],
               "liggghts_max_rss_mb": imp["max_rss"],
               "analyse_s": ana["s"], "analyse_cpu_s": ana["cpu_time"], "analyse_max_rss_mb": ana["max_rss"],
               "timing_repeats": imp["n"], "dump_bytes": dump_bytes(run_dir / "impact")}
        row["total_s"] = row["liggghts_s"] + row["analyse_s"]
        dep = manifest.get("deposits", {}).get(v["key"])
        row["deposit"] = dep
        row["deposit_s"] = read_benchmark(out / "deposits" / dep / "benchmark.tsv")["s"] if dep else math.nan
        rows.append(row)
    table = pd.DataFrame(rows)
    ref_total = table[table["is_reference"]].set_index("family")["total_s"]
    table["speedup_vs_reference"] = table["family"].map(ref_total) / table["total_s"]
    return table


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
                f"{r.total_s:.1f} s of LIGGGHTS + post-processing against {ref.total_s:.1f} s for its "
                f"reference ({r.family} = {ref.variant}), {r.speedup_vs_reference:.1f}x faster.")

    if len(ok):
        r = next(ok.sort_values("total_s").itertuples())
        verb = "stays" if len(ok) == 1 else "stay"
        return (f"Of the {len(cands)} non-reference variants, {len(ok)} {verb} within {tol} of their "
                f"family's reference on {what}; the cheapest is {numbers(r)}")
    valid = cands[cands[f"worst_error{sfx}"].notna()]
    if not len(valid):
        return f"No non-reference variant has a defined error: nothing to compare within {tol}."
    r = next(valid.sort_values([f"worst_error{sfx}", "total_s"]).itertuples())
    return (f"None of the {len(cands)} non-reference variants stays within {tol} of its family's "
            f"reference on {what}; the closest is {numbers(r)}")


def pareto_figure(table: pd.DataFrame, path: Path, tolerance: float, dpi: int = 110) -> Path:
    """Error vs wall time (LIGGGHTS + analyse), one log-log panel per metric group."""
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
            ax.scatter(g["total_s"][ok], np.maximum(err[ok], floor), marker=markers.get(family, "o"),
                       label=family)
            for x, y, lab in zip(g["total_s"][ok], np.maximum(err[ok], floor), g["variant"][ok]):
                ax.annotate(lab, (x, y), fontsize=6, xytext=(2, 2), textcoords="offset points")
        ax.axhline(tolerance, color="grey", lw=0.8, ls="--")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(title, fontsize=9)
        ax.grid(True, which="major", lw=0.3)
        ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x:g}"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    for ax in axes[-1]:
        ax.set_xlabel("wall time, LIGGGHTS + analyse [s]")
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


def reference_facts(manifest: Mapping[str, Any], root: Path = Path(".")) -> dict[str, float]:
    """Numbers the docs quote: the earliest openings stop time of the references' crowns as a
    fraction of t_end, and the projectile's normal restitution in the references."""
    out = Path(root) / manifest["out"]
    stops, rest = [], []
    for key in sorted({v["reference_key"] for v in manifest["variants"]}):
        summary = json.loads((out / "runs" / key / "tables" / "summary.json").read_text())
        stops += [c["openings_stop_time"] for c in summary.get("crowns", []) if c.get("openings_stop_time")]
        r = summary.get("projectile", {}).get("restitution_normal")
        if r is not None:
            rest.append(r)
    return {"stop_fraction_min": min(stops) / manifest["t_end"] if stops else math.nan,
            "restitution_min": min(rest) if rest else math.nan,
            "restitution_max": max(rest) if rest else math.nan}


def docs_text(table: pd.DataFrame, manifest: Mapping[str, Any], png_name: str,
              facts: Mapping[str, float] | None = None) -> str:
    """docs/accuracy.md: generated, not hand-edited."""
    facts = facts or {}
    deps = table.drop_duplicates("deposit").dropna(subset=["deposit"])
    deposits = ", ".join(f"G x{r.g_scale:g} {r.deposit_s:.0f} s"
                         for r in deps.sort_values("g_scale").itertuples())
    stop = facts.get("stop_fraction_min", math.nan)
    live_family = any(v.get("live") for v in manifest["variants"] if v["family"] == "dump_every")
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
    rest = (f" ({facts['restitution_min']:.3g} to {facts['restitution_max']:.3g} in the references)"
            if math.isfinite(facts.get("restitution_min", math.nan)) else "")
    d = manifest["defaults"]
    size = "x".join(_fmt(s) for s in d["size_rm"])
    hertz = manifest.get("dt_hertz_fraction")
    sampling = ("keep the defaults' dump interval in physical time, so their KE peaks fall on the same frames"
                if manifest.get("dump_fixed_time", True)
                else "dump every dump_every steps, so their sampling in time changes with dt")
    short = (f"**Reduced study**: t_end = {manifest['t_end']:g} s, not the paper's 3 s. "
             if manifest["t_end"] < 3 else "")
    return f"""# What accuracy costs in time

<!-- generated by `python workflows/scripts/accuracy_report.py {manifest['out']}/manifest.json --docs docs`
     (workflows/rules/accuracy.smk); do not edit by hand -->

{short}Scene `{manifest['scene']}` (20 m/s normal impact), every variant simulated for
{manifest['t_end']:g} s after release. One family is varied at a time, the others at the defaults
(dt = {_fmt(d['dt_fraction'])} t_R, dumps every {_fmt(d['dump_every'])} steps, G x{_fmt(d['g_scale'])},
{size} Rm). The reference of each family is its finest member with the others at the defaults
(smallest dt, densest dumps, the real G, the largest sample), so that each family's error is
its own and all its members share one deposit (the G family needs one deposit per G).
{f"The Hertz bound on dt is lifted to {hertz:g} t_H so that dt_fraction alone sets dt." if hertz else ""}

Errors are relative, |v - r| / |r|, against the family's reference: KE-peak time and value are
the max over the crowns with at least {manifest['min_crown_grains']} grains in both runs; event counts
(openings, weak->strong, strong->weak, final cumulative values per crown) and the openings stop
time are the max over the crowns whose reference count is at least {manifest['min_count']};
the energy excess is the variant's own `energy.max_excess` (absolute). Costs are Snakemake
benchmark measurements on a shared 2-core machine (noisy; each timed job had both cores).

**{cheapest_sentence(table, manifest['tolerance'])}**

{cheapest_sentence(table, manifest['tolerance'], events=False)}

Reading the table:

* DEM granular flows are chaotic: a different dt (or G, or sample) gives a different sequence
  of contacts, so per-contact event counts (openings, transfers) diverge between such variants
  even when the energy propagation agrees; their errors are the divergence of two equally valid
  trajectories, not a convergence error. {dump_note}
* The dt and G families {sampling}.
  In the files mode a KE-peak time is known to one dump interval: at {_fmt(d['dump_every'])} steps that is a
  large part of the few-ms peak times of the inner crowns.
* Per-crown errors are the max over crowns, often set by an outer, low-energy crown; the
  projectile's normal restitution is small{rest}, so a small change in it is a large
  relative error.
* {stop_note}
* `energy excess` is the largest (e_total - e_input) / e_input of the variant (0 at release, so
  0 means no surplus ever); it is absolute, not relative to the reference.
* Costs: LIGGGHTS and `postproc analyse` wall times are medians over
  {int(table["timing_repeats"].max()) if "timing_repeats" in table else 1} repetition(s), CPU is
  their sum, RSS the larger peak; "dumps" is what the run wrote (particles, contacts, projectile).
  speed-up = reference wall time / variant wall time (LIGGGHTS + analyse). The deposits are
  not counted in the rows (one per G, shared by the other families): {deposits}.

{markdown_table(table)}
![error vs wall time]({png_name})
"""


def write_report(manifest_path: Path, out: Path, docs: Path | None = None,
                 root: Path = Path(".")) -> dict[str, Path]:
    """accuracy.csv, accuracy.md, pareto.png in ``out`` (and docs/accuracy.md + png)."""
    from postproc.io.atomic import atomic_write_text

    manifest = json.loads(Path(manifest_path).read_text())
    table = build_table(manifest, root)
    out = Path(out)
    written = {}
    atomic_write_text(out / "accuracy.csv", table.to_csv(index=False))
    written["csv"] = out / "accuracy.csv"
    md = (f"# Accuracy study: {manifest['scene']}, t_end {manifest['t_end']:g} s\n\n"
          f"{cheapest_sentence(table, manifest['tolerance'])}\n\n"
          f"{cheapest_sentence(table, manifest['tolerance'], events=False)}\n\n{markdown_table(table)}")
    atomic_write_text(out / "accuracy.md", md)
    written["md"] = out / "accuracy.md"
    written["png"] = pareto_figure(table, out / "pareto.png", manifest["tolerance"])
    if docs is not None:
        docs = Path(docs)
        written["docs_png"] = pareto_figure(table, docs / "accuracy_pareto.png", manifest["tolerance"],
                                            dpi=80)
        atomic_write_text(docs / "accuracy.md", docs_text(table, manifest, "accuracy_pareto.png",
                                                           reference_facts(manifest, root)))
        written["docs_md"] = docs / "accuracy.md"
    return written


def main(argv: list[str] | None = None) -> int:
    """accuracy.csv, accuracy.md, pareto.png in --out (and --docs/accuracy.md + png)."""
    p = argparse.ArgumentParser(prog="accuracy_report.py", description=main.__doc__)
    p.add_argument("manifest", help="manifest.json written by workflows/rules/accuracy.smk")
    p.add_argument("--out", required=True, help="folder of accuracy.csv, accuracy.md, pareto.png")
    p.add_argument("--docs", help="also write DOCS/accuracy.md and DOCS/accuracy_pareto.png")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    written = write_report(Path(args.manifest), Path(args.out), Path(args.docs) if args.docs else None)
    for path in written.values():
        log.info("wrote %s", path)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Accuracy-cost study (issue 6): what each numerical choice costs in time and in error.

The study (``accuracy:`` section of a workflow config, ``workflows/config/accuracy.yaml``,
rules in ``workflows/rules/accuracy.smk``) runs variants of one impact. Four families are
varied one at a time, the others staying at ``defaults``:

* ``dt_fraction``: dt as a fraction of the Rayleigh time (``DT_FRAC``);
* ``dump_every``: dump interval in steps (``DUMP_EVERY``);
* ``g_scale``: shear modulus factor, for the deposit *and* the impact (a softer deposit is a
  different deposit; the decks' Rayleigh rule rescales dt);
* ``size_rm``: ``[L, D]`` of the impact sample in Rm, trimmed from the same deposit (the
  impact deck keeps the grains inside L x D centred on the deposit).

The reference of a family is its finest member (smallest dt fraction, smallest dump interval,
largest G factor = the real material, largest sample) with the others at the defaults, so
each family's errors are its own, and every variant of a family shares the reference's
deposit wherever the family allows (all but ``g_scale``).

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

import copy
import json
import logging
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from postproc.scene import (SceneError, check_semantics, deposit_vars, impact_vars,
                            load_scene, validate_against_schema)

log = logging.getLogger(__name__)

FAMILIES = ("dt_fraction", "dump_every", "g_scale", "size_rm")
DEFAULTS: dict[str, Any] = {"dt_fraction": 0.1, "dump_every": 100, "g_scale": 1.0, "size_rm": [100, 50]}
#: How each family orders its members, finest first (the reference).
_FINEST = {
    "dt_fraction": lambda v: v,
    "dump_every": lambda v: v,
    "g_scale": lambda v: -v,
    "size_rm": lambda v: -v[0] * v[1],
}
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


# --------------------------------------------------------------------------- planning

@dataclass
class Variant:
    """One row of the study: a family member and the run that gives it."""

    family: str
    value: Any
    setting: dict[str, Any]
    key: str
    reference_key: str
    is_reference: bool


@dataclass
class Study:
    """The expanded ``accuracy:`` config."""

    scene_name: str
    out: str
    t_end: float
    dt_hertz_fraction: float | None
    defaults: dict[str, Any]
    variants: list[Variant]
    min_crown_grains: int = 20
    min_count: int = 100
    tolerance: float = 0.02
    docs: bool = False
    timing_repeats: int = 1
    dump_fixed_time: bool = True
    scenes: dict[str, dict[str, Any]] = field(default_factory=dict)  # run key -> scene

    @property
    def run_keys(self) -> list[str]:
        return sorted({v.key for v in self.variants})

    @property
    def deposit_keys(self) -> list[str]:
        return sorted({deposit_label(self.setting_of(k)) for k in self.run_keys})

    def setting_of(self, key: str) -> dict[str, Any]:
        return next(v.setting for v in self.variants if v.key == key)

    def impact_vars(self, key: str) -> dict[str, Any]:
        """Deck variables of one run (the Hertz bound of the study, no checkpoints)."""
        out = impact_vars(self.scenes[key])
        if self.dt_hertz_fraction is not None:
            out["DT_HERTZ_FRAC"] = self.dt_hertz_fraction
        out["CHECKPOINT"] = 0
        return out

    def deposit_vars(self, dep: str) -> dict[str, Any]:
        key = next(k for k in self.run_keys if deposit_label(self.setting_of(k)) == dep)
        return deposit_vars(self._deposit_scene(self.scenes[key]))

    def _deposit_scene(self, scene: dict[str, Any]) -> dict[str, Any]:
        dep = copy.deepcopy(scene)
        dep["sample"]["length_rm"], dep["sample"]["depth_rm"] = self.base_size
        return dep

    @property
    def base_size(self) -> list[float]:
        return list(self.defaults["size_rm"])

    def manifest(self) -> dict[str, Any]:
        """JSON-able description read by ``postproc accuracy``."""
        return {"scene": self.scene_name, "out": self.out, "t_end": self.t_end,
                "dt_hertz_fraction": self.dt_hertz_fraction, "defaults": self.defaults,
                "min_crown_grains": self.min_crown_grains, "min_count": self.min_count,
                "tolerance": self.tolerance, "dump_fixed_time": self.dump_fixed_time,
                "variants": [asdict(v) for v in self.variants],
                "deposits": {k: deposit_label(self.setting_of(k)) for k in self.run_keys}}


def _fmt(x: Any) -> str:
    return f"{x:g}" if isinstance(x, (int, float)) else str(x)


def run_label(setting: Mapping[str, Any]) -> str:
    """Folder name of a run: ``dt0.1_dump100_g1_100x50``."""
    size = "x".join(_fmt(s) for s in setting["size_rm"])
    return (f"dt{_fmt(setting['dt_fraction'])}_dump{_fmt(setting['dump_every'])}"
            f"_g{_fmt(setting['g_scale'])}_{size}")


def deposit_label(setting: Mapping[str, Any]) -> str:
    """Folder name of a deposit: only the shear modulus changes it (``g0.1``)."""
    return f"g{_fmt(setting['g_scale'])}"


def value_label(family: str, value: Any) -> str:
    if family == "size_rm":
        return "x".join(_fmt(s) for s in value)
    if family == "g_scale":
        return f"G x{_fmt(value)}"
    return _fmt(value)


def variant_scene(base: dict[str, Any], setting: Mapping[str, Any], t_end: float) -> dict[str, Any]:
    """The base scene with one study setting applied."""
    scene = copy.deepcopy(base)
    num = scene["numerics"]
    num["dt_fraction"] = float(setting["dt_fraction"])
    num["dump_every"] = int(setting["dump_every"])
    num["t_end"] = float(t_end)
    num["checkpoint_dt"] = min(num["checkpoint_dt"], 10 * float(t_end))
    scene["sample"]["material"]["shear_modulus"] = base["sample"]["material"]["shear_modulus"] * setting["g_scale"]
    scene["sample"]["length_rm"], scene["sample"]["depth_rm"] = (float(s) for s in setting["size_rm"])
    return scene


def _with_dump_time(defaults: Mapping[str, Any], family: str, value: Any, fixed_time: bool) -> dict[str, Any]:
    """``defaults`` with ``family = value``; with ``fixed_time``, the dt and G families keep the
    defaults' dump interval in physical time (dt ~ dt_fraction / sqrt(G) under the Rayleigh rule),
    so that their errors are integration errors, not a coarser or finer sampling in time."""
    setting = {**defaults, family: value}
    if fixed_time and family in ("dt_fraction", "g_scale"):
        ratio = (defaults["dt_fraction"] / setting["dt_fraction"]) * math.sqrt(setting["g_scale"] / defaults["g_scale"])
        setting["dump_every"] = max(1, int(round(defaults["dump_every"] * ratio)))
    return setting


def load_study(config: Mapping[str, Any], source: str = "config",
               scene_dir: Path = Path("workflows/scenes")) -> Study:
    """Validate the config (schema, then the study's own rules) and expand its variants.

    Raises
    ------
    SceneError
        One line naming ``source``, the key, the value and what is allowed.
    """
    # a study config alone (no scenes list) is valid; Snakemake merges it with default.yaml
    validate_against_schema({"scenes": "-", **config}, "config", source)
    if "accuracy" not in config:
        raise SceneError(f"{source}: accuracy: missing; use --configfile workflows/config/accuracy.yaml")
    acc = config["accuracy"]
    base = load_scene(scene_dir / f"{acc['scene']}.yaml")
    defaults = {**DEFAULTS, **(acc.get("defaults") or {})}
    base_size = defaults["size_rm"]
    variants: list[Variant] = []
    scenes: dict[str, dict[str, Any]] = {}
    for family, values in acc["families"].items():
        ref_value = sorted(values, key=_FINEST[family])[0]
        ref_setting = _with_dump_time(defaults, family, ref_value, acc.get("dump_fixed_time", True))
        for value in values:
            where = f"{source}: accuracy.families.{family}"
            if family == "size_rm" and (value[0] > base_size[0] or value[1] > base_size[1]):
                raise SceneError(f"{where} = {value!r}: must be at most the deposit's size "
                                 f"accuracy.defaults.size_rm = {base_size} (the impact trims the deposit)")
            setting = _with_dump_time(defaults, family, value, acc.get("dump_fixed_time", True))
            key = run_label(setting)
            if key not in scenes:
                scene = variant_scene(base, setting, acc["t_end"])
                check_semantics(scene, f"{where} ({value_label(family, value)})")
                scenes[key] = scene
            variants.append(Variant(family, value, setting, key, run_label(ref_setting), value == ref_value))
    return Study(acc["scene"], acc.get("out", "results/accuracy"), float(acc["t_end"]),
                 acc.get("dt_hertz_fraction"), defaults, variants,
                 int(acc.get("min_crown_grains", 20)), int(acc.get("min_count", 100)),
                 float(acc.get("tolerance", 0.02)), bool(acc.get("docs", False)),
                 int(acc.get("timing_repeats", 1)), bool(acc.get("dump_fixed_time", True)), scenes)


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
               "liggghts_s": imp["s"], "liggghts_cpu_s": imp["cpu_time"], "liggghts_max_rss_mb": imp["max_rss"],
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

    from postproc.tables import _atomic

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
        _atomic(Path(path), lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))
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
    deposits = ", ".join(f"G x{r.g_scale:g} {r.deposit_s:.0f} s" for r in deps.sort_values("g_scale").itertuples())
    stop = facts.get("stop_fraction_min", math.nan)
    stop_note = (f"In the references every crown's `openings_stop_time` (99 % of its count at t_end) is at "
                 f"least {100 * stop:.0f} % of t_end = {manifest['t_end']:g} s: the openings have not stopped "
                 f"by t_end, and this metric's small errors say little." if stop >= 0.8 else
                 f"`openings_stop_time` is the time at which a crown reaches 99 % of its count at t_end "
                 f"(earliest in the references: {100 * stop:.0f} % of t_end).")
    rest = (f" ({facts['restitution_min']:.3g} to {facts['restitution_max']:.3g} in the references)"
            if math.isfinite(facts.get("restitution_min", math.nan)) else "")
    d = manifest["defaults"]
    size = "x".join(_fmt(s) for s in d["size_rm"])
    hertz = manifest.get("dt_hertz_fraction")
    short = (f"**Reduced study**: t_end = {manifest['t_end']:g} s, not the paper's 3 s. "
             if manifest["t_end"] < 3 else "")
    return f"""# What accuracy costs in time

<!-- generated by `postproc accuracy {manifest['out']}/manifest.json --docs docs`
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
  trajectories, not a convergence error. The dump family changes only the sampling of one
  trajectory: there, events between two frames are missed, and counts fall as dumps get sparser.
* The dt and G families {"keep the defaults' dump interval in physical time, so their KE peaks fall on the same frames" if manifest.get("dump_fixed_time", True) else "dump every dump_every steps, so their sampling in time changes with dt"}.
  A KE-peak time is known to one dump interval: at {_fmt(d['dump_every'])} steps that is a large part of
  the few-ms peak times of the inner crowns, which the dump family shows.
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
    from postproc.io.runinfo import atomic_write_text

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
        written["docs_png"] = pareto_figure(table, docs / "accuracy_pareto.png", manifest["tolerance"], dpi=80)
        atomic_write_text(docs / "accuracy.md", docs_text(table, manifest, "accuracy_pareto.png",
                                                           reference_facts(manifest, root)))
        written["docs_md"] = docs / "accuracy.md"
    return written


# --------------------------------------------------------------------------- workflow helpers

def workflow_study(config: Mapping[str, Any]) -> Study | None:
    """The study of a Snakemake config (None without an ``accuracy`` section); a bad config
    stops the workflow with one line on stderr, as workflows/rules/common.smk does."""
    import sys

    if "accuracy" not in config:
        return None
    try:
        return load_study(config, "accuracy config (--configfile)")
    except SceneError as exc:
        sys.stderr.write(f"Error in the workflow input: {exc}\n")
        sys.exit(1)


def report_outputs(study: Study | None) -> list[str]:
    """Files of the report rule: the study's tables and figure, and the docs if asked."""
    if study is None:
        return []
    outs = [f"{study.out}/accuracy.csv", f"{study.out}/accuracy.md", f"{study.out}/pareto.png"]
    if study.docs:
        outs += ["docs/accuracy.md", "docs/accuracy_pareto.png"]
    return outs

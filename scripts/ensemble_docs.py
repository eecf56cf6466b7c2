"""docs/ensemble.md and its figures from an ensemble folder (results/SCENE/ensemble): the headline
numbers with their spread, the projectile's outcomes, what an ensemble costs, and the figures
(mean and 5-95 % band). Numbers come from the ensemble's tables and the realisations' run.json
files, never typed in.

    .venv/bin/python scripts/ensemble_docs.py results/paper-ensemble/ensemble [--docs docs]
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from pathlib import Path

import pandas as pd

#: (summary name, text, unit, scale) of the headline table
ROWS = [
    ("front_onset.speed", "KE front speed, from onsets (10 % of the peak)", "m/s", 1.0),
    ("front_peak.speed", "KE front speed, from peaks", "m/s", 1.0),
    ("projectile.outcome.exit_angle_deg", "projectile's direction at its first exit from contact, from the "
     "vertical", "deg", 1.0),
    ("projectile.outcome.restitution_normal", "normal restitution (rebounds only)", "-", 1.0),
    ("projectile.outcome.restitution_energy", "energy restitution (rebounds only)", "-", 1.0),
    ("projectile.outcome.first_grain_offset_deg", "first grain touched, off the vertical", "deg", 1.0),
    ("projectile.penetration", "projectile penetration", "mm", 1e3),
    ("openings.raw", "openings, whole sample (raw)", "-", 1.0),
    ("openings.real", "openings, whole sample (gap > 0.01 Rm)", "-", 1.0),
    ("openings.chatter_share", "share of raw openings that close before the gap tolerance", "-", 1.0),
    ("crowns.c2.ke_peak_time", "KE peak time, crown h = 12 Rm", "ms", 1e3),
    ("crowns.c2.ke_peak", "KE peak, crown h = 12 Rm", "J", 1.0),
    ("energy.w_friction_final", "friction work at the end", "J", 1.0),
]
FIGURES = ("fig2b", "fig4a", "fig6b", "energy", "front", "headline")


def _fmt(x: float | None, scale: float = 1.0) -> str:
    return "n/a" if x is None else f"{scale * x:.4g}"


def headline_table(summary: dict) -> list[str]:
    lines = ["| quantity | mean +- 95 % CI | std | 5-95 % of realisations | n | n for +-5 % |",
             "|---|---|---|---|---|---|"]
    for name, text, unit, scale in ROWS:
        s = summary["numbers"].get(name)
        if not s or not s.get("n"):
            continue
        ci = "" if s.get("ci95") is None else f" +- {_fmt(s['ci95'], scale)}"
        band = "n/a" if s.get("q05") is None else f"{_fmt(s['q05'], scale)} .. {_fmt(s['q95'], scale)}"
        need = s.get("n_for_5pct")
        lines.append(f"| {text} [{unit}] | {_fmt(s['mean'], scale)}{ci} | {_fmt(s.get('std'), scale)} | {band} | "
                     f"{s['n']} | {need if need is not None else 'n/a'} |")
    return lines


def costs(ensemble_dir: Path, rows: pd.DataFrame, results: Path) -> list[str]:
    """Wall time per realisation (impact) and per deposit, and the total on 2 local cores."""
    impact = pd.to_numeric(rows["wall_time_s"], errors="coerce").dropna()
    deposits = []
    for key in rows["deposit"].dropna().unique():
        info = results / "_deposits" / key / "run.json"
        if info.is_file():
            deposits.append(json.loads(info.read_text()).get("wall_time_s"))
    deposits = pd.Series([d for d in deposits if d], dtype=float)
    n = len(rows)
    n_dep = rows["deposit"].nunique()
    # live impacts take both cores, one after another; 1-core deposits go two at a time
    per = impact.mean() + (deposits.mean() / 2 * n_dep / n if len(deposits) else 0.0)
    lines = [f"- Each realisation's impact took {impact.mean():.0f} s on average ({impact.min():.0f} .. "
             f"{impact.max():.0f} s; live mode, both cores: LIGGGHTS beside the analyses), each deposit "
             + (f"{deposits.mean():.0f} s ({len(deposits)} measured, one core)" if len(deposits) else "(not measured)")
             + f"; {n_dep} deposits for {n} realisations.",
             f"- On 2 local cores the live impacts run one after another (each uses both), the 1-core deposits "
             f"two at a time, so the total grows linearly with the number of realisations: about {per:.0f} s "
             f"each, {n * per / 60:.0f} min for these {n}, {100 * per / 3600:.1f} h for 100 (a sample of its own "
             "for each; `vary: impact_point` needs one deposit in all). Measured on this 2-core machine while other "
             "studies shared it: on idle cores the times are lower" + _idle_reference() + "."]
    return lines


def _idle_reference(path: Path = Path("docs/benchmarks.json")) -> str:
    """The benchmarks' live paper impact on an idle machine (P6), as a reference for the costs."""
    try:
        p6 = json.loads(path.read_text())["p6_live"]
        wall = p6["runs"]["live, 2 workers"]["median"]
    except (OSError, KeyError, ValueError):
        return ""
    return f" (P6 in the benchmarks: {wall:.0f} s for a {p6['t_end']:g} s paper impact, live, 2 workers, idle)"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ensemble", help="ensemble folder (results/SCENE/ensemble)")
    ap.add_argument("--docs", default="docs", help="docs folder (docs)")
    ap.add_argument("--results", default="results", help="results folder, for the deposits (results)")
    ap.add_argument("--restitution", help="a restitution quantile CSV whose ci95/std give the realisations "
                                          "needed for the normal restitution (optional)")
    args = ap.parse_args(argv)
    ens, docs = Path(args.ensemble), Path(args.docs)
    summary = json.loads((ens / "summary.json").read_text())
    rows = pd.read_csv(ens / "realisations.csv")
    name = summary.get("name", ens.parent.name)
    n = summary["n_realisations"]
    t_end = None
    first = rows["run"].iloc[0]
    info = Path(args.results) / first / "impact" / "run.json"
    if info.is_file():
        t_end = json.loads(info.read_text())["params"].get("T_END")
    counts = summary.get("counts", {}).get("projectile.outcome.class", {})
    offsets = pd.to_numeric(rows["x_offset_rm"], errors="coerce")
    span = f"impact points {offsets.min():g} .. {offsets.max():g} Rm from the middle"
    lines = [f"Ensemble `{name}`: {n} realisations" + (f", {t_end:g} s each" if t_end else "")
             + f", {rows['deposit'].nunique()} samples (seeds), {span} (`results/{name}/ensemble/`, generated by "
             "`scripts/ensemble_docs.py`). "
             "Mean +- half-width of the 95 % confidence interval of the mean (Student t), the realisations' "
             "standard deviation and 5-95 % range, n where the number is defined, and the realisations a 95 % "
             "interval of +-5 % of the mean would need at this spread.", ""]
    lines += headline_table(summary)
    lines += ["", "Projectile outcome at its first exit from contact: "
              + ", ".join(f"{k} in {v} of {n}" for k, v in sorted(counts.items())) + ".", ""]
    lines += costs(ens, rows, Path(args.results))
    front = summary["numbers"].get("front_onset.speed") or {}
    if front.get("n_for_5pct"):
        lines.append(f"- A +-5 % 95 % interval on the front speed (onsets) needs {front['n_for_5pct']} realisations "
                     f"(spread {front['std']:.3g} m/s on a mean of {front['mean']:.4g} m/s).")
    if args.restitution and Path(args.restitution).is_file():
        lines += _restitution_need(Path(args.restitution))
    lines.append("")
    docs.mkdir(parents=True, exist_ok=True)
    for fig in FIGURES:
        src = ens / "figures" / f"{fig}.png"
        if src.is_file():
            shutil.copy(src, docs / f"ensemble_{fig}.png")
    lines += ["| | |", "|---|---|",
              "| ![KE per crown](docs/ensemble_fig2b.png) | ![z per crown](docs/ensemble_fig4a.png) |",
              "| ![events h = 12 Rm](docs/ensemble_fig6b.png) | ![energy](docs/ensemble_energy.png) |",
              "| ![front](docs/ensemble_front.png) | ![headline numbers](docs/ensemble_headline.png) |", ""]
    (docs / "ensemble.md").write_text("\n".join(lines))
    return 0


def _restitution_need(path: Path) -> list[str]:
    """Realisations for a +-5 % 95 % interval on e_n per condition of the restitution family: the
    rebounds needed at its spread (e_n exists for rebounds only), over the share of rebounds."""
    from postproc.ensemble import realisations_needed

    q = pd.read_csv(path)
    need = []
    for row in q.itertuples():
        if row.e_n_n >= 2 and row.share_rebound > 0:
            rebounds = realisations_needed(row.e_n_mean, row.e_n_std)
            if rebounds:
                need.append((math.ceil(rebounds / row.share_rebound), rebounds, row))
    if not need:
        return []
    lo, hi = min(need, key=lambda x: x[0]), max(need, key=lambda x: x[0])
    paper = [x for x in need if x[2].speed == 20 and x[2].angle_deg == 0]
    text = (f"- A +-5 % 95 % interval on the normal restitution needs, per condition of the restitution family "
            f"(`{path.name}`), from {lo[0]} realisations ({lo[2].speed:g} m/s, {lo[2].angle_deg:g} deg) to {hi[0]} "
            f"({hi[2].speed:g} m/s, {hi[2].angle_deg:g} deg): the rebounds needed at the spread of e_n, over the "
            "share of runs that rebound")
    if paper:
        x = paper[0]
        text += (f"; at the paper's 20 m/s normal impact {x[0]} ({x[1]} rebounds at e_n = {x[2].e_n_mean:.3f} +- "
                 f"{x[2].e_n_std:.3f} std, {100 * x[2].share_rebound:.0f} % of runs rebound)")
    return [text + "."]


if __name__ == "__main__":
    sys.exit(main())

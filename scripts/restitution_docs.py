"""Write docs/restitution.md (and docs/restitution_summary.md, the README's short version) from
a restitution family's tables, and copy its figures into docs/ as small PNGs.

    .venv/bin/python scripts/restitution_docs.py [--sweep results/rebound-ensemble/sweep]

Reads only SWEEP/restitution.csv, SWEEP/restitution_quantiles.csv, SWEEP/restitution_figures/*.png
and the runs' impact/run.json (run times, time step): every number of the documents comes from
the tables, never typed by hand (`make docs` runs it after the family).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[1]
#: figures copied to docs/ (restitution_<name>.png), at most this many pixels wide
FIGURES = ("bands", "outcomes", "hist_e_n", "hist_e_t", "hist_e_E", "hist_rebound_angle_deg")
MAX_WIDTH = 900


def _f(x, spec: str = ".3f") -> str:
    return "-" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, spec)


def _stat(row: pd.Series, c: str, spec: str = ".3f") -> str:
    """``mean +- ci95 [q05, q95]`` of coefficient c in one condition (``-`` without a rebound)."""
    if not row[f"{c}_n"] > 0:
        return "-"
    ci = f" +- {_f(row[f'{c}_ci95'], spec)}" if np.isfinite(row[f"{c}_ci95"]) else ""
    return f"{_f(row[f'{c}_mean'], spec)}{ci} [{_f(row[f'{c}_q05'], spec)}, {_f(row[f'{c}_q95'], spec)}]"


def _span(values: pd.Series) -> str:
    lo, hi = int(values.min()), int(values.max())
    return f"{lo}" if lo == hi else f"{lo}-{hi}"


def _condition(row: pd.Series, spins: int) -> str:
    spin = f" | {row['spin']:g}" if spins > 1 else ""
    return f"| {row['speed']:g} | {row['angle_deg']:g}{spin}"


def quantile_table(q: pd.DataFrame) -> list[str]:
    spins = q["spin"].nunique()
    head = "| speed (m/s) | angle (deg)" + (" | spin (rad/s)" if spins > 1 else "")
    lines = [head + " | runs | rebound / deflection / burial | e_n | e_t | e_E | rebound angle (deg) |",
             "|---|---|" + ("---|" if spins > 1 else "") + "---|---|---|---|---|---|"]
    for _, r in q.sort_values(["angle_deg", "spin", "speed"]).iterrows():
        lines.append(f"{_condition(r, spins)} | {int(r['n'])} | {int(r['n_rebound'])} / {int(r['n_deflection'])} / "
                     f"{int(r['n_burial'])}"
                     f" | {_stat(r, 'e_n')} | {_stat(r, 'e_t')} | {_stat(r, 'e_E')}"
                     f" | {_stat(r, 'rebound_angle_deg', '.0f')} |")
    return lines


def headline_table(q: pd.DataFrame) -> list[str]:
    """The README's table: mean e_n of each condition, speeds as rows, angles as columns."""
    angles = sorted(q["angle_deg"].unique())
    spin0 = q[q["spin"] == q["spin"].min()]
    lines = ["| speed (m/s) | " + " | ".join(f"{a:g} deg: e_n (R/D/B)" for a in angles) + " |",
             "|---|" + "---|" * len(angles)]
    for v in sorted(q["speed"].unique()):
        cells = []
        for a in angles:
            match = spin0[(spin0["speed"] == v) & (spin0["angle_deg"] == a)]
            if not len(match):
                cells.append("not run")
                continue
            r = match.iloc[0]
            e = _f(r["e_n_mean"]) if r["e_n_n"] > 0 else "-"
            cells.append(f"{e} ({int(r['n_rebound'])}/{int(r['n_deflection'])}/{int(r['n_burial'])})")
        lines.append(f"| {v:g} | " + " | ".join(cells) + " |")
    return lines


def findings(t: pd.DataFrame, q: pd.DataFrame) -> list[str]:
    """Sentences on what the numbers show, computed from the tables."""
    out = []
    n = len(t)
    shares = t["outcome"].value_counts()
    out.append(f"- Outcomes over the {n} runs: {shares.get('rebound', 0)} rebounds "
               f"({100 * shares.get('rebound', 0) / n:.0f} %), {shares.get('deflection', 0)} deflections "
               f"({100 * shares.get('deflection', 0) / n:.0f} %), {shares.get('burial', 0)} burials "
               f"({100 * shares.get('burial', 0) / n:.0f} %).")
    for a in sorted(t["angle_deg"].unique()):
        g = t[t["angle_deg"] == a]
        c = g["outcome"].value_counts()
        out.append(f"  At {a:g} deg: {c.get('rebound', 0)} rebounds, {c.get('deflection', 0)} deflections, "
                   f"{c.get('burial', 0)} burials of {len(g)}.")
    have = q[q["e_n_n"] > 0]
    if len(have):
        lo, hi = have.loc[have["e_n_mean"].idxmin()], have.loc[have["e_n_mean"].idxmax()]
        out.append(f"- Mean e_n ranges from **{lo['e_n_mean']:.3f}** ({lo['speed']:g} m/s, {lo['angle_deg']:g} deg, "
                   f"{int(lo['e_n_n'])} rebounds) to **{hi['e_n_mean']:.3f}** ({hi['speed']:g} m/s, "
                   f"{hi['angle_deg']:g} deg, {int(hi['e_n_n'])} rebounds).")
        reb = t[t["outcome"] == "rebound"]
        big = reb[reb["e_n"] > 1]
        if len(big):
            where = ", ".join(f"{a:g} deg" for a in sorted(big["angle_deg"].unique()))
            who = ", ".join(f"{int(k)}" for k in sorted(big["realisation"].dropna().unique()))
            out.append(f"- {len(big)} of {len(reb)} rebounds leave with e_n > 1 (largest {big['e_n'].max():.2f}, "
                       f"e_t {big['e_t'].min():.2f} to {big['e_t'].max():.2f}), at {where} incidence, in "
                       f"realisation(s) {who}: the first grain's flank, tilted towards the projectile, turns "
                       "tangential velocity into normal velocity.")
    defl = t[t["outcome"] == "deflection"]
    if len(defl):
        parts = [f"{a:g} deg: {len(g)}, median {g['exit_elevation_deg'].median():.0f} deg"
                 for a, g in defl.groupby("angle_deg")]
        out.append("- Deflections, with the exit's angle from the surface (forward; > 90: backward, < 0: down): "
                   + "; ".join(parts) + ".")
    bur = t[t["outcome"] == "burial"]
    if len(bur):
        parts = [f"{v:g} m/s, {a:g} deg: {len(g)}" for (v, a), g in bur.groupby(["speed", "angle_deg"])]
        out.append(f"- Burials (no exit within the run): {'; '.join(parts)}; their penetration "
                   f"{1e3 * bur['penetration'].min():.0f}-{1e3 * bur['penetration'].max():.0f} mm, against a median "
                   f"{1e3 * t.loc[t['outcome'] != 'burial', 'penetration'].median():.0f} mm for the others.")
    speed_beyond = 0
    for a in sorted(q["angle_deg"].unique()):
        g = q[(q["angle_deg"] == a) & (q["e_n_n"] > 0)].sort_values("speed")
        if len(g) >= 2:
            first, last = g.iloc[0], g.iloc[-1]
            med = ", ".join(f"{r['speed']:g}: {r['e_n_q50']:.3f}" for _, r in g.iterrows())
            gap = abs(last["e_n_mean"] - first["e_n_mean"])
            within = "within" if gap <= first["e_n_ci95"] + last["e_n_ci95"] else "beyond"
            speed_beyond += within == "beyond"
            out.append(f"- e_n against speed at {a:g} deg (median of the rebounds, m/s: e_n): {med}; the mean goes "
                       f"from {first['e_n_mean']:.3f} at {first['speed']:g} m/s to {last['e_n_mean']:.3f} at "
                       f"{last['speed']:g} m/s, a change {within} the two means' 95 % confidence intervals.")
    beyond, compared = 0, 0
    for v in sorted(q["speed"].unique()):
        g = q[(q["speed"] == v) & (q["e_n_n"] > 0)].sort_values("angle_deg")
        if len(g) >= 2:
            txt = ", ".join(f"{r['angle_deg']:g} deg: {r['e_n_mean']:.3f}" for _, r in g.iterrows())
            out.append(f"- e_n against angle at {v:g} m/s (mean): {txt}.")
            lo, hi = g.iloc[0], g.iloc[-1]
            compared += 1
            beyond += abs(hi["e_n_mean"] - lo["e_n_mean"]) > lo["e_n_ci95"] + hi["e_n_ci95"]
    if compared:
        angles = sorted(q["angle_deg"].unique())
        verdict = ""
        if speed_beyond == 0 and beyond > compared / 2:
            verdict = (": the incidence angle, not the speed, moves e_n (friction is the bed's only dissipation: "
                       "no viscous damping sets a speed scale)")
        out.append(f"- Between {angles[0]:g} and {angles[-1]:g} deg the mean e_n differs by more than the two "
                   f"means' 95 % confidence intervals at {beyond} of {compared} speeds{verdict}.")
    reb = t[t["outcome"] == "rebound"]
    if len(reb):
        spin = ""
        if (reb["omega_in"] == 0).all():  # E_in is then translational: E_rot,out / E_out = 1 - e_E_trans / e_E
            rot = 100 * (1 - (reb["e_E_trans"] / reb["e_E"]).median())
            spin = f"; the spin it leaves with holds a median {rot:.1f} % of the energy it keeps"
        out.append(f"- e_E (kinetic energy kept, rotation included) over all rebounds: median "
                   f"{reb['e_E'].median():.3f}, 5-95 % {reb['e_E'].quantile(0.05):.3f}-"
                   f"{reb['e_E'].quantile(0.95):.3f}{spin}.")
    return out


def _small_png(src: Path, dst: Path) -> None:
    from PIL import Image

    with Image.open(src) as im:
        if im.width > MAX_WIDTH:
            im = im.resize((MAX_WIDTH, round(im.height * MAX_WIDTH / im.width)), Image.LANCZOS)
        im.convert("RGB").quantize(colors=128).save(dst, optimize=True)


def run_facts(t: pd.DataFrame, root: Path) -> dict:
    """Run count, LIGGGHTS wall time and time step from the runs' run.json."""
    walls, dts, reasons = [], [], {}
    for run in t["run"]:
        info_path = root / "results" / str(run) / "impact" / "run.json"
        if not info_path.is_file():
            continue
        info = json.loads(info_path.read_text())
        walls.append(float(info.get("wall_time_s") or 0.0))
        dts.append(float(info.get("dt") or np.nan))
        r = info.get("params", {}).get("end_reason", "?")
        reasons[r] = reasons.get(r, 0) + 1
    return {"wall": sum(walls), "wall_max": max(walls) if walls else 0.0, "dt": dts[0] if dts else np.nan,
            "reasons": reasons}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", default="results/rebound-ensemble/sweep", help="the family's sweep folder")
    ap.add_argument("--docs", default=str(REPO / "docs"), help="docs folder")
    args = ap.parse_args(argv)
    sweep, docs = Path(args.sweep), Path(args.docs)
    t = pd.read_csv(sweep / "restitution.csv")
    q = pd.read_csv(sweep / "restitution_quantiles.csv")
    root = sweep.parents[2] if len(sweep.parents) > 2 else Path(".")
    facts = run_facts(t, root)
    scene = Path(str(t["run"].iloc[0])).parts[0]
    for name in FIGURES:
        _small_png(sweep / "restitution_figures" / f"{name}.png", docs / f"restitution_{name}.png")
    reasons = ", ".join(f"{k} {v}" for k, v in sorted(facts["reasons"].items()))
    intro = (f"Scene `{scene}` (workflows/scenes/{scene}.yaml, swept by workflows/config/restitution.yaml): "
             f"{len(t)} projectile-only runs, {len(q)} conditions ({t['speed'].nunique()} speeds x "
             f"{t['angle_deg'].nunique()} angles x {t['spin'].nunique()} spin), {_span(q['n'])} "
             f"realisations each on {t['deposit'].nunique()} deposits (seed and impact point vary); dt = "
             f"{facts['dt']:.3e} s; LIGGGHTS wall time {facts['wall']:.0f} s in all (longest run "
             f"{facts['wall_max']:.1f} s); runs ended by: {reasons}. Generated by `scripts/restitution_docs.py` "
             f"from `{sweep}/restitution*.csv`.")
    defs = ("e_n = -v_out.n / v_in.n, e_t = v_out.t / v_in.t (t: the horizontal direction of the incoming motion; "
            "none at normal incidence), e_E = E_out / E_in (kinetic energy, rotation included; a ratio of "
            "energies, not its square root), rebound angle from the surface, forward (> 90 deg: backward); "
            "judged at the projectile's first exit from the bed (postproc/README.md, \"Rebound statistics\"). "
            "Cells: mean +- 95 % confidence half-width [5 %, 95 % quantiles] over the rebounds of the condition; "
            "deflections and burials are counted, never averaged.")
    full = ["# Rebound statistics: the restitution family", "", intro, "", defs, "", *quantile_table(q), "",
            *findings(t, q), "",
            "Tables: `restitution.csv` (one row per run, with the exit velocities and spin: the table to fit a "
            "stochastic rebound model to), `restitution_quantiles.csv` (per condition: counts, shares, mean, std, "
            "ci95, q05/q25/q50/q75/q95 of each coefficient), units in the `.units.json` beside each.", "",
            "![median and bands against speed](restitution_bands.png)", "",
            "![outcome shares](restitution_outcomes.png)", "",
            "![e_n histograms](restitution_hist_e_n.png)", "",
            "![e_t histograms](restitution_hist_e_t.png)", "",
            "![e_E histograms](restitution_hist_e_E.png)", "",
            "![rebound angle histograms](restitution_hist_rebound_angle_deg.png)", ""]
    (docs / "restitution.md").write_text("\n".join(full))
    short = [intro, "", "Mean normal restitution e_n of the rebounds, and rebounds / deflections / burials "
             "of each condition:", "", *headline_table(q), "", *findings(t, q)[:1],
             *[s for s in findings(t, q) if s.startswith("- Mean e_n")], "",
             "![median and bands against speed](docs/restitution_bands.png)", "",
             "All conditions, with e_t, e_E, the rebound angle and their histograms: "
             "[docs/restitution.md](docs/restitution.md)."]
    (docs / "restitution_summary.md").write_text("\n".join(short) + "\n")
    print(f"wrote {docs / 'restitution.md'}, {docs / 'restitution_summary.md'} and {len(FIGURES)} figures")
    return 0


if __name__ == "__main__":
    sys.exit(main())

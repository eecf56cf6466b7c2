"""Reproduction report: each statement of Bourrier, Nicot & Darve (2010) sec. 2.2, 3 and 5
tried against one run's tables -> a Markdown file (docs/reproduction.md on the paper scene), or
against every realisation of an ensemble (how many hold; docs/reproduction_ensemble.md).

    .venv/bin/python scripts/reproduction.py results/paper/tables --out docs/reproduction.md
    .venv/bin/snakemake --cores 2 results/paper/reproduction.md    (the Snakemake target)
    .venv/bin/snakemake --cores 2 results/paper-ensemble/ensemble/reproduction.md --config scenes=paper-ensemble

Every criterion below was written before looking at any result and is printed with the
statement; a statement whose quantities are missing from the tables is reported "not
measurable", never passed. The crown "h = 12 Rm" is the crown whose inner distance is closest
to 12 Rm. Times are table rows (``numerics.table_every`` steps) except the KE peaks and
onsets, which come from the per-step ``peaks`` table.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

ONSET = 0.1  #: fraction of a series' window maximum that marks its start


def _start(t: np.ndarray, v: np.ndarray, fraction: float = ONSET) -> float | None:
    """First time ``v`` reaches ``fraction`` of its maximum over the series (None if max <= 0)."""
    if v.size == 0 or not np.nanmax(v) > 0:
        return None
    return float(t[np.flatnonzero(v >= fraction * np.nanmax(v))[0]])


class Tables:
    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.summary = json.loads((self.folder / "summary.json").read_text())
        self.crowns = pd.read_parquet(self.folder / "crowns.parquet")
        self.sample = pd.read_parquet(self.folder / "sample.parquet")
        peaks = self.folder / "peaks.parquet"
        self.peaks = pd.read_parquet(peaks) if peaks.is_file() else None
        run = self.summary.get("run", {})
        self.width = float(self.crowns["r_outer"].iloc[0] - self.crowns["r_inner"].iloc[0])
        self.width_rm = float(run.get("crown_width_rm", 6.0))
        self.rm = self.width / self.width_rm
        self.settings = run.get("analysis_settings", {})

    def crown(self, h_rm: float) -> pd.DataFrame:
        ks = np.sort(self.crowns["crown"].unique())
        k = int(ks[np.argmin(np.abs(ks * self.width_rm - h_rm))])
        return self.crowns[self.crowns["crown"] == k].sort_values("time").reset_index(drop=True)

    def peak(self, k: int) -> tuple[float | None, float | None]:
        if self.peaks is None:
            return None, None
        row = self.peaks[self.peaks["crown"] == k]
        if not len(row):
            return None, None
        onset = row["ke_onset_time"].iloc[0] if "ke_onset_time" in row else np.nan
        return float(row["ke_peak_time"].iloc[0]), (float(onset) if np.isfinite(onset) else None)


def _ms(t: float | None) -> str:
    return "n/a" if t is None else f"{1e3 * t:.2f} ms"


# Each check: (section, quoted statement, criterion, function(T) -> (measured, verdict))
Check = tuple[str, str, str, Callable[[Tables], tuple[str, bool | None]]]


def c_es_leads_ek(T: Tables):
    g = T.crown(0)
    if "es_all" not in g:
        return "es_all missing", None
    t = g["time"].to_numpy()
    s_all, s_gg, ek = (_start(t, g[c].to_numpy()) for c in ("es_all", "es", "ek"))
    ok = None if None in (s_all, ek) else s_all <= ek
    return (f"crown 0: Es (all contacts) starts {_ms(s_all)}, Es grain-grain+wall {_ms(s_gg)}, "
            f"Ek {_ms(ek)} (start = first row at {ONSET:.0%} of the series maximum)"), ok


def c_delay(T: Tables):
    fo, fp = T.summary.get("front_onset") or {}, T.summary.get("front_peak") or {}
    if not fo.get("crowns_used"):
        return "no onset fit", None
    onsets = [T.peak(k)[1] for k in fo["crowns_used"]]
    mono = all(b > a for a, b in zip(onsets, onsets[1:]))
    def fmt(f):
        if f.get("speed") is None:
            return "none"
        se = f.get("speed_stderr")
        return f"{f['speed']:.0f} ± {se:.0f} m/s" if se is not None else f"{f['speed']:.0f} m/s"
    return (f"onsets of crowns {fo['crowns_used']}: {', '.join(_ms(o) for o in onsets)}; front "
            f"speed from onsets {fmt(fo)}, from peaks {fmt(fp)} (crowns {fp.get('crowns_used')})"
            ), bool(mono and fo.get("speed"))


def c_strong_first(T: Tables):
    g = T.crown(12)
    t = g["time"].to_numpy()
    s, w = _start(t, g["ek_strong_particles"].to_numpy()), _start(t, g["ek_weak_particles"].to_numpy())
    return f"h = 12 Rm: KE of strongly loaded grains starts {_ms(s)}, of weakly loaded {_ms(w)}", \
        None if None in (s, w) else s <= w


def _after(T: Tables) -> float:
    return float(T.summary.get("front", {}).get("t_crossed") or 0.0)


def c_weak_remains(T: Tables):
    g = T.crown(12)
    late = g[g["time"] > 2 * _after(T)]
    tot = late["ek_strong_particles"] + late["ek_weak_particles"]
    share = (late["ek_weak_particles"] / tot.where(tot > 0)).median()
    return (f"h = 12 Rm, t > 2 t_crossed ({_ms(2 * _after(T))}): median weak share of KE "
            f"{share:.2f}"), None if not np.isfinite(share) else bool(share > 0.5)


def c_z_drop(T: Tables):
    g = T.crown(12)
    k = int(g["crown"].iloc[0])
    z = g["z"].to_numpy()
    t = g["time"].to_numpy()
    i = int(np.nanargmin(z))
    tp = T.peak(k)[0]
    drop = (z[0] - z[i]) / z[0]
    ok = None if tp is None else bool(drop > 0.05 and t[i] - tp <= 0.010)
    return (f"h = 12 Rm: z {z[0]:.2f} -> min {z[i]:.2f} ({drop:.0%}) at {_ms(t[i])}, KE peak "
            f"{_ms(tp)}; criterion needs the minimum within 10 ms of the peak"), ok


def c_z_less_far(T: Tables):
    used = (T.summary.get("front_peak") or {}).get("crowns_used") or []
    if len(used) < 2:
        return "fewer than two crowns", None
    drops = []
    for k in used:
        z = T.crowns[T.crowns["crown"] == k].sort_values("time")["z"].to_numpy()
        drops.append((z[0] - np.nanmin(z)) / z[0])
    return (f"relative z drop of crowns {used}: {', '.join(f'{d:.0%}' for d in drops)}"), \
        bool(drops[0] > drops[-1])


def c_contacts(T: Tables):
    g = T.crown(12)
    tp = T.peak(int(g["crown"].iloc[0]))[0]
    if tp is None:
        return "no peak", None
    i = int(np.argmin(np.abs(g["time"].to_numpy() - tp)))
    dn, dw, ds = (float(g[c].iloc[i] - g[c].iloc[0]) for c in ("n_contacts", "n_weak", "n_strong"))
    smax = float(g["n_strong"].iloc[: i + 1].max() - g["n_strong"].iloc[0])
    return (f"h = 12 Rm, release -> KE peak: contacts {dn:+.0f}, weak {dw:+.0f}, strong {ds:+.0f} "
            f"(strong at most {smax:+.0f} before the peak)"), bool(dn < 0 and dw < 0 and abs(dw) > abs(ds))


def c_transfer_order(T: Tables):
    g = T.crown(12)
    k = int(g["crown"].iloc[0])
    t = g["time"].to_numpy()
    onset = T.peak(k)[1]
    w2s, s2w, op = (_start(t, g[c].to_numpy(float), 0.05) for c in
                    ("weak_to_strong_cum", "strong_to_weak_cum", "openings_real_cum"))
    ok = None if None in (w2s, s2w, op) else bool(w2s <= s2w and w2s <= op)
    return (f"h = 12 Rm (start = 5 % of the final count): weak->strong {_ms(w2s)}, strong->weak "
            f"{_ms(s2w)}, real openings {_ms(op)}; KE onset {_ms(onset)}; threshold "
            f"{T.settings.get('strong_threshold', 'sample')}"), ok


def _rates(T: Tables, col: str) -> float | None:
    s = T.sample
    t, v = s["time"].to_numpy(), s[col].to_numpy(float)
    end = t[-1]
    if end <= 0:
        return None
    first = np.interp(end / 3, t, v) - v[0]
    last = v[-1] - np.interp(2 * end / 3, t, v)
    return last / first if first > 0 else None


def c_openings_stop(T: Tables):
    raw, real = _rates(T, "openings_cum"), _rates(T, "openings_real_cum")
    w2s = _rates(T, "weak_to_strong_cum")
    end = float(T.sample["time"].iloc[-1])
    ok = None if None in (real, w2s) else bool(real < 0.05 and w2s > 0.05)
    f = lambda v: "n/a" if v is None else f"{v:.2f}"  # noqa: E731
    return (f"rate over the last third of the run ({end:.2f} s) / rate over the first third: "
            f"openings raw {f(raw)}, real {f(real)}, weak->strong transfers {f(w2s)} "
            f"(chatter share {T.summary.get('openings', {}).get('chatter_share', float('nan')):.2f})"), ok


def c_gravity(T: Tables):
    s = T.sample
    ratio = float(np.abs(s["ep_gravity"]).max() / s["e_input"].iloc[0])
    ej = float(np.abs(s["ep_ejecta"]).max() / s["e_input"].iloc[0]) if "ep_ejecta" in s else float("nan")
    return f"max abs(Ep) / e_input {ratio:.1%} (of which ejecta at most {ej:.1%})", bool(ratio < 0.05)


def c_ejecta(T: Tables):
    g = T.crown(12)
    late = g[g["time"] > _after(T)]
    tot = late["ek"] + late["ek_ejecta"]
    share = float((late["ek_ejecta"] / tot.where(tot > 0)).mean())
    return (f"h = 12 Rm, t > t_crossed: mean share of airborne grains (by distance) in the "
            f"crown's KE {share:.1%}; crowns assignment '{T.settings.get('crowns', 'bed')}' "
            "(bed: they are left out of ek)"), bool(share < 0.1)


def c_friction(T: Tables):
    s = T.sample
    e0 = s["e_input"].iloc[0]
    wf = float(s["w_friction"].iloc[-1] / e0)
    ek = float(s["ek_material"].iloc[-1] / s["ek_material"].max())
    return f"w_friction at the end {wf:.0%} of e_input; grain KE at the end {ek:.1%} of its maximum", \
        bool(wf > 0.5 and ek < 0.1)


def c_projectile(T: Tables):
    o = (T.summary.get("projectile") or {}).get("outcome") or {}
    if not o:
        return "no projectile outcome", None
    e = o.get("restitution_normal")
    off = o.get("first_grain_offset_deg")
    return (f"outcome {o.get('class')}, deflection {o.get('deflection_deg') or float('nan'):.0f} deg, "
            f"restitution {'n/a' if e is None else f'{e:.3f}'}, first grain {o.get('first_grain')} "
            f"{'n/a' if off is None else f'{off:.0f}'} deg off the vertical"), \
        None if off is None else bool(off < 20)


CHECKS: list[Check] = [
    ("2.2", "gravitational energy variation is negligible", "max abs(ep_gravity) < 5 % of e_input", c_gravity),
    ("2.2", "(implicit) a crown's kinetic energy is the material's",
     "airborne grains < 10 % of the distance-only h = 12 Rm crown's KE after the front "
     "(else the bed-only crowns are needed)", c_ejecta),
    ("3", "increase in the strain energy ... directly followed by an increase in its kinetic energy (Fig. 2a)",
     "crown 0: es_all starts no later than ek", c_es_leads_ek),
    ("3", "kinetic energy increases are time delayed (Fig. 2b)",
     "onsets increase with distance over the fitted crowns and give a positive speed", c_delay),
    ("3", "beginning of the propagation ... increase in the kinetic energy of strongly loaded particles (Fig. 3)",
     "h = 12 Rm: strongly loaded KE starts no later than weakly loaded KE", c_strong_first),
    ("3", "remaining kinetic energy is mainly associated with weakly loaded particles",
     "median weak share > 0.5 after twice the crossing time", c_weak_remains),
    ("3", "energy propagation is associated with a rapid and important decrease in the coordination number (Fig. 4)",
     "h = 12 Rm: z drops > 5 % with its minimum within 10 ms after the KE peak", c_z_drop),
    ("3", "disturbance in the coordination number is less significant for crowns at increasing distances",
     "relative z drop of the first fitted crown > that of the last", c_z_less_far),
    ("3", "decrease in the total number of contacts ... mainly due to the weak force network (Fig. 5a)",
     "h = 12 Rm, release -> KE peak: contacts and weak contacts fall, more weak than strong change", c_contacts),
    ("3", "transfers from weak to strong start when the kinetic energy starts increasing; "
          "strong to weak and openings only after (Fig. 6a)",
     "h = 12 Rm: weak->strong starts no later than strong->weak and real openings", c_transfer_order),
    ("3/5", "contact transfers persist whereas contact openings stop (Fig. 6b)",
     "real-opening rate over the last third < 5 % of the first third's, transfers > 5 %", c_openings_stop),
    ("5", "the kinetic energy decreases due to frictional dissipation",
     "w_friction > 50 % of e_input and grain KE < 10 % of its maximum at the end", c_friction),
    ("2.1", "(set-up) normal impact of the projectile on the surface",
     "the first grain touched lies < 20 deg off the vertical under the projectile", c_projectile),
]


def report(folder: Path) -> str:
    T = Tables(folder)
    run = T.summary.get("run", {})
    lines = ["# Reproduction report", "",
             f"Generated by `scripts/reproduction.py {folder}` from the tables of "
             f"`{run.get('scene_name', folder)}` (mode {run.get('mode', '?')}, analysis settings "
             f"`{json.dumps(T.settings, sort_keys=True)}`). Criteria are fixed in the script, written "
             "before the results were seen; 'not measurable' means the tables lack a quantity.", "",
             "| § | paper | criterion | measured | verdict |", "|---|---|---|---|---|"]
    held = 0
    for sec, quote, criterion, fn in CHECKS:
        try:
            measured, ok = fn(T)
        except (KeyError, IndexError, ValueError) as exc:
            measured, ok = f"error: {exc!r}", None
        verdict = "not measurable" if ok is None else ("holds" if ok else "**does not hold**")
        held += bool(ok)
        lines.append(f"| {sec} | “{quote}” | {criterion} | {measured} | {verdict} |")
    lines += ["", f"{held} of {len(CHECKS)} statements hold on this run.", ""]
    return "\n".join(lines)


def _verdict(fn: Callable[[Tables], tuple[str, bool | None]], T: Tables) -> tuple[str, bool | None]:
    try:
        return fn(T)
    except (KeyError, IndexError, ValueError) as exc:
        return f"error: {exc!r}", None


#: an ensemble's statement holds (does not hold) when it holds in at least (at most) this share of
#: the realisations where it is measurable; in between it is "depends on the realisation"
ENSEMBLE_HOLDS = 0.8
ENSEMBLE_FAILS = 0.2
def _ensemble_numbers(ensemble_dir: Path) -> list[str]:
    """The ensemble's headline numbers (the table of scripts/ensemble_docs.py) and outcomes."""
    from ensemble_docs import headline_table  # scripts/ is this script's folder

    summary = json.loads((ensemble_dir / "summary.json").read_text())
    lines = [f"Numbers over the {summary['n_realisations']} realisations (`{ensemble_dir}/summary.json`): mean "
             "+- half-width of the 95 % confidence interval of the mean (Student t), the realisations' spread, "
             "and n (the realisations where the number is defined).", "", *headline_table(summary)]
    counts = summary.get("counts", {}).get("projectile.outcome.class", {})
    if counts:
        lines += ["", "Projectile outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + "."]
    return lines + [""]


def ensemble_report(folders: list[Path], ensemble_dir: Path | None = None) -> str:
    """The statements tried on every realisation: how many hold, with the first realisation's
    measurement as an example; the ensemble's headline numbers first, when given."""
    tables = [Tables(f) for f in folders]
    first = tables[0].summary.get("run", {})
    lines = ["# Reproduction report over an ensemble", "",
             f"Generated by `scripts/reproduction.py` from the tables of {len(tables)} realisations "
             f"(first `{first.get('scene_name', folders[0])}`, analysis settings "
             f"`{json.dumps(tables[0].settings, sort_keys=True)}`). Each statement is tried on each realisation "
             "with the criterion fixed in the script; it *holds* in the ensemble when it holds in at least "
             f"{ENSEMBLE_HOLDS:.0%} of the realisations where it is measurable, *does not hold* at most "
             f"{ENSEMBLE_FAILS:.0%}, and otherwise *depends on the realisation*.", ""]
    if ensemble_dir is not None:
        lines += _ensemble_numbers(ensemble_dir)
    lines += ["| § | paper | criterion | holds in | example (first realisation) | verdict |",
              "|---|---|---|---|---|---|"]
    verdicts = []
    for sec, quote, criterion, fn in CHECKS:
        results = [_verdict(fn, T) for T in tables]
        measurable = [ok for _, ok in results if ok is not None]
        k, m = sum(bool(ok) for ok in measurable), len(measurable)
        if m == 0:
            verdict = "not measurable"
        elif k >= ENSEMBLE_HOLDS * m:
            verdict = "holds"
        elif k <= ENSEMBLE_FAILS * m:
            verdict = "**does not hold**"
        else:
            verdict = "depends on the realisation"
        verdicts.append(verdict)
        lines.append(f"| {sec} | “{quote}” | {criterion} | {k} of {m} | {results[0][0]} | {verdict} |")
    lines += ["", f"{verdicts.count('holds')} of {len(CHECKS)} statements hold over the ensemble, "
              f"{verdicts.count('**does not hold**')} do not, {verdicts.count('depends on the realisation')} "
              "depend on the realisation.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tables", nargs="+", help="a tables folder (results/<run>/tables); several: the "
                                              "realisations of an ensemble")
    ap.add_argument("--ensemble", help="the ensemble folder (results/SCENE/ensemble): its numbers are quoted")
    ap.add_argument("--out", required=True, help="Markdown file to write")
    args = ap.parse_args(argv)
    if len(args.tables) > 1 or args.ensemble:
        text = ensemble_report([Path(t) for t in args.tables], Path(args.ensemble) if args.ensemble else None)
    else:
        text = report(Path(args.tables[0]))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Figures of an ensemble (:mod:`postproc.ensemble`): the paper's curves as the mean over the
realisations with their 5-95 % band, the KE front as peak and onset times per crown with 95 %
confidence intervals, and histograms of the headline numbers. Drawn from the ensemble folder's
tables only (crowns.parquet, sample.parquet, summary.json, realisations.csv).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pandas as pd

from postproc.ensemble import HEADLINE
from postproc.layout import SUMMARY, table_path
from postproc.plotting import SHORT_TIME, _axes, _save, distinct_colours, plt

log = logging.getLogger(__name__)

#: name -> (title, y label, crowns by h [Rm] (None: whole sample; "all": every crown), columns, long);
#: a few crowns each, so that the bands stay readable
BAND_FIGURES: dict[str, tuple[str, str, object, list[tuple[str, str]], bool]] = {
    "fig2a": ("Central crown (h = 0): strain and kinetic energy", "energy (J)", [0.0],
              [("es", "E_s"), ("ek", "E_k")], False),
    "fig2b": ("Kinetic energy of crowns at increasing h", "kinetic energy E_k (J)", [6.0, 12.0, 18.0, 24.0, 30.0],
              [("ek", "E_k")], False),
    "fig4a": ("Coordination number per crown", "coordination number z (-)", [6.0, 12.0, 24.0, 36.0],
              [("z", "z")], False),
    "fig5b": ("Contacts, crown h = 12 Rm (long)", "number of contacts (-)", [12.0],
              [("n_contacts", "all"), ("n_strong", "strong"), ("n_weak", "weak")], True),
    "fig6b": ("Cumulative transfers and openings, crown h = 12 Rm (long)", "cumulative number (-)", [12.0],
              [("strong_to_weak_cum", "strong -> weak"), ("weak_to_strong_cum", "weak -> strong"),
               ("openings_cum", "openings"), ("openings_real_cum", "real openings (gap > tolerance)")], True),
    "fig7a": ("Coordination number, crown h = 12 Rm (long)", "coordination number z (-)", [12.0],
              [("z", "all")], True),
    "energy": ("Energy of the whole sample", "energy (J)", None,
               [("ek_material", "E_k material"), ("ek_projectile", "E_k projectile"), ("es", "E_s"),
                ("w_friction", "W friction")], True),
}
#: every figure make_ensemble_figures writes (NAME.png and NAME.pdf)
ENSEMBLE_FIGURES = (*BAND_FIGURES, "front", "headline")


def make_ensemble_figures(ensemble_dir: Path, out_dir: Path) -> list[Path]:
    """Draw :data:`ENSEMBLE_FIGURES` from an ensemble folder; returns the written files. A
    figure with nothing to draw (no crowns table: a projectile-only ensemble) gets a note, so
    that every name is a file."""
    ensemble_dir, out_dir = Path(ensemble_dir), Path(out_dir)
    summary = json.loads((ensemble_dir / SUMMARY).read_text())
    crowns = _read(table_path(ensemble_dir, "crowns"))
    sample = _read(table_path(ensemble_dir, "sample"))
    width_rm = float(summary.get("crown_width_rm") or 6.0)
    name = str(summary.get("name", ensemble_dir.parent.name))
    label = f"{name}: {summary['n_realisations']} realisations, mean and 5-95 % band"
    written: list[Path] = []
    for fig_name, (title, ylabel, where, columns, long_) in BAND_FIGURES.items():
        table = sample if where is None else crowns
        fig, ax = _axes(f"{title}\n{label}", ylabel)
        drawn = 0 if table is None else _bands(ax, table, where, columns, width_rm, long_)
        if not drawn:
            ax.text(0.5, 0.5, "nothing to draw in this ensemble", ha="center", va="center",
                    transform=ax.transAxes, color="grey")
        written += _save(fig, out_dir, fig_name)
    written += _save(_front(summary, width_rm, label), out_dir, "front")
    written += _save(_headline(ensemble_dir, summary, label), out_dir, "headline")
    return written


def _read(path: Path) -> pd.DataFrame | None:
    return pd.read_parquet(path) if path.is_file() else None


def _bands(ax, table: pd.DataFrame, where, columns, width_rm: float, long_: bool) -> int:
    t_max = table["time"].max() if long_ else min(table["time"].max(), SHORT_TIME)
    if where is None:
        groups = [(None, table)]
    else:
        ks = sorted(table["crown"].unique()) if where == "all" else [int(round(h / width_rm)) for h in where]
        groups = [(k, table[table["crown"] == k]) for k in ks if k >= 0]
    curves = []
    for k, rows in groups:
        for column, text in columns:
            r = rows[(rows["quantity"] == column) & (rows["time"] <= t_max) & (rows["n"] > 0)].sort_values("time")
            # only where every realisation that has the curve contributes: a mean over fewer (the
            # last rows, where realisations with a smaller dt have ended) would jump
            r = r[r["n"] == r["n"].max()] if not r.empty else r
            if r.empty or not np.isfinite(r["mean"]).any():
                continue
            suffix = f", h = {k * width_rm:g} Rm" if k is not None and (where == "all" or len(where) > 1) else ""
            curves.append((r, f"{text}{suffix}"))
    for (r, text), colour in zip(curves, distinct_colours(len(curves))):
        ax.fill_between(r["time"], r["q05"], r["q95"], color=colour, alpha=0.2, lw=0)
        ax.plot(r["time"], r["mean"], color=colour, lw=1.0, label=text)
    if curves:
        ax.legend(fontsize=7)
    return len(curves)


def _front(summary: dict, width_rm: float, label: str):
    """KE-peak and onset times per crown: mean and 95 % confidence interval over realisations."""
    fig, ax = _axes(f"KE front: peak and onset times per crown\n{label}", "time (s)")
    ax.set_xlabel("inner distance h of the crown (Rm)")
    numbers = summary.get("numbers", {})
    drawn = 0
    for field, text, colour in (("ke_peak_time", "KE peak", "C0"), ("ke_onset_time", "KE onset", "C1")):
        rows = sorted((int(name.split(".")[1][1:]), s) for name, s in numbers.items()
                      if name.startswith("crowns.c") and name.endswith("." + field) and s.get("mean") is not None)
        if not rows:
            continue
        h = np.array([k * width_rm for k, _ in rows])
        mean = np.array([s["mean"] for _, s in rows])
        ci = np.array([s["ci95"] if s.get("ci95") is not None else np.nan for _, s in rows])
        ax.errorbar(h, mean, yerr=ci, fmt="o-", ms=3, lw=1, capsize=2, color=colour, label=f"{text} (95 % CI)")
        drawn += 1
    if drawn:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no crowns in this ensemble", ha="center", va="center", transform=ax.transAxes,
                color="grey")
    return fig


def _headline(ensemble_dir: Path, summary: dict, label: str):
    """Histograms of the headline numbers over the realisations (those defined in two or more)."""
    rows = pd.read_csv(ensemble_dir / "realisations.csv")
    names = [n for n in HEADLINE if n in rows and pd.to_numeric(rows[n], errors="coerce").nunique() >= 2]
    cols = 3
    lines = max(1, -(-len(names) // cols))
    fig, axes = plt.subplots(lines, cols, figsize=(9.0, 2.4 * lines), squeeze=False)
    for ax, name in zip(axes.flat, names):
        values = pd.to_numeric(rows[name], errors="coerce").dropna().to_numpy()
        s = summary["numbers"][name]
        ax.hist(values, bins=min(20, max(5, len(values) // 2)), color="C0", alpha=0.8)
        ax.axvline(s["mean"], color="k", lw=1)
        ax.set_title(f"{name}\n{s['mean']:.4g} +- {s['ci95'] or 0:.2g} (n = {s['n']})", fontsize=7)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    if not names:
        axes.flat[0].text(0.5, 0.5, "no number defined in two realisations", ha="center", va="center",
                          transform=axes.flat[0].transAxes, color="grey")
    fig.suptitle(f"Headline numbers over the realisations (mean +- 95 % CI)\n{label}", fontsize=9)
    fig.tight_layout()
    return fig

"""Figures of a restitution family (:mod:`postproc.restitution`), drawn from its two tables only
(restitution.csv, restitution_quantiles.csv):

* ``hist_<C>``: for each coefficient C of :data:`FIGURE_COEFFICIENTS`, a grid of histograms,
  one panel per condition (rows: incidence speed; columns: incidence angle, and spin when
  several), each panel naming its counts of rebounds, deflections and burials;
* ``bands``: the median of e_n, e_t, e_E and the rebound angle against speed, one line per
  angle (and spin), with the 25-75 % and 5-95 % bands of the rebounds;
* ``outcomes``: the share of each outcome per condition (stacked bars).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from postproc.plotting import _save, distinct_colours, plt
from postproc.restitution import COEFFICIENTS, OUTCOMES

log = logging.getLogger(__name__)

#: coefficients drawn (histogram grids and band panels)
FIGURE_COEFFICIENTS = ("e_n", "e_t", "e_E", "rebound_angle_deg")
#: axis labels
LABELS = {"e_n": "normal restitution e_n (-)", "e_t": "tangential restitution e_t (-)",
          "e_E": "energetic restitution e_E = E_out / E_in (-)", "e_E_trans": "E_out / E_in, translation (-)",
          "rebound_angle_deg": "rebound angle from the surface (deg)"}
#: every figure make_restitution_figures writes (NAME.png and NAME.pdf)
RESTITUTION_FIGURES = (*(f"hist_{c}" for c in FIGURE_COEFFICIENTS), "bands", "outcomes")
OUTCOME_COLOURS = {"rebound": "tab:green", "deflection": "tab:orange", "burial": "tab:brown"}


def _columns(table: pd.DataFrame) -> list[tuple[float, float]]:
    """The (angle, spin) pairs of the table, sorted."""
    return sorted({(float(a), float(s)) for a, s in zip(table["angle_deg"], table["spin"])})


def _column_label(angle: float, spin: float, spins: int) -> str:
    return f"{angle:g} deg" + (f", spin {spin:g} rad/s" if spins > 1 else "")


def _histograms(table: pd.DataFrame, coeff: str, name: str) -> plt.Figure:
    speeds = sorted(table["speed"].unique())
    cols = _columns(table)
    spins = len({s for _, s in cols})
    fig, axes = plt.subplots(len(speeds), len(cols), figsize=(2.6 * len(cols) + 0.6, 1.9 * len(speeds) + 0.8),
                             sharex=True, squeeze=False)
    values = table.loc[table["outcome"] == "rebound", coeff].to_numpy(float)
    values = values[np.isfinite(values)]
    bins = np.histogram_bin_edges(values, bins=12) if values.size else np.linspace(0, 1, 13)
    for i, v in enumerate(speeds):
        for k, (a, s) in enumerate(cols):
            ax = axes[i, k]
            g = table[(table["speed"] == v) & (table["angle_deg"] == a) & (table["spin"] == s)]
            x = g.loc[g["outcome"] == "rebound", coeff].to_numpy(float)
            x = x[np.isfinite(x)]
            if x.size:
                ax.hist(x, bins=bins, color="tab:blue", alpha=0.8)
                ax.axvline(float(np.median(x)), color="k", lw=1)
            counts = g["outcome"].value_counts()
            note = " ".join(f"{kind[0].upper()}{int(counts.get(kind, 0))}" for kind in OUTCOMES)
            if not x.size:
                note += "\n(none defined)" if coeff != "e_t" or a != 0 else "\n(undefined at normal incidence)"
            ax.text(0.97, 0.95, note, transform=ax.transAxes, ha="right", va="top", fontsize=7,
                    bbox={"facecolor": "white", "alpha": 0.8, "linewidth": 0})
            ax.yaxis.get_major_locator().set_params(integer=True)
            ax.grid(alpha=0.3)
            if i == 0:
                ax.set_title(_column_label(a, s, spins), fontsize=9)
            if k == 0:
                ax.set_ylabel(f"{v:g} m/s\ncount", fontsize=8)
            if i == len(speeds) - 1:
                ax.set_xlabel(LABELS[coeff], fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle(f"{LABELS[coeff]}: rebounds per condition (R rebounds, D deflections, B burials; "
                 "line: median)", fontsize=9)
    fig.text(0.99, 0.005, name, ha="right", va="bottom", fontsize=7, color="grey")
    fig.tight_layout(rect=(0, 0.02, 1, 0.96))
    return fig


def _bands(quantiles: pd.DataFrame, name: str) -> plt.Figure:
    cols = _columns(quantiles)
    spins = len({s for _, s in cols})
    colours = distinct_colours(len(cols))
    fig, axes = plt.subplots(2, 2, figsize=(10.0, 7.0), squeeze=False)
    for ax, coeff in zip(axes.flat, FIGURE_COEFFICIENTS):
        for (a, s), colour in zip(cols, colours):
            q = quantiles[(quantiles["angle_deg"] == a) & (quantiles["spin"] == s)].sort_values("speed")
            ok = q[f"{coeff}_n"].to_numpy() > 0
            if not ok.any():
                continue
            q = q[ok]
            v = q["speed"].to_numpy(float)
            ax.fill_between(v, q[f"{coeff}_q05"], q[f"{coeff}_q95"], color=colour, alpha=0.12, lw=0)
            ax.fill_between(v, q[f"{coeff}_q25"], q[f"{coeff}_q75"], color=colour, alpha=0.3, lw=0)
            ax.plot(v, q[f"{coeff}_q50"], "o-", color=colour, label=_column_label(a, s, spins))
        ax.set_xscale("log")
        speeds = sorted(quantiles["speed"].unique())
        ax.set_xticks(speeds)
        ax.set_xticklabels([f"{x:g}" for x in speeds])
        ax.minorticks_off()
        ax.set_xlabel("incidence speed (m/s)")
        ax.set_ylabel(LABELS[coeff], fontsize=9)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, title="incidence", title_fontsize=7)
    fig.suptitle("Rebounds: median (line), 25-75 % (dark) and 5-95 % (light) of each condition", fontsize=10)
    fig.text(0.99, 0.005, name, ha="right", va="bottom", fontsize=7, color="grey")
    fig.tight_layout(rect=(0, 0.02, 1, 0.96))
    return fig


def _outcomes(quantiles: pd.DataFrame, name: str) -> plt.Figure:
    q = quantiles.sort_values(["angle_deg", "spin", "speed"]).reset_index(drop=True)
    spins = q["spin"].nunique()
    labels = [f"{a:g} deg\n{v:g} m/s" + (f"\n{s:g} rad/s" if spins > 1 else "")
              for a, v, s in zip(q["angle_deg"], q["speed"], q["spin"])]
    fig, ax = plt.subplots(figsize=(max(6.0, 0.6 * len(q) + 1.5), 4.0))
    bottom = np.zeros(len(q))
    for kind in OUTCOMES:
        share = q[f"share_{kind}"].to_numpy(float)
        ax.bar(np.arange(len(q)), share, bottom=bottom, color=OUTCOME_COLOURS[kind], label=kind)
        bottom += share
    ax.set_xticks(np.arange(len(q)))
    ax.set_xticklabels(labels, fontsize=7)
    ax.set_ylabel("share of the realisations (-)")
    ax.set_ylim(0, 1)
    ax.set_title(f"Outcome at the exit from the bed ({int(q['n'].min())}-{int(q['n'].max())} runs "
                 "per condition)", fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.text(0.99, 0.005, name, ha="right", va="bottom", fontsize=7, color="grey")
    fig.tight_layout()
    return fig


def make_restitution_figures(table_dir: Path, out_dir: Path, name: str = "") -> list[Path]:
    """Draw :data:`RESTITUTION_FIGURES` from ``table_dir``'s restitution.csv and
    restitution_quantiles.csv into ``out_dir``; returns the written files."""
    table_dir, out_dir = Path(table_dir), Path(out_dir)
    table = pd.read_csv(table_dir / "restitution.csv")
    quantiles = pd.read_csv(table_dir / "restitution_quantiles.csv")
    name = name or str(table_dir)
    written: list[Path] = []
    for coeff in FIGURE_COEFFICIENTS:
        if coeff not in COEFFICIENTS:
            continue
        written += _save(_histograms(table, coeff, name), out_dir, f"hist_{coeff}")
    written += _save(_bands(quantiles, name), out_dir, "bands")
    written += _save(_outcomes(quantiles, name), out_dir, "outcomes")
    return written

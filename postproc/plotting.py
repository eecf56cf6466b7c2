"""The paper's figures (Bourrier, Nicot & Darve 2010, Figs. 2-7) and an energy budget, drawn
from the tables only (crowns.parquet, sample.parquet, summary.json), never from dumps.

Crowns are picked by their inner distance h in units of RM (h = k w: 0, 6, 12, 18 Rm for the
default w = 6 Rm); a requested crown absent from a small sample is skipped with a warning.
"Short" figures cover t <= min(t_end, SHORT_TIME = 0.1 s), the paper's short durations, which
also contain the KE-front crossing of the sample (summary ``front.t_crossed``, drawn as a
dotted line when present); "long" figures cover the whole run. Each figure is written as PNG and
PDF, atomically (temporary file + rename).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

from postproc.io.atomic import atomic_write  # noqa: E402
from postproc.layout import SUMMARY, table_path  # noqa: E402

log = logging.getLogger(__name__)

SHORT_TIME = 0.1  #: s, end of the "short durations" window
FORMATS = ("png", "pdf")
#: every figure :func:`make_figures` writes (as NAME.png and NAME.pdf), always all of them:
#: a figure with nothing to draw in a sample is written with a note
FIGURES = ("fig2a", "fig2b", "fig3", "fig4a", "fig4b", "fig5a", "fig5b", "fig6a", "fig6b",
           "fig7a", "fig7b", "energy_budget")


class Tables:
    """The tables of one analysed run, with crown lookup by h (in RM)."""

    def __init__(self, tables_dir: Path) -> None:
        tables_dir = Path(tables_dir)
        path = table_path(tables_dir, "crowns")
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no crowns table (run `postproc analyse` first)")
        self.crowns = pd.read_parquet(path)
        self.sample = pd.read_parquet(table_path(tables_dir, "sample"))
        meta = pq.read_schema(path).metadata or {}
        run = json.loads(meta.get(b"postproc.run", b"{}"))
        self.width = float(run.get("crown_width", self.crowns["r_outer"].iloc[0]))
        self.rm = self.width / float(run.get("crown_width_rm", 6.0))
        summary_path = tables_dir / SUMMARY
        self.summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
        check_generation(tables_dir, self.summary)
        self.t_end = float(self.sample["time"].max())
        self.t_short = min(self.t_end, SHORT_TIME)
        # the run each figure names: its scene (live runs record it), else its folder
        self.name = str(run.get("scene_name") or Path(str(run.get("run_dir", tables_dir))).parent.name
                        or tables_dir.resolve().parent.name)

    def crown(self, h_rm: float) -> pd.DataFrame | None:
        """Rows of the crown whose inner distance is ``h_rm`` RM (None, logged, if absent)."""
        k = int(round(h_rm * self.rm / self.width))
        if abs(k * self.width - h_rm * self.rm) > 1e-6 * self.width:
            log.warning("h = %g Rm is not a crown boundary (w = %g Rm): skipped", h_rm,
                        self.width / self.rm)
            return None
        rows = self.crowns[self.crowns["crown"] == k]
        if rows.empty or rows["n_particles"].max() == 0 if "n_particles" in rows else rows.empty:
            log.warning("no crown at h = %g Rm in this sample: curve skipped", h_rm)
            return None
        return rows.sort_values("time")

    def crowns_h(self) -> list[float]:
        """Inner distances (RM) of every crown with grains."""
        ks = sorted(self.crowns["crown"].unique())
        return [k * self.width / self.rm for k in ks
                if self.crowns.loc[self.crowns["crown"] == k, "n_particles"].max() > 0]


def check_generation(tables_dir: Path, summary: dict) -> None:
    """Refuse tables of two passes: every table must carry summary.json's generation id (a pass
    writes its tables, then summary.json last; a pass killed in between leaves a mix)."""
    want = (summary.get("run") or {}).get("generation")
    if want is None:
        return  # tables written before generation ids existed
    for path in sorted(Path(tables_dir).glob("*.parquet")):
        meta = pq.read_schema(path).metadata or {}
        got = json.loads(meta.get(b"postproc.run", b"{}")).get("generation")
        if got != want:
            raise ValueError(f"{path}: written by another pass of `postproc analyse` than "
                             f"{Path(tables_dir) / SUMMARY} (generation {got} != {want}): "
                             "analyse the run again")


def _save(fig: plt.Figure, out_dir: Path, name: str) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in FORMATS:
        path = out_dir / f"{name}.{fmt}"
        atomic_write(path, lambda tmp, fmt=fmt: fig.savefig(
            tmp, format=fmt, dpi=150, bbox_inches="tight",
            metadata={"CreationDate": None} if fmt == "pdf" else None))
        written.append(path)
    plt.close(fig)
    return written


def _window(df: pd.DataFrame, t_max: float) -> pd.DataFrame:
    return df[df["time"] <= t_max]


def _axes(title: str, ylabel: str, run: str = "") -> tuple[plt.Figure, plt.Axes]:
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    if run:
        fig.text(0.99, 0.005, f"run: {run}", ha="right", va="bottom", fontsize=7, color="grey")
    return fig, ax


def distinct_colours(n: int) -> list:
    """``n`` colours, no two alike: tab10, then tab20, then evenly spaced on turbo."""
    if n <= 10:
        return [matplotlib.colormaps["tab10"](i) for i in range(n)]
    if n <= 20:
        return [matplotlib.colormaps["tab20"](i) for i in range(n)]
    return [matplotlib.colormaps["turbo"](x) for x in np.linspace(0.0, 1.0, n)]


def _finish(ax: plt.Axes, t: Tables, t_max: float) -> None:
    crossed = t.summary.get("front", {}).get("t_crossed")
    if crossed is not None and crossed <= t_max:
        ax.axvline(crossed, ls=":", color="grey", lw=0.8, label="KE front crosses sample")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)


def _crown_lines(t: Tables, name: str, title: str, ylabel: str, h_list: list[float],
                 columns: list[tuple[str, str]], t_max: float,
                 transform: Callable[[pd.DataFrame, str], np.ndarray] | None = None,
                 every: bool = False):
    fig, ax = _axes(title, ylabel, t.name)
    curves = []
    for h in h_list:
        rows = t.crown(h)
        if rows is None:
            continue
        rows = _window(rows, t_max)
        for col, label in columns:
            if col not in rows and transform is None:
                log.warning("column %s missing: curve skipped", col)
                continue
            y = transform(rows, col) if transform else rows[col].to_numpy()
            curves.append((rows["time"], y, f"{label}, h = {h:g} Rm" if len(h_list) > 1 else label))
    # one colour per curve: 12 crowns must not share the 10 colours of the default cycle
    for (x, y, label), colour in zip(curves, distinct_colours(len(curves))):
        ax.plot(x, y, lw=1.0, color=colour, label=label)
    drawn = len(curves)
    if drawn == 0 and not every:
        plt.close(fig)
        log.warning("figure %s: nothing to draw, skipped", name)
        return None
    if drawn == 0:
        # still written (every=True), so that every name of FIGURES is a file (a Snakemake target)
        log.warning("figure %s: nothing to draw in this sample (written empty, with a note)", name)
        ax.text(0.5, 0.5, "nothing to draw in this sample\n(no such crown or column)",
                ha="center", va="center", transform=ax.transAxes, color="grey")
    _finish(ax, t, t_max)
    return fig


def make_figures(tables_dir: Path, out_dir: Path, every: bool = False) -> list[Path]:
    """Draw every figure; returns the written files. A figure with nothing to draw in this
    sample (e.g. no crown at h = 12 Rm) is skipped, or with ``every`` written with a note, so
    that each name of :data:`FIGURES` is a file."""
    t = Tables(tables_dir)
    out_dir = Path(out_dir)
    s, long_ = t.t_short, t.t_end
    written: list[Path] = []
    specs = [
        ("fig2a", "Central crown (h = 0): strain and kinetic energy", "energy (J)", [0.0],
         [("es", "E_s"), ("ek", "E_k")], s, None),
        ("fig2b", "Kinetic energy of crowns at increasing h", "kinetic energy E_k (J)",
         t.crowns_h(), [("ek", "E_k")], s, None),
        ("fig3", "Kinetic energy of strongly / weakly loaded particles", "kinetic energy (J)",
         [12.0, 18.0], [("ek_strong_particles", "strongly loaded"),
                        ("ek_weak_particles", "weakly loaded")], s, None),
        ("fig4a", "Coordination number per crown", "coordination number z (-)", t.crowns_h(),
         [("z", "z")], s, None),
        ("fig4b", "Coordination number, crown h = 12 Rm", "coordination number z (-)", [12.0],
         [("z_strong", "strongly loaded"), ("z_weak", "weakly loaded"), ("z", "all")], s, None),
        ("fig5a", "Contacts, crown h = 12 Rm (short)", "number of contacts (-)", [12.0],
         [("n_contacts", "all"), ("n_strong", "strong"), ("n_weak", "weak")], s, None),
        ("fig5b", "Contacts, crown h = 12 Rm (long)", "number of contacts (-)", [12.0],
         [("n_contacts", "all"), ("n_strong", "strong"), ("n_weak", "weak")], long_, None),
        ("fig6a", "Cumulative transfers and openings, crown h = 12 Rm (short)",
         "cumulative number (-)", [12.0],
         [("strong_to_weak_cum", "strong -> weak"), ("weak_to_strong_cum", "weak -> strong"),
          ("openings_cum", "openings")], s, None),
        ("fig6b", "Cumulative transfers and openings, crown h = 12 Rm (long)",
         "cumulative number (-)", [12.0],
         [("strong_to_weak_cum", "strong -> weak"), ("weak_to_strong_cum", "weak -> strong"),
          ("openings_cum", "openings")], long_, None),
        ("fig7a", "Coordination number, crown h = 12 Rm (long)", "coordination number z (-)",
         [12.0], [("z", "all")], long_, None),
        ("fig7b", "Share of kinetic energy, crown h = 12 Rm (long)", "share of E_k (%)", [12.0],
         [("ek_strong_particles", "strongly loaded"), ("ek_weak_particles", "weakly loaded")],
         long_, _percent),
    ]
    for name, title, ylabel, hs, cols, t_max, transform in specs:
        fig = _crown_lines(t, name, title, ylabel, hs, cols, t_max, transform, every)
        if fig is not None:
            written += _save(fig, out_dir, name)
    written += _save(_budget(t), out_dir, "energy_budget")
    return written


def _percent(rows: pd.DataFrame, col: str) -> np.ndarray:
    ek = rows["ek"].to_numpy()
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(ek > 0, 100.0 * rows[col].to_numpy() / np.where(ek > 0, ek, 1.0), np.nan)


def _budget(t: Tables) -> plt.Figure:
    """Stacked energy terms vs time; their sum is e_input + e_spring_source - ep_gravity."""
    d = t.sample.sort_values("time")
    fig, ax = _axes("Energy budget (whole sample)" + _outcome_text(t.summary), "energy (J)", t.name)
    terms = [("ek_projectile", "E_k projectile"), ("ek_material", "E_k material"),
             ("es", "E_s (contacts + walls)"), ("w_friction", "W friction")]
    ax.stackplot(d["time"], *[d[c].to_numpy() for c, _ in terms],
                 labels=[lab for _, lab in terms], alpha=0.8)
    ax.plot(d["time"], d["ep_gravity"], color="k", lw=1.0, label="E_p gravity (change)")
    ax.plot(d["time"], d["e_input"], color="k", ls="--", lw=1.0, label="E_input")
    if "e_spring_source" in d.columns:
        ax.plot(d["time"], d["e_input"] + d["e_spring_source"], color="k", ls=":", lw=1.0,
                label="E_input + S (tangential spring source)")
    ax.legend(fontsize=8, loc="center right")
    return fig


def _outcome_text(summary: dict) -> str:
    """The projectile's outcome for a title: its class, and restitution for a rebound."""
    outcome = (summary.get("projectile") or {}).get("outcome") or {}
    kind = outcome.get("class")
    if not kind:
        return ""
    if kind == "rebound" and outcome.get("restitution_normal") is not None:
        return (f"\nprojectile: rebound at {1e3 * outcome['rebound_time']:.1f} ms, normal restitution "
                f"{outcome['restitution_normal']:.3f}")
    if kind == "deflection" and outcome.get("deflection_deg") is not None:
        return f"\nprojectile: deflected by {outcome['deflection_deg']:.0f} deg (no rebound)"
    return f"\nprojectile: {kind}"

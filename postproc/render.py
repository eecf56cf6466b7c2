"""Off-screen pictures of a run: particles, force chains, crowns and walls (pyvista).

``postproc render RUN_DIR --out DIR [--times t1,t2,...] [--color speed|ek] [--tables DIR]
[--movie gif]`` writes ``snapshot_<step>.png`` for each requested time (the nearest dump frame)
and, with ``--movie gif``, ``movie.gif``.

* Grains: flat discs of their true radius, coloured by speed [m/s] on a fixed range,
  0 .. :data:`SPEED_RANGE` = 5 m/s in every picture and run (``--vmax`` to change it; faster
  grains in orange, the "above" box of the colour bar), or by kinetic energy [J] (log, 6
  decades below the decade above the largest grain value). The colour bars have round labels
  (fifths of a round top value).
* The projectile: a red disc with a black rim, drawn above the chains, its speed in the title.
* Force chains: one quad per touching contact from centre to centre, width 0.8 Rm x Fn / top,
  coloured by Fn [N] on 0 .. top, the round value (1, 2, 2.5, 5 x 10^k) at or above the
  largest Fn of the pictured frames (projectile contacts included).
* Units in parentheses everywhere, as in the figures (VTK's colour bar shows [..] as (..)).
* No VTK warning in the log: without an X server VTK renders off-screen by itself.
* Crown outlines (thin black, from :func:`postproc.vtk.crowns_polydata`) and walls (thick grey).
* View from +z, parallel projection, axes in m, colour bars with units, a title with t and step.

Default times: the first dump frame (before the impact), the KE peak of crown 1 within the
propagation window (the first :data:`postproc.summary.PEAK_WINDOW` = 0.1 s, as
``summary.json``'s ``ke_peak_time``: later maxima are ejecta and the projectile falling back;
from ``crowns.parquet`` of ``--tables``, else one particle-only pass over those frames) and the
last frame. The GIF is assembled with Pillow (already a matplotlib dependency; imageio is not
installed), from ``--movie-frames`` frames evenly spaced over the dump.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Sequence

import numpy as np

from postproc.geometry import crown_sum
from postproc.io.atomic import atomic_write
from postproc.layout import table_path
from postproc.run import Run
from postproc.state import FrameState
from postproc.summary import PEAK_WINDOW
from postproc.vtk import crowns_polydata, sample_extent, walls_polydata

log = logging.getLogger(__name__)

CHAIN_WIDTH_RM = 0.8  #: width of the strongest chain, in Rm
BACKGROUND = "white"


def _particle_cmap():
    """matplotlib Blues without its near-white quarter: grains at rest stay visible."""
    import matplotlib
    from matplotlib.colors import ListedColormap

    return ListedColormap(matplotlib.colormaps["Blues"](np.linspace(0.25, 1.0, 256)))


#: default top of the speed colour range [m/s]: the same in every picture and run (grains
#: faster than it take the over-range colour, marked on the colour bar)
SPEED_RANGE = 5.0
OVER_COLOR = "orange"  #: grains above the colour range
PROJECTILE_COLOR = "red"  #: the projectile: a red disc with a black rim, not in the colour map
N_LABELS = 6  #: colour bar labels: 0, 1/5, ..., 1 of a round top value


def nice_ceil(value: float) -> float:
    """The smallest of 1, 2, 2.5, 5 x 10^k at least ``value`` (> 0): a top value whose fifths
    are round colour-bar labels."""
    if not np.isfinite(value) or value <= 0:
        return 1.0
    exp = np.floor(np.log10(value))
    for m in (1.0, 2.0, 2.5, 5.0, 10.0):
        top = m * 10.0 ** exp
        if top >= value * (1 - 1e-12):
            return float(top)
    return float(10.0 ** (exp + 1))


def round_axis(lo: float, hi: float, ticks: int = 6) -> tuple[float, float, int]:
    """``(lo', hi', n)``: the multiples of a round step (1, 2, 2.5, 5 x 10^k, about ``ticks``
    labels) nearest inside [lo, hi], and the number of labels from lo' to hi'."""
    step = nice_ceil((hi - lo) / max(1, ticks - 1))
    if step / 2 >= (hi - lo) / max(1, ticks):  # keep at least ``ticks - 1`` labels inside
        step = nice_ceil(step / 2.5)
    lo_r, hi_r = np.ceil(lo / step - 1e-9) * step, np.floor(hi / step + 1e-9) * step
    return float(lo_r) + 0.0, float(hi_r) + 0.0, int(round((hi_r - lo_r) / step)) + 1


def _quiet_vtk() -> None:
    """No VTK warning on stderr (render.log): without an X server VTK warns ``bad X server
    connection`` and renders off-screen anyway."""
    try:
        from vtkmodules.vtkCommonCore import vtkLogger, vtkObject
    except ImportError:  # pragma: no cover
        return
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)
    vtkObject.GlobalWarningDisplayOff()


def _atomic_png(image: np.ndarray, path: Path) -> Path:
    from PIL import Image

    return atomic_write(path, lambda tmp: Image.fromarray(image).save(tmp, format="PNG", optimize=True))


def chain_quads(s: FrameState, fn_max: float, width: float):
    """pyvista.PolyData: one quad per touching contact, width ``width * Fn / fn_max``; cell ``fn``."""
    import pyvista as pv

    i, j = s.rows
    m = len(s.c)
    if m == 0:
        return None
    p = s.p
    a = np.column_stack([p.x[i], p.y[i]])
    b = np.column_stack([p.x[j], p.y[j]])
    g = s.geometry
    t = np.column_stack([-g["ny"], g["nx"]])
    h = (0.5 * width * g["fn"] / fn_max)[:, None] * t
    z = 1e-3 * width  # above the discs
    corners = np.stack([a + h, b + h, b - h, a - h], axis=1).reshape(-1, 2)
    pts = np.column_stack([corners, np.full(len(corners), z)])
    faces = np.column_stack([np.full(m, 4), np.arange(4 * m).reshape(m, 4)]).ravel()
    quads = pv.PolyData(pts, faces=faces)
    quads.cell_data["fn"] = g["fn"]
    return quads


def disc_glyphs(s: FrameState, values: np.ndarray, name: str, keep: np.ndarray | None = None,
                z: float = 0.0):
    """Flat discs (radius 1 disc scaled by ``radius``) at the particle centres (``keep``: a
    mask of the particles drawn)."""
    import pyvista as pv

    p = s.p
    keep = np.ones(len(p), dtype=bool) if keep is None else keep
    pts = pv.PolyData(np.column_stack([p.x[keep], p.y[keep], np.full(int(keep.sum()), z)]))
    pts.point_data["radius"] = p.radius[keep]
    pts.point_data[name] = values[keep]
    disc = pv.Disc(center=(0, 0, 0), inner=0.0, outer=1.0, normal=(0, 0, 1), r_res=1, c_res=32)
    return pts.glyph(geom=disc, scale="radius", factor=1.0, orient=False)


def _values(s: FrameState, color: str) -> np.ndarray:
    if color == "speed":
        return np.hypot(s.p.vx, s.p.vy)
    tr, rot = s.ek_parts
    return tr + rot


def ke_peak_time_from_frames(run: Run, crown: int = 1) -> float:
    """Time [s] of the largest kinetic energy of ``crown`` within the first PEAK_WINDOW s (one
    particle-only pass over those frames), as ``summary.json``'s ``ke_peak_time``."""
    best, best_t = -1.0, 0.0
    early = np.flatnonzero(run.steps * run.dt <= PEAK_WINDOW)
    for s in run.frames(early, contacts=False):
        tr, rot = s.ek_parts
        ek = crown_sum(s.particle_crown, tr + rot, run.crowns.n)
        if crown < run.crowns.n and ek[crown] > best:
            best, best_t = float(ek[crown]), s.step * run.dt
    return best_t


def ke_peak_time_from_tables(tables_dir: Path, crown: int = 1) -> float:
    """Time [s] of the largest ``ek`` of ``crown`` in crowns.parquet within PEAK_WINDOW."""
    import pandas as pd

    df = pd.read_parquet(table_path(tables_dir, "crowns"), columns=["time", "crown", "ek"])
    df = df[(df.crown == crown) & (df.time <= PEAK_WINDOW)]
    if df.empty:
        raise ValueError(f"{tables_dir}/crowns.parquet has no crown {crown}")
    return float(df.time.iloc[int(np.argmax(df.ek.to_numpy()))])


class Scene:
    """Static actors and colour ranges shared by all pictures of one call."""

    def __init__(self, ctx: Run, color: str, vmax: float, fn_max: float,
                 window_size: tuple[int, int]) -> None:
        self.ctx = ctx
        self.color = color
        self.vmax = vmax
        self.fn_max = fn_max
        self.window_size = window_size
        self.crowns = crowns_polydata(ctx)
        self.walls = walls_polydata(ctx)
        rm = float(ctx.params["RM"])
        self.chain_width = CHAIN_WIDTH_RM * rm
        xmin, xmax, ymin, ymax = sample_extent(ctx)
        self.bounds = (xmin - rm, xmax + rm, ymin - rm, ymax + 4 * rm)
        # the axes run between multiples of a round tick step: every tick label is round
        (x0, x1, self.n_xlabels), (y0, y1, self.n_ylabels) = (
            round_axis(xmin - rm, xmax + rm), round_axis(ymin - rm, ymax + 4 * rm))
        self.axes_bounds = (x0, x1, y0, y1)

    def image(self, s: FrameState) -> np.ndarray:
        import pyvista as pv

        pl = pv.Plotter(off_screen=True, window_size=list(self.window_size))
        pl.set_background(BACKGROUND)
        grain = s.is_grain
        vals = _values(s, self.color)
        label_fmt = "%.3g"
        if self.color == "speed":
            name = f"grain speed (m/s), 0-{self.vmax:g}"
            clim, log_scale, shown = (0.0, self.vmax), False, vals
        else:
            floor = self.vmax * 1e-6
            name = "grain kinetic energy (J)"
            clim, log_scale, shown = (floor, self.vmax), True, np.maximum(vals, floor)
        bar = dict(title=name, vertical=True, position_x=0.88, position_y=0.1, height=0.8,
                   width=0.04, color="black", title_font_size=14, label_font_size=12,
                   fmt=label_fmt, n_labels=N_LABELS, above_label="above")
        if grain.any():
            pl.add_mesh(disc_glyphs(s, shown, name, grain), scalars=name, cmap=_particle_cmap(),
                        clim=clim, log_scale=log_scale, above_color=OVER_COLOR,
                        scalar_bar_args=bar, lighting=False)
        quads = chain_quads(s, self.fn_max, self.chain_width)
        if quads is not None:
            fbar = dict(title="Fn (N)", vertical=True, position_x=0.02, position_y=0.1,
                        height=0.8, width=0.04, color="black", title_font_size=14,
                        label_font_size=12, fmt="%.3g", n_labels=N_LABELS)
            pl.add_mesh(quads, scalars="fn", cmap="YlOrRd", clim=(0.0, self.fn_max),
                        scalar_bar_args=fbar, lighting=False)
        if (~grain).any():
            # the projectile: its own colour, a black rim, above the chains
            proj = disc_glyphs(s, vals, "projectile", ~grain, z=2e-3 * self.chain_width)
            pl.add_mesh(proj, color=PROJECTILE_COLOR, lighting=False, show_scalar_bar=False)
            rim = proj.extract_feature_edges(boundary_edges=True, feature_edges=False,
                                             manifold_edges=False, non_manifold_edges=False)
            pl.add_mesh(rim.translate((0.0, 0.0, 1e-3 * self.chain_width)), color="black",
                        line_width=2, lighting=False)
        lift = np.array([0.0, 0.0, 2e-3 * self.chain_width])
        if self.crowns.n_points:
            pl.add_mesh(self.crowns.translate(lift), color="black", line_width=1.5,
                        lighting=False)
        if self.walls.n_points:
            pl.add_mesh(self.walls.translate(lift), color="dimgray", line_width=5,
                        lighting=False)
        t = s.step * self.ctx.dt
        pv_speed = float(np.hypot(s.p.vx[~grain], s.p.vy[~grain]).max()) if (~grain).any() else None
        note = f"   projectile (red) {pv_speed:.3g} m/s" if pv_speed is not None else ""
        pl.add_text(f"t = {t:.4f} s  (step {s.step}){note}", position="upper_edge", font_size=12,
                    color="black")
        x0, x1, y0, y1 = self.bounds
        ax0, ax1, ay0, ay1 = self.axes_bounds
        pl.show_bounds(bounds=(ax0, ax1, ay0, ay1, 0.0, 0.0), xtitle="x (m)", ytitle="y (m)",
                       show_zaxis=False, show_zlabels=False, color="black", location="front",
                       font_size=10, ticks="outside", grid=False, n_xlabels=self.n_xlabels,
                       n_ylabels=self.n_ylabels, fmt="%.4g")
        pl.view_xy()
        pl.enable_parallel_projection()
        pl.reset_camera(bounds=(x0, x1, y0, y1, 0.0, 0.0))
        # fit the sample in the window with room for the two colour bars
        aspect = self.window_size[0] / self.window_size[1]
        half_h = 0.5 * (y1 - y0)
        half_w = 0.5 * (x1 - x0)
        pl.camera.parallel_scale = 1.12 * max(half_h, half_w / (0.72 * aspect))
        img = pl.screenshot(return_img=True)
        pl.close()
        return img


def _nearest(steps: np.ndarray, dt: float, times: Sequence[float]) -> list[int]:
    t = steps * dt
    return sorted({int(np.argmin(np.abs(t - x))) for x in times})


def render_run(run_dir: Path, out_dir: Path, times: Sequence[float] | None = None,
               color: str = "speed", tables_dir: Path | None = None, movie: str | None = None,
               movie_frames: int = 60, window_size: tuple[int, int] = (1200, 700),
               crown_width_rm: float | None = None, value_max: float | None = None) -> list[Path]:
    """Render snapshots (and an optional GIF) of a run; returns the written paths.
    ``value_max``: top of the grains' colour range (default: :data:`SPEED_RANGE` m/s for
    speed, the decade above the largest grain value for ek)."""
    import pyvista as pv

    pv.OFF_SCREEN = True
    if color not in ("speed", "ek"):
        raise ValueError(f"color must be 'speed' or 'ek', got {color!r}")
    run = Run.open(Path(run_dir), crown_width_rm)
    if not run.has_frames:
        raise FileNotFoundError(f"{run_dir}: no particles.dump")
    steps = run.steps
    if times is None:
        peak = (ke_peak_time_from_tables(tables_dir) if tables_dir is not None
                else ke_peak_time_from_frames(run))
        times = [float(steps[0] * run.dt), peak, float(steps[-1] * run.dt)]
        log.info("default times: first frame, KE peak of crown 1 (%.5f s), last frame", peak)
    snap = _nearest(steps, run.dt, times)
    movie_idx = (sorted(set(np.linspace(0, len(steps) - 1, max(2, movie_frames)).round()
                            .astype(int).tolist())) if movie else [])
    wanted = sorted(set(snap) | set(movie_idx))
    # colour ranges from the snapshot frames (first pass, parsed once more for the pictures)
    _quiet_vtk()
    vmax, fn_max = 0.0, 0.0
    for s in run.frames(snap):
        g = s.is_grain
        vals = _values(s, color)
        vmax = max(vmax, float(vals[g].max()) if g.any() else 0.0)
        if len(s.c):
            fn_max = max(fn_max, float(s.geometry["fn"].max()))
    # stated, round colour ranges: speed 0 .. SPEED_RANGE (or --vmax) in every run, faster
    # grains in the over-range colour; kinetic energy up to the decade above; Fn up to a round value
    if value_max is not None:
        vmax = float(value_max)
    elif color == "speed":
        vmax = SPEED_RANGE
    else:
        vmax = 10.0 ** np.ceil(np.log10(vmax)) if vmax > 0 else 1.0
    log.info("colour range: %s 0 .. %g %s; Fn 0 .. %g N", color, vmax,
             "m/s" if color == "speed" else "J", nice_ceil(fn_max))
    scene = Scene(run, color, vmax, nice_ceil(fn_max), window_size)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    frames = []
    width = max(6, len(str(int(steps.max()))))
    snap_set = set(snap)
    for k, s in zip(wanted, run.frames(wanted)):
        img = scene.image(s)
        if k in snap_set:
            written.append(_atomic_png(img, out_dir / f"snapshot_{int(s.step):0{width}d}.png"))
        if k in movie_idx:
            frames.append(img)
    if movie == "gif" and frames:
        written.append(_write_gif(frames, out_dir / "movie.gif"))
    return written


def _write_gif(frames: list[np.ndarray], path: Path, duration_ms: int = 100) -> Path:
    from PIL import Image

    imgs = [Image.fromarray(f).convert("P", palette=Image.Palette.ADAPTIVE, colors=128)
            for f in frames]
    return atomic_write(path, lambda tmp: imgs[0].save(tmp, format="GIF", save_all=True,
                                                       append_images=imgs[1:],
                                                       duration=duration_ms, loop=0, optimize=True))

"""From a run folder to tables: open the dumps, fix the impact point and crowns, run the
analyses in one pass and write the tables.

Only the frames up to the first impact frame are parsed twice (a short pre-scan finds the
impact point, which the crowns of every frame need); all other frames are parsed exactly once.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np
import pandas as pd

from postproc.analysis.base import AnalysisBase, Runner, RunContext
from postproc.analysis.coordination import Coordination
from postproc.analysis.energies import Energies
from postproc.analysis.events import Events
from postproc.analysis.networks import Networks
from postproc.analysis.projectile import Projectile, projectile_table_from_log
from postproc.frames import ContactFrame, ParticleFrame, iter_frames
from postproc.geometry import Crowns, ImpactPoint, fallback_impact_point
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS, PROJECTILE_COLUMNS
from postproc.io.dump import DumpError, DumpReader
from postproc.material import Material
from postproc.stability import check_sample_table
from postproc.state import FrameState
from postproc.summary import summarise
from postproc import tables
from postproc.walls import Walls

log = logging.getLogger(__name__)

ANALYSES: dict[str, type[AnalysisBase]] = {
    "energies": Energies, "coordination": Coordination, "networks": Networks,
    "events": Events, "projectile": Projectile,
}
DEFAULT_ANALYSES = tuple(ANALYSES)


class IncompleteRunError(ValueError):
    """The run folder lacks run.json or a needed output."""


def load_run_json(run_dir: Path) -> dict[str, Any]:
    """Read RUN_DIR/run.json; its absence marks an incomplete run."""
    path = Path(run_dir) / "run.json"
    if not path.is_file():
        raise IncompleteRunError(f"{path} is missing: the run is incomplete (LIGGGHTS did not "
                                 "finish, or `postproc provenance` was not run)")
    return json.loads(path.read_text())


def read_projectile_log(path: Path) -> pd.DataFrame:
    """Read projectile.txt (a '#' title line, then PROJECTILE_COLUMNS rows)."""
    path = Path(path)
    with open(path) as handle:
        title = handle.readline().lstrip("#").split()
    expected = [c.header for c in PROJECTILE_COLUMNS]
    if title != expected:
        raise DumpError(f"{path}: columns {title} do not match the contract {expected}")
    df = pd.read_csv(path, sep=r"\s+", comment="#", header=None,
                     names=[c.name for c in PROJECTILE_COLUMNS], engine="c")
    for c in PROJECTILE_COLUMNS:
        df[c.name] = df[c.name].astype(c.dtype)
    return df


FREE_FLIGHT_RTOL = 1e-6  #: velocity departure from free flight that marks an impact (dump: 9 digits)


def find_impact(particles: DumpReader, contacts: DumpReader | None,
                params: dict[str, Any], dt: float = 0.0) -> tuple[ImpactPoint, int | None]:
    """Pre-scan for the first impact frame.

    The first impact frame is the first particle frame in which the projectile touches a grain
    or a wall, or in which its velocity departs from free flight since release
    (|v - v_ballistic| > 1e-6 |v_release|; a collision can start and end between two dump
    frames). The impact point is (x_p, y_p - r_p) at that frame when the projectile touches a
    grain there, else the deck's analytic first-touch point of run.json (x_impact,
    y_touch - r_p), because the frame's position is then after the collision.

    Returns
    -------
    (ImpactPoint, step of the first impact frame or None)
    """
    fallback = fallback_impact_point(params) if "x_impact" in params else None
    if len(particles) == 0:
        return fallback, None  # type: ignore[return-value]
    first = ParticleFrame.from_raw(particles.read(0))
    proj = first.id[first.is_projectile]
    if proj.size != 1:
        log.warning("no single projectile in the first frame: impact point from run.json")
        return fallback, None  # type: ignore[return-value]
    pid = int(proj[0])
    r0 = int(np.flatnonzero(first.id == pid)[0])
    v0 = np.array([first.vx[r0], first.vy[r0]])
    g = float(params.get("G_ACC", 9.81)) if int(params.get("GRAVITY", 0)) == 1 else 0.0
    cindex = {} if contacts is None else {int(s): k for k, s in enumerate(contacts.steps)}
    tol = FREE_FLIGHT_RTOL * max(float(np.hypot(*v0)), 1e-12)
    for k, step in enumerate(particles.steps):
        p = first if k == 0 else ParticleFrame.from_raw(particles.read(k))
        r = int(np.flatnonzero(p.id == pid)[0])
        touching = False
        j = cindex.get(int(step))
        if j is not None:
            c = ContactFrame.from_raw(contacts.read(j)).touching()  # type: ignore[union-attr]
            touching = bool(np.any((c.id1 == pid) | (c.id2 == pid)))
        t = (int(step) - int(particles.steps[0])) * dt
        ballistic = v0 + np.array([0.0, -g * t])
        deviated = float(np.hypot(p.vx[r] - ballistic[0], p.vy[r] - ballistic[1])) > tol
        if touching:
            point = ImpactPoint(float(p.x[r]), float(p.y[r] - p.radius[r]), int(step), "contact")
        elif deviated and fallback is not None:
            point = ImpactPoint(fallback.x, fallback.y, int(step), "run.json")
        elif deviated:
            point = ImpactPoint(float(p.x[r]), float(p.y[r] - p.radius[r]), int(step), "frame")
        else:
            continue
        log.info("first impact frame: step %d; impact point (%.4f, %.4f) m from %s",
                 step, point.x, point.y, point.source)
        return point, int(step)
    log.warning("the projectile never touches: impact point from run.json")
    return fallback, None  # type: ignore[return-value]


def open_run(run_dir: Path, crown_width_rm: float = 6.0, allow_truncated: bool = False
             ) -> tuple[RunContext | None, DumpReader | None, DumpReader | None]:
    """Open a run: readers and the context (None when there is no particle dump)."""
    run_dir = Path(run_dir)
    info = load_run_json(run_dir)
    params = dict(info["params"])
    dt = float(info.get("dt", params.get("dt")))
    plog_path = run_dir / "projectile.txt"
    plog = read_projectile_log(plog_path) if plog_path.is_file() else None
    ppath, cpath = run_dir / "particles.dump", run_dir / "contacts.dump"
    if not ppath.is_file():
        return (RunContext(params, dt, None, Material.from_params(params), Walls.none(),  # type: ignore[arg-type]
                           fallback_impact_point(params), None, None, plog, 0.0), None, None)
    preader = DumpReader(ppath, PARTICLE_COLUMNS, allow_truncated=allow_truncated)
    creader = DumpReader(cpath, CONTACT_COLUMNS, allow_truncated=allow_truncated) \
        if cpath.is_file() else None
    if len(preader) == 0:
        raise DumpError(f"{ppath}: no complete frame")
    material = Material.from_params(params)
    walls = Walls.from_params(params)
    impact, impact_step = find_impact(preader, creader, params, dt)
    p0 = ParticleFrame.from_raw(preader.read(0))
    c0 = None
    if creader is not None and p0.step in set(creader.steps.tolist()):
        c0 = ContactFrame.from_raw(creader.read(int(np.searchsorted(creader.steps, p0.step))))
    grains = ~p0.is_projectile
    width = crown_width_rm * float(params["RM"])
    crowns = Crowns.covering(impact, width, p0.x[grains], p0.y[grains], p0.radius[grains])
    release = FrameState(p0, c0, crowns, material, walls)
    g = float(params.get("G_ACC", 9.81)) if int(params.get("GRAVITY", 0)) == 1 else 0.0
    ctx = RunContext(params, dt, crowns, material, walls, impact, impact_step, release, plog, g)
    return ctx, preader, creader


def states(ctx: RunContext, preader: DumpReader, creader: DumpReader | None
           ) -> Iterator[FrameState]:
    """FrameState of every particle frame, in order."""
    for pframe, cframe in iter_frames(preader, creader):
        yield FrameState(pframe, cframe, ctx.crowns, ctx.material, ctx.walls)


def analyse(run_dir: Path, out_dir: Path, analyses: Sequence[str] = DEFAULT_ANALYSES,
            crown_width_rm: float = 6.0, allow_truncated: bool = False,
            progress: Callable[[Iterable, int], Iterable] | None = None) -> dict[str, Path]:
    """Analyse a run folder and write the tables.

    Parameters
    ----------
    run_dir : Path
        Folder of a finished impact run (with run.json).
    out_dir : Path
        Tables folder (created).
    analyses : sequence of str
        Names among :data:`ANALYSES`.
    crown_width_rm : float
        Crown width in units of RM.
    allow_truncated : bool
        Read only the complete frames of truncated dumps.
    progress : callable, optional
        ``progress(iterable, total)`` wrapper (the CLI passes tqdm).

    Returns
    -------
    dict
        Table name -> written path.
    """
    unknown = [a for a in analyses if a not in ANALYSES]
    if unknown:
        raise ValueError(f"unknown analyses {unknown}; choose from {list(ANALYSES)}")
    out_dir = Path(out_dir)
    ctx, preader, creader = open_run(Path(run_dir), crown_width_rm, allow_truncated)
    written: dict[str, Path] = {}
    meta = {"run_dir": str(Path(run_dir).resolve()), "crown_width_rm": crown_width_rm,
            "analyses": list(analyses)}
    if preader is None:
        if ctx.projectile_log is None:
            raise IncompleteRunError(f"{run_dir}: neither particles.dump nor projectile.txt")
        df = tables.projectile_table(projectile_table_from_log(ctx.projectile_log, ctx.params,
                                                               ctx.dt))
        written["projectile"] = out_dir / "projectile.parquet"
        tables.write_parquet(df, written["projectile"], "projectile", meta)
        summary = summarise(None, None, df, ctx.params, ctx.impact, None)
        written["summary"] = out_dir / "summary.json"
        tables.write_json(summary, written["summary"])
        return written
    objs = [ANALYSES[a]() for a in analyses]
    wrap = None if progress is None else (lambda it: progress(it, len(preader)))
    runner = Runner(objs, progress=wrap).run(states(ctx, preader, creader), ctx)
    steps = runner.steps
    crown_cols: dict[str, np.ndarray] = {}
    sample_cols: dict[str, np.ndarray] = {}
    proj_df = None
    for a in objs:
        crown_cols.update(a.results.crowns)
        sample_cols.update(a.results.sample)
        if "projectile" in a.results.tables:
            proj_df = a.results.tables["projectile"]
    meta.update({"impact_x": ctx.impact.x, "impact_y": ctx.impact.y,
                 "impact_step": ctx.impact_step, "impact_source": ctx.impact.source,
                 "crown_width": ctx.crowns.width, "n_crowns": ctx.crowns.n})
    cdf = tables.crowns_table(steps, ctx.dt, ctx.crowns.r_inner, ctx.crowns.r_outer, crown_cols)
    sdf = tables.sample_table(steps, ctx.dt, sample_cols)
    check_sample_table(sdf, run_dir)  # an unstable run is refused: no table is written
    out_dir.mkdir(parents=True, exist_ok=True)
    written["crowns"] = out_dir / "crowns.parquet"
    written["sample"] = out_dir / "sample.parquet"
    tables.write_parquet(cdf, written["crowns"], "crowns", meta)
    tables.write_parquet(sdf, written["sample"], "sample", meta)
    if proj_df is not None:
        proj_df = tables.projectile_table(proj_df)
        written["projectile"] = out_dir / "projectile.parquet"
        tables.write_parquet(proj_df, written["projectile"], "projectile", meta)
    summary = summarise(cdf, sdf, proj_df, ctx.params, ctx.impact, ctx.impact_step)
    summary["run"] = meta
    written["summary"] = out_dir / "summary.json"
    tables.write_json(summary, written["summary"])
    return written

"""From a run to tables: one pass of the registered analyses, then the tables and summary.

:func:`analyse` opens the run (:class:`postproc.run.Run`), feeds every frame to every requested
analysis in one pass (:class:`postproc.analysis.base.Runner`), assembles each table from the
columns the analyses declare, refuses an unstable run, and writes the tables and
``summary.json``. Only the frames up to the first impact frame are parsed twice (the pre-scan
for the impact point, which the crowns of every frame need).
"""

from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import pandas as pd

import postproc.analysis  # noqa: F401  (registers every analysis)
from postproc import tables
from postproc.analysis.base import FRAME_TABLES, AnalysisBase, Runner, build, table_analyses
from postproc.analysis.projectile import projectile_table_from_log
from postproc.layout import SUMMARY, table_path
from postproc.run import IncompleteRunError, Run
from postproc.settings import resolve as resolve_settings
from postproc.stability import check_sample_table
from postproc.summary import summarise

log = logging.getLogger(__name__)

DEFAULT_ANALYSES = table_analyses()


def assemble(run: Run, steps, analyses: Sequence[AnalysisBase]) -> dict[str, pd.DataFrame]:
    """Tables from concluded analyses: frame tables from their columns, others as built.

    A column produced by two analyses is an error (the registry already refuses two
    declarations of it; this also catches an analysis producing what it did not declare).
    """
    frame_cols: dict[str, dict[str, Any]] = {t: {} for t in FRAME_TABLES}
    owner: dict[tuple[str, str], str] = {}
    out: dict[str, pd.DataFrame] = {}
    for a in analyses:
        for table in a.columns:
            value = a.table_columns(table)
            if table in FRAME_TABLES:
                for name, arr in value.items():
                    if (table, name) in owner:
                        raise ValueError(f"table {table}: column '{name}' produced by both "
                                         f"'{owner[table, name]}' and '{a.name}'")
                    owner[table, name] = a.name
                    frame_cols[table][name] = arr
            else:
                if table in out:
                    raise ValueError(f"table {table} produced by two analyses")
                out[table] = tables.frame_table(table, value)
    if frame_cols["crowns"]:
        out["crowns"] = tables.crowns_table(steps, run.dt, run.crowns.r_inner, run.crowns.r_outer,
                                            frame_cols["crowns"])
    if frame_cols["sample"]:
        out["sample"] = tables.sample_table(steps, run.dt, frame_cols["sample"])
    return out


def analyse(run_dir: Path, out_dir: Path, analyses: Sequence[str] = DEFAULT_ANALYSES,
            crown_width_rm: float | None = None, allow_truncated: bool = False,
            progress: Callable[[Iterable, int], Iterable] | None = None) -> dict[str, Path]:
    """Analyse a run folder and write the tables.

    Parameters
    ----------
    run_dir : Path
        Folder of a finished impact run (with run.json).
    out_dir : Path
        Tables folder (created).
    analyses : sequence of str
        Registered analysis names (:data:`postproc.analysis.base.REGISTRY`).
    crown_width_rm : float, optional
        Crown width in units of RM (default: the run's scene, else 6).
    allow_truncated : bool
        Read only the complete frames of truncated dumps.
    progress : callable, optional
        ``progress(iterable, total)`` wrapper (the CLI passes tqdm).

    Returns
    -------
    dict
        Table name -> written path (``summary`` last).
    """
    objs = build(analyses)
    out_dir = Path(out_dir)
    run = Run.open(Path(run_dir), crown_width_rm, allow_truncated)
    meta: dict[str, Any] = {"run_dir": str(Path(run_dir).resolve()), "mode": "files",
                            "crown_width_rm": run.crown_width_rm, "analyses": list(analyses)}
    meta.update(_completeness(run, allow_truncated))
    if not run.has_frames:
        return _projectile_only(run, out_dir, meta)
    wrap = None if progress is None else (lambda it: progress(it, run.n_frames))
    runner = Runner(objs, progress=wrap).run(run.frames(), run)
    return write_tables(run, runner.steps, objs, out_dir, meta)


def _completeness(run: Run, allow_truncated: bool) -> dict[str, Any]:
    """Compare the frames found with those ``run.json`` recorded; refuse a difference unless
    ``allow_truncated`` (then the truncation is recorded in summary.json and the tables'
    metadata)."""
    recorded = (run.info.get("frames") or {}).get("particles.dump")
    found = run.n_frames
    out: dict[str, Any] = {"truncated": False}
    if run.has_frames and recorded is not None and found != recorded:
        if not allow_truncated:
            raise IncompleteRunError(f"{run.folder.particles}: {found} frames, run.json records "
                                     f"{recorded}: the dumps changed after the run (pass "
                                     "--allow-truncated to analyse the complete part)")
    if allow_truncated and run.has_frames:
        source = run.source
        readers = [r for r in (getattr(source, "particles", None), getattr(source, "contacts", None)) if r]
        cut = ((recorded is not None and found != recorded)
               or any(getattr(r, "was_truncated", False) for r in readers)
               or (readers and len(source) < len(readers[0])))
        if cut:
            out = {"truncated": True, "frames_analysed": found, "frames_recorded": recorded,
                   "last_step": int(run.steps[-1]) if found else None}
            log.warning("truncated run: %d frames analysed (run.json: %s), up to step %s",
                        found, recorded, out["last_step"])
    return out


def write_tables(run: Run, steps, analyses: Sequence[AnalysisBase], out_dir: Path,
                 extra: dict[str, Any] | None = None) -> dict[str, Path]:
    """Assemble the concluded analyses' tables, refuse an unstable run, write the tables and
    ``summary.json`` (last). ``steps``: the snapshot steps, one per recorded row."""
    settings = resolve_settings(run)
    # one id for the tables and summary.json of this pass, from everything they depend on (the
    # run, the analyses and settings, the code): a reader can tell tables of two different
    # passes apart (a pass killed between two renames over older tables), while two passes of
    # the same inputs give the same, byte-identical files
    meta: dict[str, Any] = {"generation": _generation(run, analyses, settings.public(), extra),
                            "crown_width_rm": run.crown_width_rm,
                            "analysis_settings": settings.public(),
                            "analyses": [a.name for a in analyses],
                            "resumed": int(run.params.get("RESUME", 0)) == 1, **(extra or {})}
    made = assemble(run, steps, analyses)
    meta.update({"impact_x": run.impact.x, "impact_y": run.impact.y,
                 "impact_step": run.impact_step, "impact_source": run.impact.source,
                 "crown_width": run.crowns.width, "n_crowns": run.crowns.n})
    if "sample" in made:
        check_sample_table(made["sample"], run.folder.root)  # unstable: no table is written
    written: dict[str, Path] = {}
    for name, df in made.items():
        written[name] = Path(out_dir) / f"{name}.parquet"
        tables.write_parquet(df, written[name], name, meta)
    summary = summarise(made.get("crowns"), made.get("sample"), made.get("projectile"),
                        run.params, run.impact, run.impact_step, made.get("peaks"),
                        settings=settings, first_contact=made.get("first_contact"))
    summary["run"] = meta
    written["summary"] = Path(out_dir) / SUMMARY
    tables.write_json(summary, written["summary"])
    return written


def _generation(run: Run, analyses: Sequence[AnalysisBase], settings: dict[str, Any],
                extra: dict[str, Any] | None) -> str:
    """Id of one pass's outputs: a hash of what they depend on (the run's record, the analyses,
    their settings, the crown width, the package version and the checkout's revision)."""
    from postproc import __version__
    from postproc.io.runinfo import git_revision

    key = {"run": run.info, "analyses": [a.name for a in analyses], "settings": settings,
           "crown_width_rm": run.crown_width_rm, "extra": extra or {}, "version": __version__,
           "git": git_revision()}
    return hashlib.sha256(json.dumps(key, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _projectile_only(run: Run, out_dir: Path, meta: dict[str, Any]) -> dict[str, Path]:
    """Tables of a run without particle dump: the projectile table from projectile.txt."""
    if run.projectile_log is None:
        raise IncompleteRunError(f"{run.folder.root}: neither particles.dump nor projectile.txt")
    df = tables.projectile_table(projectile_table_from_log(run.projectile_log, run.params, run.dt))
    written = {"projectile": table_path(out_dir, "projectile")}
    tables.write_parquet(df, written["projectile"], "projectile", meta)
    summary = summarise(None, None, df, run.params, run.impact, None)
    summary["run"] = {**meta, "resumed": int(run.params.get("RESUME", 0)) == 1}
    written["summary"] = out_dir / SUMMARY
    tables.write_json(summary, written["summary"])
    return written

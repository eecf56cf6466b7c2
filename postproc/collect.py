"""Collect the headline numbers of runs (a sweep, or any runs) into one table, one row per run.

``postproc collect RUN_DIR... --out CSV`` takes each run's folder: the impact folder
(``results/<run>/impact``, holding ``run.json``) or the run's folder above it
(``results/<run>``); it reads the run id from ``run.json`` (``scene_name``, else the folder)
and the numbers from the run's ``summary.json`` (``tables/summary.json`` beside or inside the
impact folder). The swept scene keys are the run's Hive partition folders
(``results/<scene>/sweep/speed=10/angle_deg=0`` gives the columns ``speed`` and ``angle_deg``),
then the projectile's outcome and, for a rebound only, its restitution (``projectile.outcome``),
the front speed, the energy check and the per-crown KE peaks of ``summary.json``. Units:
``<CSV stem>.units.json`` beside the CSV, column -> unit.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pandas as pd

from postproc.io.atomic import atomic_write_text
from postproc.io.runinfo import typed_value

#: columns taken from summary.json, name -> (path in the JSON, unit)
SUMMARY_COLUMNS: dict[str, tuple[tuple[str, ...], str]] = {
    # the projectile's outcome (rebound / deflection / burial): restitution for a rebound only
    "outcome": (("projectile", "outcome", "class"), "-"),
    "rebound_time": (("projectile", "outcome", "rebound_time"), "s"),
    "restitution_normal": (("projectile", "outcome", "restitution_normal"), "-"),
    "restitution_energy": (("projectile", "outcome", "restitution_energy"), "-"),
    "penetration": (("projectile", "penetration"), "m"),
    "front_speed": (("front", "speed"), "m/s"),
    "e_input": (("energy", "e_input"), "J"),
    "w_friction_final": (("energy", "w_friction_final"), "J"),
    "max_excess": (("energy", "max_excess"), "-"),
}
#: a Hive partition folder: ``key=value``
PARTITION = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)=([^/=]+)")


class CollectError(ValueError):
    """A run folder without what collect needs (run.json, summary.json)."""


def _get(data: dict[str, Any], path: tuple[str, ...]) -> Any:
    for key in path:
        if not isinstance(data, dict) or key not in data:
            return None
        data = data[key]
    return data




def partitions(run_id: str) -> dict[str, Any]:
    """Swept keys of a run id or path: its ``key=value`` folders, in order, values as numbers."""
    return {m.group(1): typed_value(m.group(2)) for part in Path(run_id).parts
            if (m := PARTITION.fullmatch(part))}


def summary_row(summary: dict[str, Any], swept: dict[str, Any], run_id: str) -> dict[str, Any]:
    """One table row: run id, swept keys, headline numbers, KE peaks per crown."""
    row: dict[str, Any] = {"run": run_id, **swept}
    for name, (path, _) in SUMMARY_COLUMNS.items():
        row[name] = _get(summary, path)
    for crown in summary.get("crowns", []):
        if "ke_peak_time" in crown:
            row[f"ke_peak_time_crown{crown['crown']}"] = crown["ke_peak_time"]
            row[f"ke_peak_crown{crown['crown']}"] = crown["ke_peak"]
    return row


def read_run(run_dir: Path) -> tuple[str, dict[str, Any], Path]:
    """``(run id, swept keys, summary.json)`` of a run folder (see the module docstring)."""
    run_dir = Path(run_dir)
    impact = run_dir / "impact" if (run_dir / "impact" / "run.json").is_file() else run_dir
    info_path = impact / "run.json"
    if not info_path.is_file():
        raise CollectError(f"{run_dir}: no run.json (give a finished impact folder, "
                           "results/<run>/impact, or results/<run>)")
    info = json.loads(info_path.read_text())
    for summary in (impact / "tables" / "summary.json", impact.parent / "tables" / "summary.json"):
        if summary.is_file():
            break
    else:
        raise CollectError(f"{run_dir}: no tables/summary.json inside or beside {impact} "
                           "(run `postproc analyse` first)")
    run_id = info.get("scene_name") or str(impact.parent if impact.name == "impact" else impact)
    swept = partitions(run_id) or partitions(str(impact.resolve()))
    return run_id, swept, summary


def _schema_units() -> dict[str, str]:
    """Scene key (last part) -> unit, from the ``[unit]`` of the scene schema's descriptions;
    a key name found with two different units is left out."""
    schema = json.loads((Path(__file__).parent / "schemas" / "scene.schema.json").read_text())
    found: dict[str, set[str]] = {}

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            for key, sub in (node.get("properties") or {}).items():
                m = re.match(r"\[([^\]]+)\]", str(sub.get("description", "")))
                if m:
                    found.setdefault(key, set()).add(m.group(1))
                walk(sub)
    walk(schema)
    return {k: next(iter(v)) for k, v in found.items() if len(v) == 1}


def column_units(table: pd.DataFrame) -> dict[str, str | None]:
    """Column -> unit of a collected table (None: a swept key of unknown unit)."""
    scene_units = _schema_units()
    units: dict[str, str | None] = {}
    for col in table.columns:
        if col == "run":
            units[col] = "-"
        elif col in SUMMARY_COLUMNS:
            units[col] = SUMMARY_COLUMNS[col][1]
        elif col.startswith("ke_peak_time_crown"):
            units[col] = "s"
        elif col.startswith("ke_peak_crown"):
            units[col] = "J"
        else:
            units[col] = scene_units.get(col.split(".")[-1])
    return units


def units_path(out: Path) -> Path:
    """The units sidecar of a collected CSV: ``summary.csv`` -> ``summary.units.json``."""
    return Path(out).with_suffix(".units.json")


def collect(runs: list[tuple[str, dict[str, Any], Path]], out: Path) -> pd.DataFrame:
    """Write ``out`` (CSV) and its units sidecar from ``(run_id, swept keys, summary.json path)``
    triples."""
    rows = [summary_row(json.loads(Path(p).read_text()), swept, run_id) for run_id, swept, p in runs]
    table = pd.DataFrame(rows)
    units = column_units(table)
    atomic_write_text(units_path(out), json.dumps(units, indent=2) + "\n")
    atomic_write_text(Path(out), table.to_csv(index=False))
    table.attrs["units"] = units
    return table


def collect_runs(run_dirs: list[Path], out: Path) -> pd.DataFrame:
    """:func:`collect` of run folders (:func:`read_run`)."""
    return collect([read_run(Path(d)) for d in run_dirs], out)

"""Collect the headline numbers of a sweep into one table, one row per run.

The swept scene keys are columns (dotted names, e.g. ``impact.speed``), then the projectile's
rebound, the front speed, the energy check and the per-crown KE peaks of ``summary.json``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd

from postproc.io.atomic import atomic_write_text

#: columns taken from summary.json, name -> (path in the JSON, unit)
SUMMARY_COLUMNS: dict[str, tuple[tuple[str, ...], str]] = {
    "rebound_time": (("projectile", "rebound_time"), "s"),
    "restitution_normal": (("projectile", "restitution_normal"), "-"),
    "restitution_energy": (("projectile", "restitution_energy"), "-"),
    "penetration": (("projectile", "penetration"), "m"),
    "front_speed": (("front", "speed"), "m/s"),
    "e_input": (("energy", "e_input"), "J"),
    "w_friction_final": (("energy", "w_friction_final"), "J"),
    "max_excess": (("energy", "max_excess"), "-"),
}


def _get(data: dict[str, Any], path: tuple[str, ...]) -> Any:
    for key in path:
        if not isinstance(data, dict) or key not in data:
            return None
        data = data[key]
    return data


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


def collect(runs: list[tuple[str, dict[str, Any], Path]], out: Path) -> pd.DataFrame:
    """Write ``out`` (CSV) from ``(run_id, swept keys, summary.json path)`` triples."""
    rows = [summary_row(json.loads(Path(p).read_text()), swept, run_id) for run_id, swept, p in runs]
    table = pd.DataFrame(rows)
    atomic_write_text(Path(out), table.to_csv(index=False))
    return table

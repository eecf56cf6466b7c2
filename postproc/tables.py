"""Output tables: column documentation, assembly from analysis results, atomic Parquet writes.

Every table column is documented in :data:`COLUMN_DOCS` (table -> column -> (unit, meaning)).
The docs are stored in the Parquet schema metadata (key ``postproc.columns``, JSON) and are
the source of the tables section of postproc/README.md (:func:`markdown_docs`). Files are
written to a temporary file in the same folder and renamed, so a reader never sees a partial
table.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

_EVENTS = {
    "openings_cum": ("-", "cumulative contact openings since the first impact frame"),
    "creations_cum": ("-", "cumulative contact creations since the first impact frame"),
    "weak_to_strong_cum": ("-", "cumulative weak -> strong transfers since the first impact frame"),
    "strong_to_weak_cum": ("-", "cumulative strong -> weak transfers since the first impact frame"),
}

COLUMN_DOCS: dict[str, dict[str, tuple[str, str]]] = {
    "crowns": {
        "step": ("-", "time step (0 = projectile release)"),
        "time": ("s", "step * dt"),
        "crown": ("-", "crown index k (h = k w)"),
        "r_inner": ("m", "inner distance h = k w from the impact point"),
        "r_outer": ("m", "outer distance (k + 1) w"),
        "n_particles": ("-", "grains whose centre is in the crown"),
        "ek_trans": ("J", "translational kinetic energy of the crown's grains"),
        "ek_rot": ("J", "rotational kinetic energy (I = 2/5 m r^2)"),
        "ek": ("J", "kinetic energy ek_trans + ek_rot"),
        "es_normal": ("J", "normal strain energy (2/5) Fn delta of grain-grain and wall contacts "
                           "whose contact point is in the crown"),
        "es_tangential": ("J", "tangential strain energy Ft^2/(2 kt) of the same contacts"),
        "es": ("J", "es_normal + es_tangential"),
        "es_projectile": ("J", "strain energy of projectile-grain contacts with contact point in "
                               "the crown (not in es)"),
        "n_contacts": ("-", "grain-grain contacts (delta > 0) with contact point in the crown"),
        "n_strong": ("-", "of which strong (Fn > mean_fn of the whole sample)"),
        "n_weak": ("-", "of which weak (Fn <= mean_fn)"),
        "z": ("-", "coordination number: grain-grain contacts per grain of the crown"),
        "z_strong": ("-", "coordination number of the strongly loaded grains"),
        "z_weak": ("-", "coordination number of the weakly loaded grains (rattlers included)"),
        "n_strong_particles": ("-", "strongly loaded grains (largest Fn > mean_fn)"),
        "n_weak_particles": ("-", "weakly loaded grains"),
        "n_rattlers": ("-", "grains without grain-grain contact"),
        "ek_strong_particles": ("J", "kinetic energy of the strongly loaded grains"),
        "ek_weak_particles": ("J", "kinetic energy of the weakly loaded grains"),
        **_EVENTS,
    },
    "sample": {
        "step": ("-", "time step (0 = projectile release)"),
        "time": ("s", "step * dt"),
        "ek_material": ("J", "kinetic energy of all grains"),
        "ek_projectile": ("J", "kinetic energy of the projectile"),
        "es": ("J", "strain energy of all contacts: grain-grain, projectile-grain and walls"),
        "es_wall": ("J", "part of es in particle-wall contacts"),
        "es_projectile": ("J", "part of es in projectile-grain contacts"),
        "ep_gravity": ("J", "gravitational potential energy change since release (all particles)"),
        "e_total": ("J", "ek_material + ek_projectile + es + ep_gravity"),
        "e_input": ("J", "e_total at release: projectile energy + energy stored in the deposit"),
        "e_projectile_release": ("J", "projectile kinetic energy at release (1/2 m V^2 + spin)"),
        "e_spring_source": ("J", "cumulative energy injected by the tangential spring's stiffness "
                                 "change, sum 1/2 |xi|^2 dkt between dump frames (trapezoid)"),
        "w_friction": ("J", "e_input + e_spring_source - e_total: energy dissipated by friction"),
        "mean_fn": ("N", "mean normal force of the grain-grain contacts"),
        "n_contacts": ("-", "grain-grain contacts"),
        "n_strong": ("-", "strong grain-grain contacts"),
        "n_weak": ("-", "weak grain-grain contacts"),
        "n_projectile_contacts": ("-", "projectile-grain contacts"),
        "n_particles": ("-", "grains"),
        "n_strong_particles": ("-", "strongly loaded grains"),
        "n_weak_particles": ("-", "weakly loaded grains"),
        "n_rattlers": ("-", "grains without grain-grain contact"),
        "z": ("-", "coordination number of all grains"),
        "z_strong": ("-", "coordination number of strongly loaded grains"),
        "z_weak": ("-", "coordination number of weakly loaded grains"),
        "ek_strong_particles": ("J", "kinetic energy of the strongly loaded grains"),
        "ek_weak_particles": ("J", "kinetic energy of the weakly loaded grains"),
        **_EVENTS,
        "ke_liggghts": ("J", "LIGGGHTS ke_trans + ke_rot of all particles (projectile.txt); "
                             "NaN where absent"),
    },
    "projectile": {
        "step": ("-", "time step"),
        "time": ("s", "step * dt"),
        "x": ("m", "centre x"),
        "y": ("m", "centre y"),
        "vx": ("m/s", "velocity x"),
        "vy": ("m/s", "velocity y"),
        "omega": ("rad/s", "angular velocity about z"),
        "ek": ("J", "kinetic energy 1/2 m v^2 + 1/5 m r^2 omega^2"),
        "n_contacts": ("-", "contacts with grains and walls (-1: unknown, projectile.txt only)"),
        "fx": ("N", "total contact force x (gravity excluded)"),
        "fy": ("N", "total contact force y (gravity excluded)"),
        "y_low": ("m", "lowest point y - r"),
    },
}

INT_COLUMNS = {"step", "crown", "n_particles", "n_contacts", "n_strong", "n_weak",
               "n_strong_particles", "n_weak_particles", "n_rattlers", "n_projectile_contacts",
               "openings_cum", "creations_cum", "weak_to_strong_cum", "strong_to_weak_cum"}


def _order(df: pd.DataFrame, table: str) -> pd.DataFrame:
    docs = COLUMN_DOCS[table]
    known = [c for c in docs if c in df.columns]
    extra = [c for c in df.columns if c not in docs]
    if extra:
        raise ValueError(f"table {table}: undocumented columns {extra}")
    df = df[known].copy()
    for c in known:
        if c in INT_COLUMNS:
            if np.issubdtype(df[c].dtype, np.floating) and not df[c].isna().any():
                df[c] = df[c].astype(np.int64)
    return df


def crowns_table(steps: np.ndarray, dt: float, r_inner: np.ndarray, r_outer: np.ndarray,
                 columns: Mapping[str, np.ndarray]) -> pd.DataFrame:
    """One row per (step, crown) from arrays of shape ``(n_frames, n_crowns)``."""
    nf, nc = steps.size, r_inner.size
    data: dict[str, Any] = {
        "step": np.repeat(steps, nc),
        "time": np.repeat(steps * dt, nc),
        "crown": np.tile(np.arange(nc, dtype=np.int64), nf),
        "r_inner": np.tile(r_inner, nf),
        "r_outer": np.tile(r_outer, nf),
    }
    for name, arr in columns.items():
        data[name] = np.asarray(arr).reshape(nf * nc)
    return _order(pd.DataFrame(data), "crowns")


def sample_table(steps: np.ndarray, dt: float, columns: Mapping[str, np.ndarray]) -> pd.DataFrame:
    """One row per step from arrays of shape ``(n_frames,)``."""
    data: dict[str, Any] = {"step": steps, "time": steps * dt}
    data.update({k: np.asarray(v) for k, v in columns.items()})
    return _order(pd.DataFrame(data), "sample")


def projectile_table(df: pd.DataFrame) -> pd.DataFrame:
    """Validate and order the projectile table."""
    return _order(df, "projectile")


def _atomic(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_parquet(df: pd.DataFrame, path: Path, table: str,
                  extra_metadata: Mapping[str, Any] | None = None) -> None:
    """Write ``df`` atomically with the column docs in the schema metadata."""
    docs = {c: {"unit": COLUMN_DOCS[table][c][0], "meaning": COLUMN_DOCS[table][c][1]}
            for c in df.columns}
    arrow = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(arrow.schema.metadata or {})
    meta.pop(b"pandas", None)  # keeps the file independent of the pandas version
    meta[b"postproc.table"] = table.encode()
    meta[b"postproc.columns"] = json.dumps(docs, sort_keys=True).encode()
    if extra_metadata:
        meta[b"postproc.run"] = json.dumps(extra_metadata, sort_keys=True, default=str).encode()
    arrow = arrow.replace_schema_metadata(meta)
    _atomic(Path(path), lambda tmp: pq.write_table(arrow, tmp))


def write_json(obj: Any, path: Path) -> None:
    """Write JSON atomically (sorted keys, NaN as null)."""
    text = json.dumps(_clean(obj), indent=2, sort_keys=True, allow_nan=False) + "\n"

    def write(tmp: str) -> None:
        Path(tmp).write_text(text)

    _atomic(Path(path), write)


def _clean(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return None if not np.isfinite(obj) else float(obj)
    return obj


def read_table(path: Path) -> pd.DataFrame:
    """Read a table written by :func:`write_parquet`."""
    return pq.read_table(path).to_pandas()


def markdown_docs() -> str:
    """Markdown of every table's columns (name, unit, meaning)."""
    out = []
    for table, cols in COLUMN_DOCS.items():
        out.append(f"### {table}.parquet\n\n| column | unit | meaning |\n|---|---|---|")
        out.extend(f"| `{c}` | {u} | {m} |" for c, (u, m) in cols.items())
        out.append("")
    return "\n".join(out)

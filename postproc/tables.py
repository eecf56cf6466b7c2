"""Output tables: column documentation from the analysis registry, assembly, Parquet writes.

Every column of every table is declared once, by the analysis that produces it
(:mod:`postproc.analysis.base`); the index columns (step, time, crown, ...) by the base module.
:func:`column_docs` gathers them. The docs are stored in each Parquet field's metadata (``unit``,
``meaning``), in ``DataFrame.attrs`` on a read by plain pandas (schema key ``PANDAS_ATTRS``) and
in the Parquet schema metadata (key
``postproc.columns``, JSON) and generate the tables section of ``postproc/README.md``
(:func:`markdown_docs`, checked by a test). Files are written through
:func:`postproc.io.atomic.atomic_write`, so a reader never sees a partial table.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

import postproc.analysis  # noqa: F401  (registers every analysis)
from postproc.analysis.base import declared_columns, tables
from postproc.io.atomic import atomic_write, atomic_write_text
from postproc.io.contract import Column


def column_docs(table: str) -> dict[str, Column]:
    """Column name -> declaration, for every column ``table`` can hold, in table order."""
    return {c.name: c for c in declared_columns(table)}


def _order(df: pd.DataFrame, table: str) -> pd.DataFrame:
    docs = column_docs(table)
    extra = [c for c in df.columns if c not in docs]
    if extra:
        raise ValueError(f"table {table}: undocumented columns {extra}")
    known = [c for c in docs if c in df.columns]
    df = df[known].copy()
    for c in known:
        if docs[c].dtype == "int64" and np.issubdtype(df[c].dtype, np.floating) \
                and not df[c].isna().any():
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


def frame_table(table: str, df: pd.DataFrame) -> pd.DataFrame:
    """Validate and order a table an analysis built itself (e.g. ``projectile``)."""
    return _order(df, table)


def projectile_table(df: pd.DataFrame) -> pd.DataFrame:
    """Validate and order the projectile table."""
    return _order(df, "projectile")


def table_attrs(df: pd.DataFrame, table: str, extra_metadata: Mapping[str, Any] | None = None
                ) -> dict[str, Any]:
    """What ``DataFrame.attrs`` holds after a read: table name, units and meanings per column
    (from the registry), and the run metadata."""
    docs = column_docs(table)
    attrs: dict[str, Any] = {"table": table,
                             "units": {c: docs[c].unit for c in df.columns},
                             "meanings": {c: docs[c].meaning for c in df.columns}}
    if extra_metadata:
        attrs["run"] = json.loads(json.dumps(dict(extra_metadata), default=str))
    return attrs


def write_parquet(df: pd.DataFrame, path: Path, table: str,
                  extra_metadata: Mapping[str, Any] | None = None) -> None:
    """Write ``df`` atomically with the column docs where every reader finds them.

    * each field's own metadata: ``unit`` and ``meaning`` (pyarrow ``schema.field(c).metadata``,
      Polars, DuckDB and R's arrow see it);
    * the schema key ``PANDAS_ATTRS``: ``pd.read_parquet(path).attrs`` is
      ``{"table", "units", "meanings", "run"}`` (:func:`table_attrs`) with plain pandas;
    * the schema keys ``postproc.table``, ``postproc.columns`` (JSON: column -> unit, meaning)
      and ``postproc.run``.
    The pandas schema key (index and dtypes of the writing pandas version) is left out.
    """
    docs = column_docs(table)
    meta_docs = {c: {"unit": docs[c].unit, "meaning": docs[c].meaning} for c in df.columns}
    arrow = pa.Table.from_pandas(df, preserve_index=False)
    fields = [f.with_metadata({b"unit": docs[f.name].unit.encode(),
                               b"meaning": docs[f.name].meaning.encode()}) for f in arrow.schema]
    meta = dict(arrow.schema.metadata or {})
    meta.pop(b"pandas", None)  # keeps the file independent of the pandas version
    meta[b"postproc.table"] = table.encode()
    meta[b"postproc.columns"] = json.dumps(meta_docs, sort_keys=True).encode()
    if extra_metadata:
        meta[b"postproc.run"] = json.dumps(extra_metadata, sort_keys=True, default=str).encode()
    meta[b"PANDAS_ATTRS"] = json.dumps(table_attrs(df, table, extra_metadata), sort_keys=True).encode()
    arrow = pa.Table.from_arrays(arrow.columns, schema=pa.schema(fields, metadata=meta))
    atomic_write(Path(path), lambda tmp: pq.write_table(arrow, tmp))


def write_json(obj: Any, path: Path) -> None:
    """Write JSON atomically (sorted keys, NaN as null)."""
    atomic_write_text(Path(path), json.dumps(_clean(obj), indent=2, sort_keys=True,
                                             allow_nan=False) + "\n")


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
    """Read a table written by :func:`write_parquet`; ``attrs`` holds its units and meanings
    (as ``pd.read_parquet`` gives them)."""
    arrow = pq.read_table(path)
    df = arrow.to_pandas()
    meta = arrow.schema.metadata or {}
    if b"PANDAS_ATTRS" in meta:
        df.attrs = json.loads(meta[b"PANDAS_ATTRS"])
    return df


def units(df: pd.DataFrame) -> dict[str, str]:
    """Column -> unit of a table read by :func:`read_table` or ``pd.read_parquet``."""
    return dict(df.attrs.get("units", {}))


def markdown_docs() -> str:
    """Markdown of every table's columns (name, unit, meaning), from the registry."""
    out = []
    for table in tables():
        out.append(f"### {table}.parquet\n\n| column | unit | meaning |\n|---|---|---|")
        out.extend(f"| `{c.name}` | {c.unit} | {c.meaning.replace('|', chr(92) + '|')} |"
                   for c in column_docs(table).values())
        out.append("")
    return "\n".join(out)

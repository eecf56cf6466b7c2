"""Offset-indexed streaming reader of LIGGGHTS text dumps (``dump custom`` and ``dump local``).

A dump is a sequence of frames::

    ITEM: TIMESTEP
    <step>
    ITEM: NUMBER OF ATOMS        (or NUMBER OF ENTRIES for dump local)
    <n>
    ITEM: BOX BOUNDS ...
    <3 lines>
    ITEM: ATOMS <columns>        (or ITEM: ENTRIES <columns>)
    <n data lines>

:class:`DumpReader` finds the byte offset of every ``ITEM: TIMESTEP`` once, scanning the file in
large binary chunks with :meth:`bytes.find` (no per-line Python loop), then parses one frame at a
time from its byte range. Two interchangeable parsers give bit-identical float64 tables:

* ``"fast"``: the compiled :mod:`postproc.io._fastparse` (C, built by ``pip install -e .``),
  one pass over the bytes (8 digits per step), no per-frame Python objects besides the output
  array; 3-3.6x the throughput of the pandas path on the paper dumps, 5-7 M rows/s
  (docs/benchmarks.md, ``python benchmarks``);
* ``"pandas"``: ``pandas.read_csv`` (C engine) per frame, the fallback when the extension is not
  built, also selectable with the environment variable ``POSTPROC_PARSER=pandas``.

``parser="auto"`` (default) picks ``"fast"`` when available. The file stays open while the
reader lives and frames are read into a reused byte buffer. Only one frame is ever held in
memory. Columns are checked against the contract
(:mod:`postproc.io.contract`) on every frame.

Truncation: a last frame with fewer data rows than its count, or cut inside its header, raises
:class:`DumpError` naming the file and the last complete step, unless ``allow_truncated=True``
(then only the complete frames are read).
"""

from __future__ import annotations

import io
import logging
import os
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np
import pandas as pd

from postproc.io.contract import Column

log = logging.getLogger(__name__)

try:  # the compiled parser is optional: without it the pandas path is used
    from postproc.io import _fastparse
except ImportError:  # pragma: no cover - depends on the build
    _fastparse = None

PARSERS = ("auto", "fast", "pandas")


def fast_parser_available() -> bool:
    """True when the compiled parser :mod:`postproc.io._fastparse` is built."""
    return _fastparse is not None


def _resolve_parser(parser: str) -> str:
    if parser not in PARSERS:
        raise ValueError(f"unknown parser {parser!r}; choose from {list(PARSERS)}")
    if parser == "auto":
        parser = os.environ.get("POSTPROC_PARSER", "auto") or "auto"
        if parser not in PARSERS:
            raise ValueError(f"POSTPROC_PARSER={parser!r}; choose from {list(PARSERS)}")
    if parser == "auto":
        return "fast" if _fastparse is not None else "pandas"
    if parser == "fast" and _fastparse is None:
        raise ValueError("the compiled parser postproc.io._fastparse is not built "
                         "(run `pip install -e .`); use parser='pandas'")
    return parser

_MARK = b"ITEM: TIMESTEP"
_CHUNK = 1 << 24  # bytes read per index scan (16 MiB)
_HEADER_PEEK = 4096  # bytes read to parse a frame header


class DumpError(ValueError):
    """A dump file does not follow the expected layout (columns, counts, truncation)."""


@dataclass(frozen=True)
class RawFrame:
    """One parsed frame.

    Attributes
    ----------
    step : int
        Time step of the frame.
    data : numpy.ndarray
        Shape ``(n_rows, n_columns)``, float64, columns in contract order. Integer columns
        are exact (values below 2**53).
    """

    step: int
    data: np.ndarray


@dataclass(frozen=True)
class _Header:
    step: int
    count: int
    columns: tuple[str, ...]
    data_start: int  # absolute byte offset of the first data line


def find_markers(path: Path, chunk: int = _CHUNK) -> np.ndarray:
    """Byte offsets of every ``ITEM: TIMESTEP`` line in ``path``.

    Parameters
    ----------
    path : Path
        Dump file.
    chunk : int
        Bytes read at a time.

    Returns
    -------
    numpy.ndarray
        Shape ``(n_frames,)``, int64, increasing.
    """
    offsets: list[int] = []
    keep = len(_MARK)  # bytes carried over: a marker cut by a chunk edge, plus its preceding byte
    scan = _fastparse.scan_markers if _fastparse is not None else _scan_markers
    buf = bytearray(keep + chunk)  # [tail | block], reused
    with open(path, "rb", buffering=0) as handle:
        base = 0  # absolute offset of the next block
        ntail = 0
        view = memoryview(buf)
        while True:
            got = handle.readinto(view[ntail:ntail + chunk])
            if not got:
                break
            n = ntail + got
            start = base - ntail  # absolute offset of buf[0]
            if start == 0 and buf.startswith(_MARK):
                offsets.append(0)
            offsets.extend(start + pos for pos in scan(view[:n]))
            ntail = min(keep, n)
            buf[:ntail] = buf[n - ntail:n]
            base += got
        view.release()
    # a marker fully inside the overlap could be found twice: deduplicate
    return np.unique(np.asarray(offsets, dtype=np.int64))


def _scan_markers(buf: memoryview) -> list[int]:
    """Offsets of ``ITEM: TIMESTEP`` preceded by a newline in ``buf`` (pure-Python scan)."""
    data = bytes(buf)
    out: list[int] = []
    pos = data.find(b"\n" + _MARK)
    while pos != -1:
        out.append(pos + 1)
        pos = data.find(b"\n" + _MARK, pos + 1)
    return out


def _parse_header(path: Path, blob: bytes, offset: int) -> _Header | None:
    """Parse a frame header from ``blob`` (bytes starting at ``offset``); None if cut short."""
    lines = blob.split(b"\n", 9)
    if len(lines) < 10:
        return None
    if not lines[2].startswith(b"ITEM: NUMBER OF") or not lines[8].startswith(b"ITEM: "):
        raise DumpError(f"{path}: malformed frame header at byte {offset}")
    try:
        step = int(lines[1])
        count = int(lines[3])
    except ValueError as exc:
        raise DumpError(f"{path}: malformed frame header at byte {offset}: {exc}") from None
    words = lines[8].decode(errors="replace").split()
    # "ITEM: ATOMS a b c" or "ITEM: ENTRIES a b c"
    columns = tuple(words[2:])
    data_start = offset + sum(len(line) + 1 for line in lines[:9])
    return _Header(step, count, columns, data_start)


class DumpReader:
    """Streaming reader of one LIGGGHTS dump file.

    Parameters
    ----------
    path : str or Path
        Dump file (``dump custom`` or ``dump local``).
    columns : tuple of Column
        Expected columns (contract order), e.g. ``PARTICLE_COLUMNS``.
    allow_truncated : bool
        If True, an incomplete last frame is skipped with a warning instead of raising.
    parser : str
        ``"auto"`` (compiled parser if built, else pandas; ``POSTPROC_PARSER`` overrides),
        ``"fast"`` or ``"pandas"``. Both give bit-identical frames.

    Attributes
    ----------
    steps : numpy.ndarray
        Shape ``(n_frames,)``, int64, step of every complete frame.
    """

    def __init__(self, path: str | os.PathLike, columns: tuple[Column, ...],
                 allow_truncated: bool = False, parser: str = "auto") -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"{self.path}: no such dump file")
        self.parser = _resolve_parser(parser)
        self._handle = None  # opened on first read, kept open (one seek + readinto per frame)
        self._buf = bytearray()
        self._lock = threading.Lock()
        self.columns = columns
        self.headers = tuple(c.header for c in columns)
        self.allow_truncated = allow_truncated
        self.was_truncated = False
        self._int_cols = [i for i, c in enumerate(columns) if c.dtype == "int64"]
        self._build_index()

    # ---------------------------------------------------------------- index
    def _build_index(self) -> None:
        size = self.path.stat().st_size
        markers = find_markers(self.path)
        ends = np.append(markers[1:], size).astype(np.int64)
        headers: list[_Header] = []
        with open(self.path, "rb") as handle:
            for k, (start, end) in enumerate(zip(markers, ends)):
                handle.seek(int(start))
                blob = handle.read(min(_HEADER_PEEK, int(end - start)))
                header = _parse_header(self.path, blob, int(start))
                if header is None:
                    if k == len(markers) - 1:
                        self._truncated(headers, f"frame at byte {start} is cut inside its header")
                        break
                    raise DumpError(f"{self.path}: malformed frame header at byte {start}")
                headers.append(header)
            if headers and len(headers) == len(markers):
                last = headers[-1]
                handle.seek(last.data_start)
                n_lines = handle.read(int(ends[-1] - last.data_start)).count(b"\n")
                if n_lines < last.count:
                    headers.pop()
                    self._truncated(headers, f"frame at step {last.step} has {n_lines} of "
                                             f"{last.count} rows")
        self._headers = headers
        self._ends = ends[: len(headers)]
        self.steps = np.asarray([h.step for h in headers], dtype=np.int64)
        if np.any(np.diff(self.steps) <= 0):
            raise DumpError(f"{self.path}: steps are not increasing")

    def _truncated(self, complete: list[_Header], what: str) -> None:
        last = complete[-1].step if complete else None
        msg = (f"{self.path}: truncated dump: {what}; last complete step: "
               f"{last if last is not None else 'none'}")
        if not self.allow_truncated:
            raise DumpError(msg + " (use allow_truncated / --allow-truncated to read complete "
                                  "frames only)")
        self.was_truncated = True  # read by postproc.pipeline: recorded in the tables
        log.warning("%s; reading complete frames only", msg)

    # ---------------------------------------------------------------- frames
    def __len__(self) -> int:
        return len(self._headers)

    def read(self, k: int) -> RawFrame:
        """Parse frame ``k`` (0-based).

        Returns
        -------
        RawFrame
            ``data`` of shape ``(count, n_columns)``, float64.
        """
        header = self._headers[k]
        if header.columns != self.headers:
            raise DumpError(f"{self.path}: step {header.step}: columns {list(header.columns)} "
                            f"do not match the contract {list(self.headers)}")
        ncol = len(self.headers)
        if header.count == 0:
            return RawFrame(header.step, np.empty((0, ncol), dtype=np.float64))
        size = int(self._ends[k] - header.data_start)
        with self._lock:
            if self._handle is None:
                self._handle = open(self.path, "rb", buffering=0)
            if len(self._buf) < size:
                self._buf = bytearray(max(size, 2 * len(self._buf)))
            view = memoryview(self._buf)[:size]
            self._handle.seek(header.data_start)
            got = self._handle.readinto(view)
            if self.parser == "fast":
                data, n_nan = self._parse_fast(view[:got], ncol, header)
            else:
                try:
                    data = self._parse(bytes(view[:got]), ncol)
                except ValueError as exc:
                    raise DumpError(f"{self.path}: step {header.step}: expected {header.count} "
                                    f"rows of {ncol} values: {exc}") from None
                n_nan = int(np.isnan(data).sum())
        if data.shape[0] != header.count or n_nan:
            raise DumpError(f"{self.path}: step {header.step}: expected {header.count} rows of "
                            f"{ncol} values, got {data.shape[0]} rows"
                            + (" with missing values" if n_nan else ""))
        return RawFrame(header.step, data)

    def _parse_fast(self, buf: memoryview, ncol: int, header: _Header) -> tuple[np.ndarray, int]:
        """Compiled parser: rows into a fresh (count, ncol) array."""
        out = np.empty((header.count, ncol), dtype=np.float64)
        try:
            n_rows, n_nan = _fastparse.parse_into(buf, out, ncol)
        except ValueError as exc:
            raise DumpError(f"{self.path}: step {header.step}: expected {header.count} rows of "
                            f"{ncol} values: {exc}") from None
        return out[:n_rows], n_nan

    def close(self) -> None:
        """Close the file (reopened by the next read)."""
        with self._lock:
            if self._handle is not None:
                self._handle.close()
                self._handle = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # pragma: no cover - interpreter shutdown
            pass

    @staticmethod
    def _parse(buf: bytes, ncol: int) -> np.ndarray:
        """pandas parser: whitespace-separated rows; trailing spaces (dump custom) are ignored."""
        frame = pd.read_csv(io.BytesIO(buf), sep=" ", header=None, engine="c",
                            usecols=range(ncol), dtype=np.float64, skip_blank_lines=True)
        return frame.to_numpy(dtype=np.float64, copy=False)

    def __iter__(self) -> Iterator[RawFrame]:
        for k in range(len(self)):
            yield self.read(k)

    def column(self, data: np.ndarray, name: str) -> np.ndarray:
        """Column ``name`` (post-processor name) of a frame's data, int64 if the contract says so."""
        for i, c in enumerate(self.columns):
            if c.name == name:
                values = data[:, i]
                return values.astype(np.int64) if c.dtype == "int64" else values
        raise KeyError(name)

"""The fast paths of issue 7 give the same results as the reference paths (no timing here).

* compiled parser (postproc/io/_fastparse.c) vs the pandas parser: bit-identical frames, the
  same errors; vs Python's correctly rounded float() on random numbers of every format;
* compiled vs pure-Python marker scan;
* tables of a real small impact analysed with each parser: identical;
* the benchmark's synthetic dumps are read by the pipeline (a tiny one, no timing).
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from handmade import _fmt, frame_text, small_impact, write_dump  # noqa: F401
from postproc.io import dump
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
from postproc.io.dump import DumpError, DumpReader, fast_parser_available, find_markers

needs_fast = pytest.mark.skipif(not fast_parser_available(),
                                reason="compiled parser not built (pip install -e .)")


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.int64)


def _frames(path, columns, parser):
    reader = DumpReader(path, columns, parser=parser)
    return [reader.read(k) for k in range(len(reader))]


def _assert_same(path, columns):
    fast, slow = _frames(path, columns, "fast"), _frames(path, columns, "pandas")
    assert len(fast) == len(slow)
    for a, b in zip(fast, slow):
        assert a.step == b.step and a.data.shape == b.data.shape
        np.testing.assert_array_equal(_bits(a.data), _bits(b.data))


TRICKY = [
    [1, 2, 0.5, 1.0, -0.0, 0.0, 1e-300, 1e300, 5e-324, 2.2250738585072014e-308, 123456789.0],
    [3, 1, 0.302859858, 308.36113, 0.30280532, 0.3028300373, -15927.4, 6.7059e-05, 1.52564e-05,
     -1801.91, 9007199254740993.0],
    [4, 1, 0.1, 0.2, 0.3, 1 / 3, 2 / 3, 1e22, 1e23, 1.7976931348623157e308, 4.9406564584124654e-324],
    [5, 2, 123456.789012345, 0.000123456789012, 1e-05, 1e-22, 1e-23, 12345678901234567890.0,
     0.1 + 0.2, 299792458.0, 6.02214076e23],
]


@needs_fast
@pytest.mark.parametrize("fmt", ["%.17g", "%g", "%.9g", "%.10g", "%r"])
def test_random_numbers_are_correctly_rounded(tmp_path, fmt):
    """Compiled parser == Python float() (correctly rounded) bit for bit, any format."""
    rng = np.random.default_rng(7)
    vals = rng.standard_normal((400, 11)) * 10.0 ** rng.integers(-30, 30, (400, 11))
    vals[:, 0] = np.arange(1, 401)
    vals[:, 1] = 1
    lines = []
    for row in vals:
        toks = [repr(float(v)) if fmt == "%r" else fmt % v for v in row]
        lines.append(" ".join(toks) + " ")
    text = frame_text(0, [[0] * 11] * 0, count=400).rstrip("\n") + "\n" + "\n".join(lines) + "\n"
    path = tmp_path / "p.dump"
    path.write_text(text)
    got = DumpReader(path, PARTICLE_COLUMNS, parser="fast").read(0).data
    want = np.array([[float(t) for t in line.split()] for line in lines])
    np.testing.assert_array_equal(_bits(got), _bits(want))
    if fmt in ("%g", "%.9g", "%.10g"):  # the dumps' formats: pandas agrees too
        _assert_same(path, PARTICLE_COLUMNS)


@needs_fast
def test_tricky_values_and_layout(tmp_path):
    """Signed zeros, extremes, subnormals, long mantissas; blank lines, CR LF, extra fields."""
    path = tmp_path / "p.dump"
    text = "".join(frame_text(s, TRICKY, kind="atoms") for s in (0, 10))
    text = text.replace("\n5 2 ", "\n\n5 2 ").replace(" \n3 1", " \r\n3 1")
    path.write_text(text)
    _assert_same(path, PARTICLE_COLUMNS)
    data = DumpReader(path, PARTICLE_COLUMNS, parser="fast").read(1).data
    want = np.array([[float(t) for t in _fmt(row).split()] for row in TRICKY])
    np.testing.assert_array_equal(_bits(data), _bits(want))
    # extra trailing fields are ignored by both parsers (usecols)
    path2 = tmp_path / "c.dump"
    rows = [[1, 2, 1.5, -2.5, 0, 0, 0, 0, 1e-4], [2, 3, -1e3, 7, 0, 1e-7, -1e-7, 0, 2e-4]]
    path2.write_text(frame_text(5, [], kind="entries", count=2)
                     + "".join(_fmt(r) + " 99 \n" for r in rows))
    _assert_same(path2, CONTACT_COLUMNS)
    # signs and short forms, written by hand
    path3 = tmp_path / "c3.dump"
    odd = "1 2 -0 -0.0 +1.5 1. .5 -.25 1E3 \n2 3 0e0 -0e-5 00012 0.000 1e-5 -1E+2 2.5e0 \n"
    path3.write_text(frame_text(0, [], kind="entries", count=2) + odd)
    _assert_same(path3, CONTACT_COLUMNS)
    got = DumpReader(path3, CONTACT_COLUMNS, parser="fast").read(0).data
    want3 = np.array([[float(t) for t in line.split()] for line in odd.strip().split("\n")])
    np.testing.assert_array_equal(_bits(got), _bits(want3))


@needs_fast
@pytest.mark.parametrize("bad, match", [
    ("\n2 1 0.5 1 1 0 \n", "step 0"),                         # short row
    ("\n2 1 0.5 1 1 abc 0 0 0 0 0 \n", "step 0"),              # not a number
    ("\n2 1 0.5 1 1 nan 0 0 0 0 0 \n", "missing values"),      # NaN written by LIGGGHTS
    ("\n2 1 0.5 1 1 1e 0 0 0 0 0 \n", "step 0"),               # cut exponent
])
def test_errors_are_the_same(tmp_path, bad, match):
    path = tmp_path / "p.dump"
    row = [2, 1, 0.5, 1, 1, 0, 0, 0, 0, 0, 0]
    text = frame_text(0, [[1, 1, 0.5, 1, 0, 0, 0, 0, 0, 0, 0], row])
    path.write_text(text.replace("\n2 1 0.5 1 1 0 0 0 0 0 0 \n", bad))
    for parser in ("fast", "pandas"):
        with pytest.raises(DumpError, match=match):
            DumpReader(path, PARTICLE_COLUMNS, parser=parser).read(0)


@needs_fast
def test_too_many_rows_is_an_error(tmp_path):
    path = tmp_path / "p.dump"
    rows = [[i, 1, 0.5, 1, i, 0, 0, 0, 0, 0, 0] for i in (1, 2, 3)]
    path.write_text(frame_text(0, rows, count=2) + frame_text(1, rows))
    for parser in ("fast", "pandas"):
        with pytest.raises(DumpError, match="step 0"):
            DumpReader(path, PARTICLE_COLUMNS, parser=parser).read(0)


@needs_fast
def test_marker_scan_paths_agree(tmp_path, monkeypatch):
    text = "".join(frame_text(s, [[1, 1, 0.5, 1, s, 0, 0, 0, 0, 0, 0]]) for s in range(40))
    path = tmp_path / "p.dump"
    path.write_text(text)
    expected = [i for i in range(len(text)) if text.startswith("ITEM: TIMESTEP", i)]
    fast = {c: find_markers(path, chunk=c).tolist() for c in (7, 14, 15, 100, 1 << 20)}
    monkeypatch.setattr(dump, "_fastparse", None)
    slow = {c: find_markers(path, chunk=c).tolist() for c in fast}
    assert fast == slow == {c: expected for c in fast}


def test_parser_choice(monkeypatch, tmp_path):
    path = write_dump(tmp_path / "p.dump", [(0, [[1, 1, 0.5, 1, 0, 0, 0, 0, 0, 0, 0]])])
    assert DumpReader(path, PARTICLE_COLUMNS, parser="pandas").parser == "pandas"
    monkeypatch.setenv("POSTPROC_PARSER", "pandas")
    assert DumpReader(path, PARTICLE_COLUMNS).parser == "pandas"
    monkeypatch.setenv("POSTPROC_PARSER", "bogus")
    with pytest.raises(ValueError, match="POSTPROC_PARSER"):
        DumpReader(path, PARTICLE_COLUMNS)
    monkeypatch.delenv("POSTPROC_PARSER")
    monkeypatch.setattr(dump, "_fastparse", None)  # extension not built: pandas fallback
    assert DumpReader(path, PARTICLE_COLUMNS).parser == "pandas"
    with pytest.raises(ValueError, match="not built"):
        DumpReader(path, PARTICLE_COLUMNS, parser="fast")


def _tables(run, out, parser, monkeypatch):
    from postproc.pipeline import analyse

    monkeypatch.setenv("POSTPROC_PARSER", parser)
    written = analyse(run, out)
    return {k: pd.read_parquet(v) for k, v in written.items() if v.suffix == ".parquet"}, \
        json.loads(written["summary"].read_text())


@needs_fast
@pytest.mark.liggghts
def test_real_run_tables_identical(small_impact, tmp_path, monkeypatch):
    """Every table of real impacts is the same with both parsers (dumps and projectile log)."""
    for name, run in small_impact.items():
        _assert_same(run / "particles.dump", PARTICLE_COLUMNS)
        _assert_same(run / "contacts.dump", CONTACT_COLUMNS)
        fast, sfast = _tables(run, tmp_path / f"{name}_fast", "fast", monkeypatch)
        slow, sslow = _tables(run, tmp_path / f"{name}_pandas", "pandas", monkeypatch)
        assert fast.keys() == slow.keys() and {"crowns", "sample", "projectile"} <= fast.keys()
        for key in fast:
            pd.testing.assert_frame_equal(fast[key], slow[key], check_exact=True)
        sfast.pop("run", None), sslow.pop("run", None)
        assert json.dumps(sfast, sort_keys=True) == json.dumps(sslow, sort_keys=True)


@pytest.mark.liggghts
def test_synthetic_bench_dump_is_analysable(small_impact, tmp_path):
    """The benchmark's synthetic generator writes dumps the pipeline reads (tiny size)."""
    from postproc.bench import write_synthetic
    from postproc.pipeline import analyse

    gen = write_synthetic(small_impact["friction"], tmp_path / "syn", tiles=3, target_bytes=2e5,
                          n_source=4)
    assert gen["frames"] >= 2
    written = analyse(tmp_path / "syn", tmp_path / "t")
    sample = pd.read_parquet(written["sample"])
    assert len(sample) == gen["frames"]
    assert (sample["n_particles"] == gen["particles_per_frame"] - 1).all()  # one projectile

"""postproc/io/dump.py: the reader (exact values, truncation, headers, markers, memory) and its two
parsers (compiled and pandas: bit-identical frames, the same errors, correctly rounded floats)."""

from __future__ import annotations

import numpy as np
import pytest

from handmade import _fmt, assert_parsers_agree, bits, frame_text, write_dump
from postproc.frames import ParticleFrame
from postproc.io import dump
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
from postproc.io.dump import DumpError, DumpReader, fast_parser_available, find_markers


def prow(i, x, y=0.0, t=1, r=0.5, m=1.0, vx=0.0):
    return [i, t, r, m, x, y, vx, 0.0, 0.0, 0.0, 0.0]


def crow(i, j, fx, delta, fy=0.0):
    return [i, j, fx, fy, 0.0, 0.0, 0.0, 0.0, delta]


def test_values_are_exact(tmp_path):
    x = 0.1234567890123456
    path = write_dump(tmp_path / "p.dump", [(0, [prow(1, x, y=-2.5e-7)])])
    frame = ParticleFrame.from_raw(DumpReader(path, PARTICLE_COLUMNS).read(0))
    assert frame.x[0] == x and frame.y[0] == -2.5e-7


def _three_frames(tmp_path):
    text = "".join(frame_text(s, [prow(1, 0.0), prow(2, 1.0)]) for s in (0, 100, 200))
    return text


def test_truncated_last_frame_rows(tmp_path):
    text = _three_frames(tmp_path)
    path = tmp_path / "cut.dump"
    path.write_text(text[: text.rstrip("\n").rfind("\n") + 1])  # drop the very last row
    with pytest.raises(DumpError) as err:
        DumpReader(path, PARTICLE_COLUMNS)
    msg = str(err.value)
    assert str(path) in msg and "last complete step: 100" in msg and "1 of 2 rows" in msg
    reader = DumpReader(path, PARTICLE_COLUMNS, allow_truncated=True)
    assert reader.steps.tolist() == [0, 100]
    assert len(list(reader)) == 2


def test_truncated_mid_header(tmp_path):
    text = _three_frames(tmp_path)
    last = text.rfind("ITEM: TIMESTEP")
    path = tmp_path / "cut.dump"
    path.write_text(text[: last + len("ITEM: TIMESTEP\n200\nITEM: NUMB")])
    with pytest.raises(DumpError, match=r"last complete step: 100"):
        DumpReader(path, PARTICLE_COLUMNS)
    assert DumpReader(path, PARTICLE_COLUMNS, allow_truncated=True).steps.tolist() == [0, 100]


def test_header_mismatch_names_file_and_step(tmp_path):
    bad = "id type radius mass x y vx vy omegaz v_fwall_y v_fwall_x"
    path = tmp_path / "p.dump"
    path.write_text(frame_text(0, [prow(1, 0.0)]) + frame_text(7, [prow(1, 0.0)], header=bad))
    reader = DumpReader(path, PARTICLE_COLUMNS)
    reader.read(0)
    with pytest.raises(DumpError, match=r"p\.dump: step 7: columns"):
        reader.read(1)


def test_short_row_is_an_error(tmp_path):
    path = tmp_path / "p.dump"
    text = frame_text(0, [prow(1, 0.0), prow(2, 1.0)])
    path.write_text(text.replace("\n2 1 0.5 1 1 0 0 0 0 0 0 \n", "\n2 1 0.5 1 1 0 \n"))
    with pytest.raises(DumpError, match="step 0"):
        DumpReader(path, PARTICLE_COLUMNS).read(0)


def test_markers_across_chunk_edges(tmp_path):
    text = "".join(frame_text(s, [prow(1, 0.0)]) for s in range(50))
    path = tmp_path / "p.dump"
    path.write_text(text)
    expected = [i for i in range(len(text)) if text.startswith("ITEM: TIMESTEP", i)]
    for chunk in (7, 13, 14, 15, 64, 1 << 20):
        assert find_markers(path, chunk=chunk).tolist() == expected


def test_memory_is_one_frame(tmp_path):
    """Iterating yields independent frames; the reader keeps only offsets."""
    path = write_dump(tmp_path / "p.dump", [(s, [prow(1, float(s))]) for s in range(5)])
    reader = DumpReader(path, PARTICLE_COLUMNS)
    assert not hasattr(reader, "_cache")
    assert [f.data[0, 4] for f in reader] == [0.0, 1.0, 2.0, 3.0, 4.0]


# ------------------------------------------------------------------ compiled vs pandas parser
needs_fast = pytest.mark.skipif(not fast_parser_available(),
                                reason="compiled parser not built (pip install -e .)")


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
    np.testing.assert_array_equal(bits(got), bits(want))
    if fmt in ("%g", "%.9g", "%.10g"):  # the dumps' formats: pandas agrees too
        assert_parsers_agree(path, PARTICLE_COLUMNS)


@needs_fast
def test_tricky_values_and_layout(tmp_path):
    """Signed zeros, extremes, subnormals, long mantissas; blank lines, CR LF, extra fields."""
    path = tmp_path / "p.dump"
    text = "".join(frame_text(s, TRICKY, kind="atoms") for s in (0, 10))
    text = text.replace("\n5 2 ", "\n\n5 2 ").replace(" \n3 1", " \r\n3 1")
    path.write_text(text)
    assert_parsers_agree(path, PARTICLE_COLUMNS)
    data = DumpReader(path, PARTICLE_COLUMNS, parser="fast").read(1).data
    want = np.array([[float(t) for t in _fmt(row).split()] for row in TRICKY])
    np.testing.assert_array_equal(bits(data), bits(want))
    # extra trailing fields are ignored by both parsers (usecols)
    path2 = tmp_path / "c.dump"
    rows = [[1, 2, 1.5, -2.5, 0, 0, 0, 0, 1e-4], [2, 3, -1e3, 7, 0, 1e-7, -1e-7, 0, 2e-4]]
    path2.write_text(frame_text(5, [], kind="entries", count=2)
                     + "".join(_fmt(r) + " 99 \n" for r in rows))
    assert_parsers_agree(path2, CONTACT_COLUMNS)
    # signs and short forms, written by hand
    path3 = tmp_path / "c3.dump"
    odd = "1 2 -0 -0.0 +1.5 1. .5 -.25 1E3 \n2 3 0e0 -0e-5 00012 0.000 1e-5 -1E+2 2.5e0 \n"
    path3.write_text(frame_text(0, [], kind="entries", count=2) + odd)
    assert_parsers_agree(path3, CONTACT_COLUMNS)
    got = DumpReader(path3, CONTACT_COLUMNS, parser="fast").read(0).data
    want3 = np.array([[float(t) for t in line.split()] for line in odd.strip().split("\n")])
    np.testing.assert_array_equal(bits(got), bits(want3))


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

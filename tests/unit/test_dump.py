"""Dump reader: changing counts, empty frames, unsorted rows, id order, truncation, headers."""

from __future__ import annotations

import numpy as np
import pytest

from handmade import frame_text, write_dump
from postproc.frames import ContactFrame, ParticleFrame, iter_frames, pair_keys
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
from postproc.io.dump import DumpError, DumpReader, find_markers


def prow(i, x, y=0.0, t=1, r=0.5, m=1.0, vx=0.0):
    return [i, t, r, m, x, y, vx, 0.0, 0.0, 0.0, 0.0]


def crow(i, j, fx, delta, fy=0.0):
    return [i, j, fx, fy, 0.0, 0.0, 0.0, 0.0, delta]


def test_changing_particle_count_and_unsorted_rows(tmp_path):
    path = write_dump(tmp_path / "p.dump", [
        (0, [prow(3, 3.0), prow(1, 1.0), prow(2, 2.0)]),
        (10, [prow(2, 2.5), prow(1, 1.5)]),
        (20, [prow(5, 5.0), prow(4, 4.0), prow(1, 1.25), prow(2, 2.25)]),
    ])
    reader = DumpReader(path, PARTICLE_COLUMNS)
    assert reader.steps.tolist() == [0, 10, 20]
    frames = [ParticleFrame.from_raw(reader.read(k)) for k in range(3)]
    assert [len(f) for f in frames] == [3, 2, 4]
    assert frames[0].id.tolist() == [1, 2, 3] and frames[0].id.dtype == np.int64
    assert frames[0].x.tolist() == [1.0, 2.0, 3.0]  # rows follow their ids after sorting
    assert frames[2].id.tolist() == [1, 2, 4, 5]
    assert frames[2].x.tolist() == [1.25, 2.25, 4.0, 5.0]
    assert frames[2].x.dtype == np.float64


def test_empty_contact_frame_and_pairing(tmp_path):
    p = write_dump(tmp_path / "p.dump", [(0, [prow(1, 0.0), prow(2, 0.9)]),
                                         (5, [prow(1, 0.0), prow(2, 0.9)])])
    c = write_dump(tmp_path / "c.dump", [(0, []), (5, [crow(2, 1, -3.0, 0.1)])], kind="entries")
    creader = DumpReader(c, CONTACT_COLUMNS)
    assert creader.read(0).data.shape == (0, len(CONTACT_COLUMNS))
    pairs = list(iter_frames(DumpReader(p, PARTICLE_COLUMNS), creader))
    assert [pf.step for pf, _ in pairs] == [0, 5]
    assert len(pairs[0][1]) == 0 and len(pairs[1][1]) == 1


def test_pair_key_is_unordered():
    k1 = pair_keys(np.array([2, 7, 1]), np.array([1, 3, 2]))
    assert k1[0] == k1[2] == (1 << 32) | 2
    assert k1[1] == (3 << 32) | 7
    assert len(set(k1.tolist())) == 2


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


def test_contact_frame_touching_filters_delta(tmp_path):
    c = write_dump(tmp_path / "c.dump", [(0, [crow(1, 2, 1.0, 0.1), crow(2, 3, 0.0, -0.2),
                                              crow(3, 4, 0.0, 0.0)])], kind="entries")
    frame = ContactFrame.from_raw(DumpReader(c, CONTACT_COLUMNS).read(0)).touching()
    assert frame.id1.tolist() == [1] and frame.id2.tolist() == [2]

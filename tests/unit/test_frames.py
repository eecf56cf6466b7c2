"""postproc/frames.py: frames sorted by id, changing counts, empty contact frames, pairing
of particle and contact frames, unordered pair keys, touching contacts."""

from __future__ import annotations

import numpy as np

from handmade import write_dump
from postproc.frames import ContactFrame, ParticleFrame, pair_keys
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
from postproc.io.dump import DumpReader
from postproc.run import DumpSource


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
    pairs = list(DumpSource(DumpReader(p, PARTICLE_COLUMNS), creader).pairs())
    assert [pf.step for pf, _ in pairs] == [0, 5]
    assert len(pairs[0][1]) == 0 and len(pairs[1][1]) == 1


def test_pair_key_is_unordered():
    k1 = pair_keys(np.array([2, 7, 1]), np.array([1, 3, 2]))
    assert k1[0] == k1[2] == (1 << 32) | 2
    assert k1[1] == (3 << 32) | 7
    assert len(set(k1.tolist())) == 2


def test_contact_frame_touching_filters_delta(tmp_path):
    c = write_dump(tmp_path / "c.dump", [(0, [crow(1, 2, 1.0, 0.1), crow(2, 3, 0.0, -0.2),
                                              crow(3, 4, 0.0, 0.0)])], kind="entries")
    frame = ContactFrame.from_raw(DumpReader(c, CONTACT_COLUMNS).read(0)).touching()
    assert frame.id1.tolist() == [1] and frame.id2.tolist() == [2]

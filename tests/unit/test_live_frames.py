"""postproc.live without LIGGGHTS: raw steps (LIGGGHTS's atom order) to frames by id, and the
shared-memory ring between two processes."""

from __future__ import annotations

import mmap
import multiprocessing

import numpy as np
import pytest

from postproc.live.library import LiveError
from postproc.live.ring import Ring
from postproc.live.source import FrameBuilder, LiveSource, RawStep


def _raw(step, ids, *, constants=True, final=False, contacts=None):
    n = len(ids)
    ids = np.asarray(ids, np.int32)
    x = np.column_stack([ids * 1.0, ids * 10.0, np.zeros(n)])  # x = id, y = 10 id
    v = np.column_stack([ids * 0.5, -ids * 0.5, np.zeros(n)])
    om = np.column_stack([np.zeros(n), np.zeros(n), ids * 2.0])
    fw = np.column_stack([ids * 3.0, ids * 4.0, np.zeros(n)])
    kind = np.where(ids == 3, 2, 1).astype(np.int32)
    consts = (kind, 0.1 * ids, 7.0 * ids) if constants else None
    a = np.zeros((0, 10)) if contacts is None else np.asarray(contacts, float)
    return RawStep(step, ids, x, v, om, fw, a, consts, final)


def test_frames_are_by_id_whatever_the_atom_order():
    b = FrameBuilder()
    p, c = b.build(_raw(0, [1, 2, 3]))
    assert p.id.tolist() == [1, 2, 3] and p.x.tolist() == [1.0, 2.0, 3.0]
    # LIGGGHTS re-sorted its atoms: the new order comes with the constants again
    p, c = b.build(_raw(1, [3, 1, 2]))
    assert p.id.tolist() == [1, 2, 3]
    assert p.x.tolist() == [1.0, 2.0, 3.0] and p.y.tolist() == [10.0, 20.0, 30.0]
    assert p.vy.tolist() == [-0.5, -1.0, -1.5] and p.omegaz.tolist() == [2.0, 4.0, 6.0]
    assert p.fwall_x.tolist() == [3.0, 6.0, 9.0] and p.fwall_y.tolist() == [4.0, 8.0, 12.0]
    assert p.radius.tolist() == pytest.approx([0.1, 0.2, 0.3]) and p.mass.tolist() == [7.0, 14.0, 21.0]
    assert p.type.tolist() == [1, 1, 2] and p.is_projectile.tolist() == [False, False, True]
    # same order, no constants: the cached order and constants are used
    p, _ = b.build(_raw(2, [3, 1, 2], constants=False))
    assert p.id.tolist() == [1, 2, 3] and p.x.tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(LiveError, match="duplicate particle ids"):
        b.build(_raw(3, [2, 1, 2]))


def test_contact_columns_follow_the_compute_layout():
    # id1 id2 periodic fx fy fz shear_x shear_y shear_z delta
    row = [1, 2, 0, 5.0, -6.0, 0.0, 1e-6, 2e-6, 0.0, 3e-5]
    _, c = FrameBuilder().build(_raw(0, [1, 2, 3], contacts=[row]))
    assert (c.id1.tolist(), c.id2.tolist()) == ([1], [2]) and c.id1.dtype == np.int64
    assert (c.fx[0], c.fy[0], c.shear_y[0], c.delta[0]) == (5.0, -6.0, 2e-6, 3e-5)


def test_live_source_marks_the_final_snapshot_and_skips_the_resumed_step():
    raws = [_raw(0, [1, 2, 3]), _raw(1, [1, 2, 3], constants=False),
            _raw(2, [1, 2, 3], constants=False, final=True)]
    done = []
    src = LiveSource(raws, 2, table_every=10, on_processed=done.append, skip_first=True)
    steps = [p.step for p, _ in src.pairs()]
    assert steps == [1, 2] and done == [1, 2]
    assert src.final_step == 2 and src.is_snapshot(2) and src.is_snapshot(0) and not src.is_snapshot(1)


def _writer(buf, sems, n):
    ring = Ring(buf, n, 8, 2, *sems)
    ring.put(_raw(0, [1, 2, 3], contacts=[[1, 2, 0, 1.0, 2.0, 0, 0, 0, 0, 1e-5]]))
    ring.put(_raw(1, [3, 1, 2], contacts=[]))
    ring.put(_raw(2, [3, 1, 2], constants=False, final=True))


def test_the_ring_passes_steps_between_processes_in_order():
    ctx = multiprocessing.get_context("fork")
    buf = mmap.mmap(-1, 1 << 20)
    free, filled, abort = ctx.Semaphore(0), ctx.Semaphore(0), ctx.Value("i", 0)
    for _ in range(2):
        free.release()
    child = ctx.Process(target=_writer, args=(buf, (free, filled, abort), 3))
    child.start()
    ring = Ring(buf, 3, 8, 2, free, filled, abort)
    got = [(r.step, r.ids.tolist(), r.contacts.shape[0], r.constants is not None, r.final,
            r.x[:, 0].tolist()) for r in ring.steps()]
    child.join()
    assert child.exitcode == 0
    assert got == [(0, [1, 2, 3], 1, True, False, [1.0, 2.0, 3.0]),
                   (1, [3, 1, 2], 0, True, False, [3.0, 1.0, 2.0]),
                   (2, [3, 1, 2], 0, False, True, [3.0, 1.0, 2.0])]


def test_the_ring_refuses_lost_atoms_and_too_many_contacts():
    ctx = multiprocessing.get_context("fork")
    buf = mmap.mmap(-1, 1 << 20)
    free = ctx.Semaphore(1)
    ring = Ring(buf, 3, 1, 1, free, ctx.Semaphore(0), ctx.Value("i", 0))
    with pytest.raises(LiveError, match="2 atoms, the run started with 3"):
        ring.put(_raw(5, [1, 2]))
    with pytest.raises(LiveError, match="2 contact rows, more than the ring's 1"):
        ring.put(_raw(5, [1, 2, 3], contacts=[[1, 2] + [0] * 8] * 2))


def test_deck_arguments_are_var_triples():
    from postproc.live.driver import _deck_args

    assert _deck_args(["-var", "OUT", "r", "-var", "V", "30"]) == {"OUT": "r", "V": "30"}
    with pytest.raises(ValueError, match=r"-var NAME VALUE triples, got \['-var', 'V'\]"):
        _deck_args(["-var", "OUT", "r", "-var", "V"])  # a value missing
    with pytest.raises(ValueError, match=r"got \['V', '30'\]"):
        _deck_args(["V", "30"])

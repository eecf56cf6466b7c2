"""postproc/analysis/events.py: openings, creations and strong/weak transfers on hand-built frames."""

from __future__ import annotations

from handmade import CROWNS, FRAMES, run
from postproc.analysis.events import Events


def test_events_three_frames():
    ev = Events()
    run(FRAMES, CROWNS, [ev])
    s = ev.results.sample
    assert s["openings_cum"].tolist() == [0, 1, 2]
    assert s["creations_cum"].tolist() == [0, 1, 1]
    assert s["weak_to_strong_cum"].tolist() == [0, 1, 2]
    assert s["strong_to_weak_cum"].tolist() == [0, 1, 1]
    c = ev.results.crowns
    # openings: (3,4) at 3.0 in A -> crown 3; (2,3) at 2.0 in B -> crown 2 (crown at k-1)
    assert c["openings_cum"][-1].tolist() == [0, 0, 1, 1, 0, 0]
    assert c["creations_cum"][-1].tolist() == [0, 0, 0, 0, 1, 0]  # (4,5) at 4.0 in B
    # weak->strong: (2,3) at 2.0 in B, (1,2) at 1.0 + 1 in C -> both crown 2 (crown at k)
    assert c["weak_to_strong_cum"][-1].tolist() == [0, 0, 2, 0, 0, 0]
    # strong->weak: (2,1), listed reversed in B, at 1.0 -> crown 1
    assert c["strong_to_weak_cum"][-1].tolist() == [0, 1, 0, 0, 0, 0]


def test_events_before_impact_are_ignored():
    ev = Events()
    run(FRAMES, CROWNS, [ev], impact_step=2)  # only the B -> C transition counts
    s = ev.results.sample
    assert s["openings_cum"].tolist() == [0, 0, 1]
    assert s["creations_cum"].tolist() == [0, 0, 0]
    assert s["weak_to_strong_cum"].tolist() == [0, 0, 1]
    assert s["strong_to_weak_cum"].tolist() == [0, 0, 0]

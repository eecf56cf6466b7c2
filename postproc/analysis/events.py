"""Contact events between consecutive dump frames (Bourrier et al. 2010, Fig. 6).

Grain-grain contacts (delta > 0) are keyed by their unordered pair key. Between frames k-1
and k:

* opening: key present at k-1, absent at k; counted in its crown at k-1 (contact point);
* creation: absent at k-1, present at k; counted in its crown at k;
* weak_to_strong / strong_to_weak: present at both, strong/weak class changed; crown at k.

Events are counted between consecutive frames fed (every dump frame; in a live run, every
time step), and recorded at the snapshot frames. Counts are cumulative (``*_cum``), zero up
to the frame before the first impact frame (the
first frame with a projectile contact or a projectile velocity change, see
:mod:`postproc.geometry`): the transition *into* the first impact frame is the
first one counted, since the impact happens inside it; transitions before it (the deposit at
rest) are ignored. Without any projectile contact, counting starts at the first frame.
Events depend on the dump interval (a contact that opens and closes between two frames is not
seen), which is why the paper tracks cumulative counts.

Real openings (gap-tolerant): an opening counted above is *raw*: it includes the chatter of
almost-unloaded contacts whose overlap flickers around zero. A raw opening becomes *pending*;
at each later frame fed, a pending pair that is in the contact list again is *closed*
(chatter: ``openings_closed_cum``), and one whose gap |x_1 - x_2| - r_1 - r_2 (from the
particles' current positions and radii) exceeds the tolerance ``analysis.opening_gap_rm`` x RM
(default 0.01 Rm) is a *real* opening (``openings_real_cum``), counted once, at that frame, in
the crown of its contact point when it left the list. A pair still pending at the end is
neither (``openings_pending``, sample). The share of chatter is
openings_closed_cum / openings_cum.

Implementation: sorted int64 keys matched with :func:`numpy.searchsorted` (same indices as
:func:`numpy.intersect1d`), :func:`numpy.bincount`; no Python loop over contacts.
"""

from __future__ import annotations

import numpy as np

from postproc.analysis.base import AnalysisBase, column
from postproc.geometry import crown_sum
from postproc.state import FrameState

EVENT_NAMES = ("openings", "creations", "weak_to_strong", "strong_to_weak")


def _present(values: np.ndarray, sorted_keys: np.ndarray) -> np.ndarray:
    """Shape of ``values``, bool: the value is one of ``sorted_keys`` (sorted, unique); a binary
    search per value, cheaper per frame than :func:`numpy.isin`'s sort of both."""
    pos = np.searchsorted(sorted_keys, values)
    hit = pos < sorted_keys.size
    hit[hit] = sorted_keys[pos[hit]] == values[hit]
    return hit


def count_events(prev_keys: np.ndarray, prev_strong: np.ndarray, prev_crown: np.ndarray,
                 keys: np.ndarray, strong: np.ndarray, crown: np.ndarray, n_crowns: int
                 ) -> dict[str, np.ndarray]:
    """Events between two frames, per crown.

    Parameters
    ----------
    prev_keys, keys : numpy.ndarray
        Sorted unique int64 pair keys at k-1 and k, shapes ``(a,)`` and ``(b,)``.
    prev_strong, strong : numpy.ndarray
        Bool strong flags aligned with the keys.
    prev_crown, crown : numpy.ndarray
        int64 crowns of the contact points aligned with the keys.
    n_crowns : int

    Returns
    -------
    dict
        ``openings``, ``creations``, ``weak_to_strong``, ``strong_to_weak``: arrays of shape
        ``(n_crowns,)`` (float64 counts), plus ``*_total`` floats for the whole sample.
    """
    # common keys of two sorted unique arrays: ia (in prev_keys) and ib (in keys), both
    # increasing, as numpy.intersect1d(..., assume_unique=True, return_indices=True) gives them
    pos = np.searchsorted(keys, prev_keys)
    hit = pos < keys.size
    hit[hit] = keys[pos[hit]] == prev_keys[hit]
    ia = np.flatnonzero(hit)
    ib = pos[ia]
    kept_prev = np.zeros(prev_keys.size, bool)
    kept_prev[ia] = True
    kept_now = np.zeros(keys.size, bool)
    kept_now[ib] = True
    w2s = ~prev_strong[ia] & strong[ib]
    s2w = prev_strong[ia] & ~strong[ib]
    out = {
        "openings": crown_sum(prev_crown[~kept_prev], None, n_crowns),
        "creations": crown_sum(crown[~kept_now], None, n_crowns),
        "weak_to_strong": crown_sum(crown[ib][w2s], None, n_crowns),
        "strong_to_weak": crown_sum(crown[ib][s2w], None, n_crowns),
    }
    totals = {
        "openings_total": float((~kept_prev).sum()),
        "creations_total": float((~kept_now).sum()),
        "weak_to_strong_total": float(w2s.sum()),
        "strong_to_weak_total": float(s2w.sum()),
    }
    out.update(totals)
    return out


class Events(AnalysisBase):
    """Cumulative openings, creations and strong/weak transfers."""

    name = "events"
    requires = ("networks",)  # transfers are between the networks' strong and weak classes
    _cols = tuple(column(f"{k}_cum", "-", f"cumulative {meaning} since the first impact frame",
                         "int64")
                  for k, meaning in zip(EVENT_NAMES, ("contact openings", "contact creations",
                                                      "weak -> strong transfers",
                                                      "strong -> weak transfers")))
    _gap_cols = (
        column("openings_real_cum", "-", "cumulative openings whose gap then exceeded "
                                         "opening_gap_rm (real openings)", "int64"),
        column("openings_closed_cum", "-", "cumulative openings that closed again before their "
                                           "gap exceeded opening_gap_rm (chatter)", "int64"),
    )
    columns = {"crowns": _cols + _gap_cols,
               "sample": _cols + _gap_cols + (
                   column("openings_pending", "-", "raw openings neither closed nor real yet",
                          "int64"),)}

    def _prepare(self, context) -> None:
        self._start = context.impact_step
        self._prev: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        n = context.crowns.n
        self._cum = {k: np.zeros(n) for k in EVENT_NAMES}
        self._tot = {k: 0.0 for k in EVENT_NAMES}
        self._rm = float(context.params.get("RM", 1.0))
        self._pend_keys = np.empty(0, np.int64)  # keys of the pending raw openings
        self._pend_crown = np.empty(0, np.int64)
        for k in ("openings_real", "openings_closed"):
            self._cum[k] = np.zeros(n)
            self._tot[k] = 0.0

    def _single_frame(self, s: FrameState):
        keys = s.gg_keys
        if keys.size > 1 and np.any(np.diff(keys) == 0):
            raise ValueError(f"step {s.step}: a grain pair is listed twice in the contact dump")
        strong = s.gg_sorted(s.is_strong)
        crown = s.gg_sorted(s.contact_crown)
        counting = self._start is None or s.step >= self._start
        if self._prev is not None and counting:
            ev = count_events(*self._prev, keys, strong, crown, s.crowns.n)
            for k in EVENT_NAMES:
                self._cum[k] = self._cum[k] + ev[k]
                self._tot[k] += ev[k + "_total"]
            self._follow_openings(s, keys)
        self._prev = (keys, strong, crown)
        if s.snapshot:
            names = EVENT_NAMES + ("openings_real", "openings_closed")
            crowns = {f"{k}_cum": self._cum[k].copy() for k in names}
            sample = {f"{k}_cum": self._tot[k] for k in names}
            sample["openings_pending"] = float(self._pend_keys.size)
            self.record(crowns, sample)

    def _follow_openings(self, s: FrameState, keys: np.ndarray) -> None:
        """Add this transition's raw openings to the pending ones, then resolve the pending:
        back in the list (closed), or gap above the tolerance (real)."""
        prev_keys, _, prev_crown = self._prev
        opened = ~_present(prev_keys, keys)
        pk = np.concatenate([self._pend_keys, prev_keys[opened]])
        pc = np.concatenate([self._pend_crown, prev_crown[opened]])
        if pk.size == 0:
            return
        n = s.crowns.n
        closed = _present(pk, keys)
        gap = self._gap(s, pk)
        real = ~closed & (gap > s.settings.opening_gap_rm * self._rm)
        for name, mask in (("openings_closed", closed), ("openings_real", real)):
            self._cum[name] = self._cum[name] + crown_sum(pc[mask], None, n)
            self._tot[name] += float(mask.sum())
        keep = ~closed & ~real
        self._pend_keys, self._pend_crown = pk[keep], pc[keep]  # any order: looked up in keys

    @staticmethod
    def _gap(s: FrameState, pair_keys: np.ndarray) -> np.ndarray:
        """Gap |x1 - x2| - r1 - r2 of each pair at this frame, m (+inf if a grain is gone)."""
        p = s.p
        id1, id2 = pair_keys >> 32, pair_keys & 0xFFFFFFFF
        out = np.full(pair_keys.size, np.inf)
        i = np.minimum(np.searchsorted(p.id, id1), max(p.id.size - 1, 0))
        j = np.minimum(np.searchsorted(p.id, id2), max(p.id.size - 1, 0))
        if p.id.size == 0:
            return out
        ok = (p.id[i] == id1) & (p.id[j] == id2)
        i, j = i[ok], j[ok]
        out[ok] = np.hypot(p.x[i] - p.x[j], p.y[i] - p.y[j]) - p.radius[i] - p.radius[j]
        return out

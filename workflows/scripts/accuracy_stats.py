"""Accuracy-cost study (issue 13, item 4): a setting judged against the seed-to-seed spread.

Every member of a family runs on the same N sample seeds as the family's reference
(``accuracy.realisations``, ``accuracy_plan.py``): on seed k the member gives ``v_k`` and the
reference ``r_k`` (same deposit, same impact point), so the paired difference
``d_k = v_k - r_k`` holds the effect of the setting and not that of the sample.

The test (:func:`paired_test`) is an **equivalence test** whose margin is the natural
variability: a setting is *indistinguishable* from the reference on a number when the 95 %
confidence interval of the mean paired difference,

    mean(d) +- t(0.975, n - 1) * std(d) / sqrt(n)      (Student t, n - 1 degrees of freedom)

lies inside +- s_ref, the seed-to-seed standard deviation (ddof 1) of the reference ensemble
on that number. A setting whose mean error is smaller than what a new sample changes anyway
cannot be told from the reference by any study of this impact; the margin is the scale of
the question, not a fixed 2 %. It is an interval-inclusion test (two one-sided t tests at
2.5 % each): the burden is on showing equivalence, so with few seeds (wide intervals: t(0.975,
4) = 2.78 for 5 seeds) it refuses more settings than it would with many, never fewer; a
"different" at small N may be a lack of seeds, an "indistinguishable" is not. The two-sided
paired t-test p-value (H0: mean d = 0) is reported for information only: a large p is not
evidence of equivalence.

Per-crown numbers (KE-peak time and value, event counts, openings stop time) are tested crown
by crown, and a metric is indistinguishable only when every crown compared is (an
intersection-union test: no correction for the number of crowns is needed, and none is made
in the other direction either). The tables show the crown with the largest
``(|mean d| + half-width) / s_ref``. Numbers undefined in a seed (a normal restitution needs a
rebound; a crown may hold too few grains or too few events) are compared over the seeds where
both runs define them; ``n`` is shown, and fewer than 2 pairs (or a reference spread from
fewer than 2 seeds) give no verdict (``undecided``, n/a in the tables), which does not count against the setting.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import stats

from postproc.ensemble import t_quantile

INDISTINGUISHABLE = "indistinguishable"
DIFFERENT = "different"
UNDECIDED = "undecided"
#: Relative floor of the margin: a reference whose seeds all give the same number (a KE-peak
#: time on the same frame) has s_ref = 0, and two runs then agree only up to rounding.
ROUNDING = 1e-9
#: Per-crown metrics and the scalar ones, in the order of the tables.
CROWN_METRICS = ("ke_peak_time", "ke_peak", "openings", "weak_to_strong", "strong_to_weak", "openings_stop_time")
SCALAR_METRICS = ("front_speed", "restitution", "energy_excess")
_COUNTS = {"openings": "openings_cum", "weak_to_strong": "weak_to_strong_cum",
           "strong_to_weak": "strong_to_weak_cum"}


# --------------------------------------------------------------------------- the test

def paired_test(values: Sequence[float], refs: Sequence[float],
                ref_ensemble: Sequence[float] | None = None) -> dict[str, Any]:
    """Equivalence of ``values`` and ``refs`` paired by seed, with the reference's spread as margin.

    Parameters
    ----------
    values, refs : sequence of float, one per seed (NaN or None = undefined in that seed)
        The member's and the reference's number on seeds 1..N.
    ref_ensemble : sequence of float, optional
        The reference's number on every seed where it is defined, for its spread (default
        ``refs``: the spread is over all the reference's seeds, paired or not).

    Returns
    -------
    dict
        ``n`` (pairs), ``n_ref``, ``ref_mean``, ``ref_std`` (ddof 1), ``mean_diff``, ``half``
        (95 % half-width), ``ci_low``, ``ci_high``, ``margin`` (``ref_std``, at least
        :data:`ROUNDING` x |ref_mean|), ``ratio`` = (|mean_diff| + half) / margin, ``p_value``
        (paired t-test, for information) and ``verdict``.
    """
    v = np.array([np.nan if x is None else x for x in values], dtype=float)
    r = np.array([np.nan if x is None else x for x in refs], dtype=float)
    if v.shape != r.shape:
        raise ValueError(f"paired values need one per seed each: {v.size} values, {r.size} references")
    ens = r if ref_ensemble is None else np.array([np.nan if x is None else x for x in ref_ensemble], dtype=float)
    ens = ens[np.isfinite(ens)]
    both = np.isfinite(v) & np.isfinite(r)
    d = v[both] - r[both]
    n, n_ref = int(d.size), int(ens.size)
    out: dict[str, Any] = {"n": n, "n_ref": n_ref, "ref_mean": float(ens.mean()) if n_ref else math.nan,
                           "ref_std": float(ens.std(ddof=1)) if n_ref > 1 else math.nan}
    mean = float(d.mean()) if n else math.nan
    sd = float(d.std(ddof=1)) if n > 1 else math.nan
    half = t_quantile(n) * sd / math.sqrt(n) if n > 1 else math.nan
    margin = max(out["ref_std"], ROUNDING * abs(out["ref_mean"])) if n_ref > 1 else math.nan
    if n > 1 and sd > 0:
        p = float(stats.ttest_rel(v[both], r[both]).pvalue)
    elif n > 1:  # every difference the same: exactly zero, or a certain shift
        p = 1.0 if mean == 0 else 0.0
    else:
        p = math.nan
    if n < 2 or not math.isfinite(margin):
        ratio, verdict = math.nan, UNDECIDED
    else:
        excursion = abs(mean) + half
        ratio = excursion / margin if margin > 0 else (0.0 if excursion == 0 else math.inf)
        verdict = INDISTINGUISHABLE if excursion <= margin else DIFFERENT
    return out | {"mean_diff": mean, "half": half, "ci_low": mean - half, "ci_high": mean + half,
                  "margin": margin, "ratio": ratio, "p_value": p, "verdict": verdict}


def combine(results: Mapping[Any, Mapping[str, Any]]) -> tuple[Any, dict[str, Any] | None]:
    """One metric's verdict over its items (crowns): ``different`` if any item is, else
    ``indistinguishable`` if any item has a verdict, else ``undecided``; with the item shown, the one
    of largest ratio among those with a verdict (or the first, when none has)."""
    if not results:
        return None, None
    decided = {k: r for k, r in results.items() if r["verdict"] != UNDECIDED}
    if not decided:
        key = next(iter(results))
        return key, dict(results[key])
    key = max(decided, key=lambda k: decided[k]["ratio"])
    out = dict(decided[key])
    out["verdict"] = DIFFERENT if any(r["verdict"] == DIFFERENT for r in decided.values()) else INDISTINGUISHABLE
    out["items"] = len(decided)
    return key, out


# --------------------------------------------------------------------------- the numbers of a run

def run_numbers(summary: Mapping[str, Any], crowns: pd.DataFrame) -> dict[str, Any]:
    """What the paired comparison reads from one run: per crown its grains (max over time of
    ``n_particles``), final cumulative counts, KE-peak time and value, openings stop time; the
    front speed, the projectile outcome's normal restitution (None unless a rebound) and the
    energy excess."""
    grains = crowns.groupby("crown")["n_particles"].max()
    cols = [c for c in _COUNTS.values() if c in crowns]
    last = crowns.sort_values("step").groupby("crown")[cols].last()
    per: dict[int, dict[str, Any]] = {}
    for k in sorted(set(grains.index.astype(int))):
        per[k] = {"grains": int(grains.get(k, 0))}
        for name, col in _COUNTS.items():
            per[k][name] = float(last.at[k, col]) if col in last and k in last.index else None
    for row in summary.get("crowns", []):
        k = int(row["crown"])
        per.setdefault(k, {"grains": 0})
        for m in ("ke_peak_time", "ke_peak", "openings_stop_time"):
            per[k][m] = row.get(m)
    outcome = (summary.get("projectile") or {}).get("outcome") or {}
    return {"crowns": per, "front_speed": (summary.get("front") or {}).get("speed"),
            "restitution": outcome.get("restitution_normal"),
            "energy_excess": (summary.get("energy") or {}).get("max_excess")}


def _num(x: Any) -> float:
    return math.nan if x is None else float(x)


def paired_items(var: Mapping[str, Any], ref: Mapping[str, Any], min_crown_grains: int,
                 min_count: int) -> dict[str, dict[Any, tuple[float, float]]]:
    """``metric -> item -> (v, r)`` on one seed (item: crown, or None for a scalar); a crown
    counts as in the seed-1 comparison (``accuracy_report.metric_errors``): KE peaks over crowns
    with ``min_crown_grains`` grains in both runs, counts and the openings stop time over the
    crowns present in both whose reference count is at least ``min_count``. ``paired_items(ref,
    ref, ...)`` gives the reference's own numbers, for its spread."""
    vc, rc = var["crowns"], ref["crowns"]
    out: dict[str, dict[Any, tuple[float, float]]] = {m: {} for m in (*CROWN_METRICS, *SCALAR_METRICS)}
    for k in sorted(set(vc) & set(rc)):
        a, b = vc[k], rc[k]
        if a.get("grains", 0) >= min_crown_grains and b.get("grains", 0) >= min_crown_grains:
            for m in ("ke_peak_time", "ke_peak"):
                out[m][k] = (_num(a.get(m)), _num(b.get(m)))
        for m in _COUNTS:
            if b.get(m) is not None and b[m] >= min_count:
                out[m][k] = (_num(a.get(m)), _num(b.get(m)))
        if b.get("openings") is not None and b["openings"] >= min_count:
            out["openings_stop_time"][k] = (_num(a.get("openings_stop_time")), _num(b.get("openings_stop_time")))
    for m in SCALAR_METRICS:
        out[m][None] = (_num(var.get(m)), _num(ref.get(m)))
    return out


def metric_verdicts(variant_runs: Sequence[Mapping[str, Any] | None],
                    reference_runs: Sequence[Mapping[str, Any] | None],
                    min_crown_grains: int, min_count: int) -> dict[str, dict[str, Any]]:
    """Each metric's paired test over the seeds (``variant_runs[i]`` and ``reference_runs[i]``:
    :func:`run_numbers` of seed i, None when that seed is missing).

    Returns ``metric -> result`` (:func:`paired_test`'s keys, combined over crowns by
    :func:`combine`, with ``crown``: the crown shown, None for a scalar metric).
    """
    if len(variant_runs) != len(reference_runs):
        raise ValueError("one variant run and one reference run per seed")
    n = len(reference_runs)
    pairs = [paired_items(v, r, min_crown_grains, min_count) if v is not None and r is not None else None
             for v, r in zip(variant_runs, reference_runs)]
    own = [paired_items(r, r, min_crown_grains, min_count) if r is not None else None for r in reference_runs]
    out = {}
    for metric in (*CROWN_METRICS, *SCALAR_METRICS):
        items = sorted({k for p in pairs if p for k in p[metric]}, key=lambda k: -1 if k is None else k)
        results = {}
        for item in items:
            v = [pairs[i][metric][item][0] if pairs[i] and item in pairs[i][metric] else math.nan for i in range(n)]
            r = [pairs[i][metric][item][1] if pairs[i] and item in pairs[i][metric] else math.nan for i in range(n)]
            ens = [own[i][metric][item][1] if own[i] and item in own[i][metric] else math.nan for i in range(n)]
            results[item] = paired_test(v, r, ens)
        item, result = combine(results)
        if result is None:
            result = paired_test([], [], [])
        out[metric] = result | {"crown": item}
    return out

"""Refuse numerically unstable runs before any table is written.

An explicit DEM run whose time step is above the stability limit (bypassing the scene check
``numerics.dt_fraction <= DT_FRACTION_MAX`` of :mod:`postproc.scene`) either loses atoms, and
LIGGGHTS stops with an error, or its energy grows without bound. :func:`check_sample_table`
looks at the whole-sample energy budget and refuses the run when

* any energy is NaN or infinite from some row to the end (a blown-up state), or
* grains are lost (``n_particles`` below its release value), or
* the total energy exceeds the input plus the tangential spring's source,
  max (e_total - e_input - e_spring_source) / e_input, by more than :data:`ENERGY_EXCESS_MAX`
  (without an ``e_spring_source`` column, S = 0).

A non-finite value in one row with finite rows after it is not an instability (a blown-up
state never recovers) but a damaged value in a dump or projectile.txt: it is refused as
:class:`CorruptValueError`, with a message that says so instead of advising a smaller time step.

Why 5 %: physically e_total <= e_input + S (friction only dissipates; S is the energy
LIGGGHTS's incremental tangential spring injects when its stiffness changes at fixed shear
displacement, ~2 % of e_input in a frictional bed, see :mod:`postproc.analysis.energies`).
A stable run still shows a small corrected excess: the integration error (~2e-4 at the
default dt) and the between-frame quadrature error of S, which at a coarse dump interval can
miss up to the whole of S (~2 %; tests/test_hard_cases.py H4 and docs/hard_cases.md). A
blown-up run exceeds the input by orders of magnitude within a few dump frames (H7: x 5e5 at
DT_FRAC 2). 5 % separates the two with margin on both sides.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

#: Largest accepted max (e_total - e_input - e_spring_source) / e_input of a run (see the
#: module docstring).
ENERGY_EXCESS_MAX = 0.05

_FINITE_COLUMNS = ("ek_material", "ek_projectile", "es", "ep_gravity", "e_total", "e_input")


class UnstableRunError(ValueError):
    """The run is numerically unstable; its results must not be used (one-line message)."""


class CorruptValueError(ValueError):
    """A non-finite value in one row between finite ones: a damaged file, not an instability."""


def _where(sdf: pd.DataFrame, k: int) -> str:
    return f"step {int(sdf['step'].iloc[k])} (t = {float(sdf['time'].iloc[k]):.6g} s)"


def check_sample_table(sdf: pd.DataFrame, run_dir: Path | str,
                       excess_max: float = ENERGY_EXCESS_MAX) -> None:
    """Raise :class:`UnstableRunError` when the sample table shows an unstable run.

    Parameters
    ----------
    sdf : pandas.DataFrame
        The sample table (``tables.sample_table``): step, time, energies, n_particles.
    run_dir : path
        Named in the message.
    excess_max : float
        Largest accepted (e_total - e_input - e_spring_source) / e_input.
    """
    if len(sdf) == 0:
        return
    hint = ("a failed run, not results; reduce the time step "
            "(scene numerics.dt_fraction, deck DT_FRAC / DT_HERTZ_FRAC)")
    found: list[tuple[int, str]] = []  # (row, what) of the first failure of each check
    cols = [c for c in _FINITE_COLUMNS if c in sdf.columns]
    values = sdf[cols].to_numpy(dtype=float)
    bad = ~np.isfinite(values).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        if not bad[k:].all():
            # an instability never recovers: finite rows after a non-finite one mean a damaged value
            column = cols[int(np.flatnonzero(~np.isfinite(values[k]))[0])]
            raise CorruptValueError(
                f"{run_dir}: corrupt value: {column} is {values[k][cols.index(column)]} at {_where(sdf, k)} "
                f"while {int((~bad[k:]).sum())} later rows are finite: a damaged dump or projectile.txt "
                "(disk, copy or hand edit), not a numerical instability; run the impact again")
        found.append((k, "non-finite energy"))
    if "n_particles" in sdf.columns:
        n = sdf["n_particles"].to_numpy()
        lost = n < n[0]
        if lost.any():
            k = int(np.flatnonzero(lost)[0])
            found.append((k, f"{int(n[0] - n[k])} grain(s) lost"))
    if "e_total" in sdf.columns and "e_input" in sdf.columns:
        e_in = sdf["e_input"].to_numpy(dtype=float)
        spring = (sdf["e_spring_source"].to_numpy(dtype=float) if "e_spring_source" in sdf.columns
                  else 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            excess = (sdf["e_total"].to_numpy(dtype=float) - e_in - spring) / np.abs(e_in)
        over = excess > excess_max
        if over.any():
            k = int(np.flatnonzero(over)[0])
            found.append((k, f"total energy exceeds the input (+ spring source) by "
                             f"{100 * excess[k]:.3g} % "
                             f"(limit {100 * excess_max:g} %, max {100 * np.nanmax(excess):.3g} %)"))
    if found:
        k, what = min(found)
        raise UnstableRunError(f"{run_dir}: numerically unstable: {what} at {_where(sdf, k)}; "
                               f"{hint}")

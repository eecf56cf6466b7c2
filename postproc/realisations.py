"""Realisations of a scene: the runs of an ensemble.

One impact on one sample is one draw of a random experiment. A scene's ``ensemble`` section
asks for ``realisations`` runs that differ in what ``vary`` names:

* ``seed``: realisation k (1-based) uses ``sample.seed + k - 1``, so each has its own deposit
  (realisation 1 is the scene's own sample and shares its deposit);
* ``impact_point``: one deposit, the impact point moved along the surface to
  ``impact.x_offset_rm + x_span_rm * (v_k - 1/2)``, where ``v_k`` is the k-th term of the base-2
  van der Corput sequence (1/2, 1/4, 3/4, 1/8, ...): realisation 1 strikes the scene's own point,
  the points fill the span evenly at any count, and adding realisations keeps the earlier ones
  (their runs are not redone);
* ``both``: realisation k has seed k and impact point k.

Each realisation is an ordinary run (its own folder, deposit shared where the sample is the
same), in ``results/SCENE/realisations/r=NNN`` (or ``.../sweep/KEY=VALUE/.../r=NNN`` when the scene
is swept too); :mod:`postproc.ensemble` turns their tables into statistics.
"""

from __future__ import annotations

import copy
from typing import Any

#: Realisation folders: ``r=NNN`` (a Hive partition; 3 digits, so that adding realisations
#: never renames a folder).
LABEL_DIGITS = 3
#: Folder of the realisations of an un-swept scene, below ``results/SCENE``.
REALISATIONS_DIR = "realisations"
#: Folder of an ensemble's statistics, beside the realisations' folder.
ENSEMBLE_DIR = "ensemble"


def van_der_corput(k: int, base: int = 2) -> float:
    """The ``k``-th term (k >= 1) of the van der Corput sequence in ``base``: k's digits mirrored
    about the radix point (1 -> 1/2, 2 -> 1/4, 3 -> 3/4, 4 -> 1/8 in base 2), in (0, 1)."""
    if k < 1:
        raise ValueError(f"van der Corput index must be >= 1, got {k}")
    value, denom = 0.0, 1.0
    while k:
        k, digit = divmod(k, base)
        denom *= base
        value += digit / denom
    return value


def ensemble_of(scene: dict[str, Any]) -> dict[str, Any]:
    """The scene's ensemble section (one realisation when the scene has none)."""
    return scene.get("ensemble") or {"realisations": 1, "vary": "seed", "x_span_rm": 0.0}


def is_ensemble(scene: dict[str, Any]) -> bool:
    """Whether the scene asks for more than one realisation."""
    return ensemble_of(scene)["realisations"] > 1


def varies_seed(scene: dict[str, Any]) -> bool:
    return ensemble_of(scene)["vary"] in ("seed", "both")


def varies_impact_point(scene: dict[str, Any]) -> bool:
    return ensemble_of(scene)["vary"] in ("impact_point", "both")


def impact_offset_rm(scene: dict[str, Any], k: int) -> float:
    """Impact offset [Rm] of realisation ``k`` (the scene's own offset if the point does not vary)."""
    centre = float(scene["impact"]["x_offset_rm"])
    if not varies_impact_point(scene):
        return centre
    return centre + float(ensemble_of(scene)["x_span_rm"]) * (van_der_corput(k) - 0.5)


def seed_of(scene: dict[str, Any], k: int) -> int:
    """Sample seed index of realisation ``k``."""
    return int(scene["sample"]["seed"]) + (k - 1 if varies_seed(scene) else 0)


def label(k: int) -> str:
    """Folder name of realisation ``k``: ``r=001``."""
    return f"r={k:0{LABEL_DIGITS}d}"


def realisation(scene: dict[str, Any], k: int) -> dict[str, Any]:
    """Realisation ``k`` (1-based) of ``scene``: a copy with its seed and impact offset set; its
    ``ensemble`` section is kept (the run knows it belongs to an ensemble)."""
    out = copy.deepcopy(scene)
    out["sample"]["seed"] = seed_of(scene, k)
    out["impact"]["x_offset_rm"] = round(impact_offset_rm(scene, k), 12)
    return out


def realisations(scene: dict[str, Any]) -> list[tuple[int, dict[str, Any]]]:
    """``(k, scene of realisation k)`` for k = 1 .. realisations."""
    return [(k, realisation(scene, k)) for k in range(1, ensemble_of(scene)["realisations"] + 1)]


def offset_bounds(scene: dict[str, Any]) -> tuple[float, float]:
    """The lowest and highest impact offsets [Rm] of the scene's realisations."""
    offsets = [impact_offset_rm(scene, k) for k in range(1, ensemble_of(scene)["realisations"] + 1)]
    return min(offsets), max(offsets)

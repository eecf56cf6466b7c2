"""Accuracy-cost study (issue 6): what each numerical choice costs in time and in error.

The study (``accuracy:`` section of a workflow config, ``workflows/config/accuracy.yaml``,
rules in ``workflows/rules/accuracy.smk``) runs variants of one impact. Four families are
varied one at a time, the others staying at ``defaults``:

* ``dt_fraction``: dt as a fraction of the Rayleigh time (``DT_FRAC``);
* ``dump_every``: dump interval in steps (``DUMP_EVERY``);
* ``g_scale``: shear modulus factor, for the deposit *and* the impact (a softer deposit is a
  different deposit; the decks' Rayleigh rule rescales dt);
* ``size_rm``: ``[L, D]`` of the impact sample in Rm, trimmed from the same deposit (the
  impact deck keeps the grains inside L x D centred on the deposit).

The reference of a family is its finest member (smallest dt fraction, smallest dump interval,
largest G factor = the real material, largest sample) with the others at the defaults, so
each family's errors are its own, and every variant of a family shares the reference's
deposit wherever the family allows (all but ``g_scale``).

Metrics (:func:`metric_errors`), each a relative error ``|v - r| / |r|`` against the
reference unless said otherwise:

* ``ke_peak_time``, ``ke_peak``: max over the crowns present in both runs with at least
  ``min_crown_grains`` grains (max over time of ``n_particles``, in both runs) of the error of
  ``summary.json`` ``crowns[k].ke_peak_time`` / ``ke_peak``;
* ``front_speed``: ``front.speed``;
* ``openings``, ``weak_to_strong``, ``strong_to_weak``: last row per crown of
  ``crowns.parquet`` ``openings_cum`` / ``weak_to_strong_cum`` / ``strong_to_weak_cum``, max
  over the crowns present in both whose reference count is at least ``min_count``;
* ``openings_stop_time``: ``crowns[k].openings_stop_time``, max over the crowns whose
  reference openings count is at least ``min_count``;
* ``restitution``: ``projectile.restitution_normal``;
* ``energy_excess``: ``energy.max_excess`` of the variant itself, an absolute number (the
  largest relative energy surplus, <= 0 physically), not compared with the reference.

A metric the reference lacks (None) is NaN for every variant of the family; a metric the
variant lacks while the reference has it is +inf (a failure). Costs come from Snakemake
``benchmark:`` files (wall ``s``, ``cpu_time``, ``max_rss``) of the impact and analyse jobs
and from the sizes of the dumps.
"""

from __future__ import annotations

import copy
import json
import logging
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from postproc.scene import (SCENE_DIR, SceneError, check_semantics, deposit_vars, impact_vars,
                            load_scene, validate_against_schema)

log = logging.getLogger(__name__)

FAMILIES = ("dt_fraction", "dump_every", "g_scale", "size_rm")
DEFAULTS: dict[str, Any] = {"dt_fraction": 0.1, "dump_every": 100, "g_scale": 1.0, "size_rm": [100, 50]}
#: How each family orders its members, finest first (the reference).
_FINEST = {
    "dt_fraction": lambda v: v,
    "dump_every": lambda v: v,
    "g_scale": lambda v: -v,
    "size_rm": lambda v: -v[0] * v[1],
}
METRICS = ("ke_peak_time", "ke_peak", "front_speed", "openings", "weak_to_strong", "strong_to_weak",
           "openings_stop_time", "restitution", "energy_excess")
#: Metrics grouped for the Pareto panels.
METRIC_GROUPS = {
    "KE peak (time, value)": ("ke_peak_time", "ke_peak"),
    "front speed": ("front_speed",),
    "event counts (openings, transfers)": ("openings", "weak_to_strong", "strong_to_weak"),
    "openings stop time": ("openings_stop_time",),
    "projectile restitution": ("restitution",),
    "energy excess (absolute)": ("energy_excess",),
}
_COUNTS = {"openings": "openings_cum", "weak_to_strong": "weak_to_strong_cum",
           "strong_to_weak": "strong_to_weak_cum"}


# --------------------------------------------------------------------------- planning

@dataclass
class Variant:
    """One row of the study: a family member and the run that gives it."""

    family: str
    value: Any
    setting: dict[str, Any]
    key: str
    reference_key: str
    is_reference: bool


@dataclass
class Study:
    """The expanded ``accuracy:`` config."""

    scene_name: str
    out: str
    t_end: float
    dt_hertz_fraction: float | None
    defaults: dict[str, Any]
    variants: list[Variant]
    min_crown_grains: int = 20
    min_count: int = 100
    tolerance: float = 0.02
    docs: bool = False
    scenes: dict[str, dict[str, Any]] = field(default_factory=dict)  # run key -> scene

    @property
    def run_keys(self) -> list[str]:
        return sorted({v.key for v in self.variants})

    @property
    def deposit_keys(self) -> list[str]:
        return sorted({deposit_label(self.setting_of(k)) for k in self.run_keys})

    def setting_of(self, key: str) -> dict[str, Any]:
        return next(v.setting for v in self.variants if v.key == key)

    def impact_vars(self, key: str) -> dict[str, Any]:
        """Deck variables of one run (the Hertz bound of the study, no checkpoints)."""
        out = impact_vars(self.scenes[key])
        if self.dt_hertz_fraction is not None:
            out["DT_HERTZ_FRAC"] = self.dt_hertz_fraction
        out["CHECKPOINT"] = 0
        return out

    def deposit_vars(self, dep: str) -> dict[str, Any]:
        key = next(k for k in self.run_keys if deposit_label(self.setting_of(k)) == dep)
        return deposit_vars(self._deposit_scene(self.scenes[key]))

    def _deposit_scene(self, scene: dict[str, Any]) -> dict[str, Any]:
        dep = copy.deepcopy(scene)
        dep["sample"]["length_rm"], dep["sample"]["depth_rm"] = self.base_size
        return dep

    @property
    def base_size(self) -> list[float]:
        return list(self.defaults["size_rm"])

    def manifest(self) -> dict[str, Any]:
        """JSON-able description read by ``postproc accuracy``."""
        return {"scene": self.scene_name, "out": self.out, "t_end": self.t_end,
                "dt_hertz_fraction": self.dt_hertz_fraction, "defaults": self.defaults,
                "min_crown_grains": self.min_crown_grains, "min_count": self.min_count,
                "tolerance": self.tolerance,
                "variants": [asdict(v) for v in self.variants],
                "deposits": {k: deposit_label(self.setting_of(k)) for k in self.run_keys}}


def _fmt(x: Any) -> str:
    return f"{x:g}" if isinstance(x, (int, float)) else str(x)


def run_label(setting: Mapping[str, Any]) -> str:
    """Folder name of a run: ``dt0.1_dump100_g1_100x50``."""
    size = "x".join(_fmt(s) for s in setting["size_rm"])
    return (f"dt{_fmt(setting['dt_fraction'])}_dump{_fmt(setting['dump_every'])}"
            f"_g{_fmt(setting['g_scale'])}_{size}")


def deposit_label(setting: Mapping[str, Any]) -> str:
    """Folder name of a deposit: only the shear modulus changes it (``g0.1``)."""
    return f"g{_fmt(setting['g_scale'])}"


def value_label(family: str, value: Any) -> str:
    if family == "size_rm":
        return "x".join(_fmt(s) for s in value)
    if family == "g_scale":
        return f"G x{_fmt(value)}"
    return _fmt(value)


def variant_scene(base: dict[str, Any], setting: Mapping[str, Any], t_end: float) -> dict[str, Any]:
    """The base scene with one study setting applied."""
    scene = copy.deepcopy(base)
    num = scene["numerics"]
    num["dt_fraction"] = float(setting["dt_fraction"])
    num["dump_every"] = int(setting["dump_every"])
    num["t_end"] = float(t_end)
    num["checkpoint_dt"] = min(num["checkpoint_dt"], 10 * float(t_end))
    scene["sample"]["material"]["shear_modulus"] = base["sample"]["material"]["shear_modulus"] * setting["g_scale"]
    scene["sample"]["length_rm"], scene["sample"]["depth_rm"] = (float(s) for s in setting["size_rm"])
    return scene


def load_study(config: Mapping[str, Any], source: str = "config", scene_dir: Path = SCENE_DIR) -> Study:
    """Validate the config (schema, then the study's own rules) and expand its variants.

    Raises
    ------
    SceneError
        One line naming ``source``, the key, the value and what is allowed.
    """
    # a study config alone (no scenes list) is valid; Snakemake merges it with default.yaml
    validate_against_schema({"scenes": "-", **config}, "config", source)
    if "accuracy" not in config:
        raise SceneError(f"{source}: accuracy: missing; use --configfile workflows/config/accuracy.yaml")
    acc = config["accuracy"]
    base = load_scene(scene_dir / f"{acc['scene']}.yaml")
    defaults = {**DEFAULTS, **(acc.get("defaults") or {})}
    base_size = defaults["size_rm"]
    variants: list[Variant] = []
    scenes: dict[str, dict[str, Any]] = {}
    for family, values in acc["families"].items():
        ref_value = sorted(values, key=_FINEST[family])[0]
        ref_setting = {**defaults, family: ref_value}
        for value in values:
            where = f"{source}: accuracy.families.{family}"
            if family == "size_rm" and (value[0] > base_size[0] or value[1] > base_size[1]):
                raise SceneError(f"{where} = {value!r}: must be at most the deposit's size "
                                 f"accuracy.defaults.size_rm = {base_size} (the impact trims the deposit)")
            setting = {**defaults, family: value}
            key = run_label(setting)
            if key not in scenes:
                scene = variant_scene(base, setting, acc["t_end"])
                check_semantics(scene, f"{where} ({value_label(family, value)})")
                scenes[key] = scene
            variants.append(Variant(family, value, setting, key, run_label(ref_setting), value == ref_value))
    return Study(acc["scene"], acc.get("out", "results/accuracy"), float(acc["t_end"]),
                 acc.get("dt_hertz_fraction"), defaults, variants,
                 int(acc.get("min_crown_grains", 20)), int(acc.get("min_count", 100)),
                 float(acc.get("tolerance", 0.02)), bool(acc.get("docs", False)), scenes)

"""Accuracy-cost study (issue 6), planning: the variants of one impact and their runs.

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

With ``realisations: N`` every member runs on N sample seeds (realisation k has seed index
``sample.seed + k - 1``, :func:`postproc.realisations.seed_of`; one deposit per G and seed, in
``deposits/gG/r=00k``), in ``runs/SETTING/r=00k``. Member and reference share seed k (the same
deposit but in the G family, where a softer G is another packing of the same poured grains; the
same impact point): a paired design, whose differences isolate the setting.
Live families (the dump family with ``live_dump_family``) run on seed 1 only: there every
member is the same trajectory, analysed at every step, so the seed adds nothing to a
comparison that is exact. Only seed 1 is timed ``timing_repeats`` times; the other seeds once.

Planning only: which runs, which deposits, which deck variables (:func:`load_study`,
:class:`Study`), and the helpers ``workflows/rules/accuracy.smk`` calls. The errors, costs,
report and figure are ``accuracy_report.py`` beside this file.
"""

from __future__ import annotations

import copy
import math
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping

from postproc.realisations import label as realisation_label
from postproc.realisations import realisation
from postproc.scene import (
    SceneError,
    check_semantics,
    deposit_vars,
    impact_vars,
    load_scene,
    validate_against_schema,
)

FAMILIES = ("dt_fraction", "dump_every", "g_scale", "size_rm")
DEFAULTS: dict[str, Any] = {"dt_fraction": 0.1, "dump_every": 100, "g_scale": 1.0, "size_rm": [100, 50]}
#: How each family orders its members, finest first (the reference).
_FINEST = {
    "dt_fraction": lambda v: v,
    "dump_every": lambda v: v,
    "g_scale": lambda v: -v,
    "size_rm": lambda v: -v[0] * v[1],
}

# --------------------------------------------------------------------------- planning

@dataclass
class Variant:
    """One row of the study: a family member and the run that gives it."""

    family: str
    value: Any
    setting: dict[str, Any]
    key: str  # the setting's folder; its runs are run_key(key, k) for k in seeds
    reference_key: str
    is_reference: bool
    live: bool = False
    seeds: list[int] = field(default_factory=lambda: [1])  # realisation indices k (1-based)

    @property
    def run_keys(self) -> list[str]:
        return [run_key(self.key, k) for k in self.seeds]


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
    timing_repeats: int = 1
    dump_fixed_time: bool = True
    scenes: dict[str, dict[str, Any]] = field(default_factory=dict)  # run key -> scene
    realisations: int = 1

    @property
    def run_keys(self) -> list[str]:
        return sorted({k for v in self.variants for k in v.run_keys})

    @property
    def live_keys(self) -> list[str]:
        """Runs in the live mode (``postproc live``: tables straight from the run)."""
        return sorted({k for v in self.variants if v.live for k in v.run_keys})

    @property
    def file_keys(self) -> list[str]:
        """Runs in the files mode (LIGGGHTS writes dumps, ``postproc analyse`` reads them)."""
        return sorted({k for v in self.variants if not v.live for k in v.run_keys})

    @staticmethod
    def timed(keys: list[str], repeated: bool) -> list[str]:
        """The keys whose jobs are timed ``timing_repeats`` times (seed 1: ``repeated``) or once."""
        first = realisation_label(1)
        return [k for k in keys if (k.rsplit("/", 1)[-1] == first) == repeated]

    def table_every(self, key: str) -> int:
        return int(self.scenes[key]["numerics"]["table_every"])

    @property
    def deposit_keys(self) -> list[str]:
        return sorted({self.deposit_of(k) for k in self.run_keys})

    def setting_of(self, key: str) -> dict[str, Any]:
        """The setting of a run key (``SETTING/r=00k``) or of a setting folder."""
        folder = key.split("/", 1)[0]
        return next(v.setting for v in self.variants if v.key == folder)

    def deposit_of(self, key: str) -> str:
        """Deposit folder of a run key: one per G and seed (``g1/r=002``)."""
        return f"{deposit_label(self.setting_of(key))}/{key.rsplit('/', 1)[-1]}"

    def impact_vars(self, key: str) -> dict[str, Any]:
        """Deck variables of one run (the Hertz bound of the study, no checkpoints)."""
        out = impact_vars(self.scenes[key])
        if self.dt_hertz_fraction is not None:
            out["DT_HERTZ_FRAC"] = self.dt_hertz_fraction
        out["CHECKPOINT"] = 0
        return out

    def deposit_vars(self, dep: str) -> dict[str, Any]:
        key = next(k for k in self.run_keys if self.deposit_of(k) == dep)
        return deposit_vars(self._deposit_scene(self.scenes[key]))

    def _deposit_scene(self, scene: dict[str, Any]) -> dict[str, Any]:
        dep = copy.deepcopy(scene)
        dep["sample"]["length_rm"], dep["sample"]["depth_rm"] = self.base_size
        return dep

    @property
    def base_size(self) -> list[float]:
        return list(self.defaults["size_rm"])

    def manifest(self) -> dict[str, Any]:
        """JSON-able description read by ``accuracy_report.py``."""
        return {"scene": self.scene_name, "out": self.out, "t_end": self.t_end,
                "dt_hertz_fraction": self.dt_hertz_fraction, "defaults": self.defaults,
                "min_crown_grains": self.min_crown_grains, "min_count": self.min_count,
                "tolerance": self.tolerance, "dump_fixed_time": self.dump_fixed_time,
                "realisations": self.realisations, "timing_repeats": self.timing_repeats,
                "variants": [asdict(v) for v in self.variants],
                "deposits": {k: self.deposit_of(k) for k in self.run_keys}}


def _fmt(x: Any) -> str:
    return f"{x:g}" if isinstance(x, (int, float)) else str(x)


def run_label(setting: Mapping[str, Any], live: bool = False) -> str:
    """Folder name of a run: ``dt0.1_dump100_g1_100x50`` (``..._live``: the live mode, where
    ``dump`` is the table interval)."""
    size = "x".join(_fmt(s) for s in setting["size_rm"])
    return (f"dt{_fmt(setting['dt_fraction'])}_dump{_fmt(setting['dump_every'])}"
            f"_g{_fmt(setting['g_scale'])}_{size}" + ("_live" if live else ""))


def deposit_label(setting: Mapping[str, Any]) -> str:
    """Folder name of a deposit's G: only the shear modulus (and the seed) changes it (``g0.1``)."""
    return f"g{_fmt(setting['g_scale'])}"


def run_key(setting_key: str, k: int) -> str:
    """Run key of realisation ``k`` of a setting: ``dt0.1_dump100_g1_100x50/r=001``."""
    return f"{setting_key}/{realisation_label(k)}"


def seed_scene(scene: dict[str, Any], k: int) -> dict[str, Any]:
    """``scene`` on realisation ``k``'s sample seed (:func:`postproc.realisations.seed_of`), at
    its own impact point; its ensemble section stays that of one run."""
    single = copy.deepcopy(scene.get("ensemble") or {"realisations": 1, "vary": "seed", "x_span_rm": 0.0})
    out = realisation({**scene, "ensemble": {**single, "realisations": max(k, 1), "vary": "seed"}}, k)
    out["ensemble"] = single
    return out


def value_label(family: str, value: Any) -> str:
    if family == "size_rm":
        return "x".join(_fmt(s) for s in value)
    if family == "g_scale":
        return f"G x{_fmt(value)}"
    return _fmt(value)


def variant_scene(base: dict[str, Any], setting: Mapping[str, Any], t_end: float,
                  live: bool = False) -> dict[str, Any]:
    """The base scene with one study setting applied: in the files mode, dumps (and so table
    rows) every ``dump_every`` steps; live, table rows every ``dump_every`` steps and no dump."""
    scene = copy.deepcopy(base)
    num = scene["numerics"]
    num["mode"] = "live" if live else "files"
    num["dt_fraction"] = float(setting["dt_fraction"])
    num["dump_every"] = int(setting["dump_every"])
    num["table_every"] = int(setting["dump_every"])
    # the study's analyses only: no VTK, no pictures (their dumps would be timed too)
    scene["analyses"] = [a for a in scene["analyses"] if a not in ("vtk", "render")]
    num["t_end"] = float(t_end)
    num["checkpoint_dt"] = min(num["checkpoint_dt"], 10 * float(t_end))
    material = scene["sample"]["material"]
    material["shear_modulus"] = base["sample"]["material"]["shear_modulus"] * setting["g_scale"]
    scene["sample"]["length_rm"], scene["sample"]["depth_rm"] = (float(s) for s in setting["size_rm"])
    return scene


def _with_dump_time(defaults: Mapping[str, Any], family: str, value: Any, fixed_time: bool) -> dict[str, Any]:
    """``defaults`` with ``family = value``; with ``fixed_time``, the dt and G families keep the
    defaults' dump interval in physical time (dt ~ dt_fraction / sqrt(G) under the Rayleigh rule),
    so that their errors are integration errors, not a coarser or finer sampling in time."""
    setting = {**defaults, family: value}
    if fixed_time and family in ("dt_fraction", "g_scale"):
        ratio = ((defaults["dt_fraction"] / setting["dt_fraction"])
                 * math.sqrt(setting["g_scale"] / defaults["g_scale"]))
        setting["dump_every"] = max(1, int(round(defaults["dump_every"] * ratio)))
    return setting


def load_study(config: Mapping[str, Any], source: str = "config",
               scene_dir: Path = Path("workflows/scenes")) -> Study:
    """Validate the config (schema, then the study's own rules) and expand its variants.

    Raises
    ------
    SceneError
        One line naming ``source``, the key, the value and what is allowed.
    """
    # a study config alone (no scenes list) is valid; Snakemake merges it with default.yaml
    validate_against_schema({"scenes": "placeholder", **config}, "config", source)
    if "accuracy" not in config:
        raise SceneError(f"{source}: accuracy: missing; use --configfile workflows/config/accuracy.yaml")
    acc = config["accuracy"]
    base = load_scene(scene_dir / f"{acc['scene']}.yaml")
    defaults = {**DEFAULTS, **(acc.get("defaults") or {})}
    base_size = defaults["size_rm"]
    n_seeds = int(acc.get("realisations", 1))
    variants: list[Variant] = []
    scenes: dict[str, dict[str, Any]] = {}
    for family, values in acc["families"].items():
        ref_value = sorted(values, key=_FINEST[family])[0]
        ref_setting = _with_dump_time(defaults, family, ref_value, acc.get("dump_fixed_time", True))
        live = family == "dump_every" and bool(acc.get("live_dump_family", False))
        for value in values:
            where = f"{source}: accuracy.families.{family}"
            if family == "size_rm" and (value[0] > base_size[0] or value[1] > base_size[1]):
                raise SceneError(f"{where} = {value!r}: must be at most the deposit's size "
                                 f"accuracy.defaults.size_rm = {base_size} (the impact trims the deposit)")
            setting = _with_dump_time(defaults, family, value, acc.get("dump_fixed_time", True))
            key = run_label(setting, live)
            seeds = [1] if live else list(range(1, n_seeds + 1))
            for k in seeds:
                if run_key(key, k) not in scenes:
                    scene = seed_scene(variant_scene(base, setting, acc["t_end"], live), k)
                    check_semantics(scene, f"{where} ({value_label(family, value)}, seed {scene['sample']['seed']})")
                    scenes[run_key(key, k)] = scene
            variants.append(Variant(family, value, setting, key, run_label(ref_setting, live),
                                    value == ref_value, live, seeds))
    return Study(acc["scene"], acc.get("out", "results/accuracy"), float(acc["t_end"]),
                 acc.get("dt_hertz_fraction"), defaults, variants,
                 int(acc.get("min_crown_grains", 20)), int(acc.get("min_count", 100)),
                 float(acc.get("tolerance", 0.02)), bool(acc.get("docs", False)),
                 int(acc.get("timing_repeats", 1)), bool(acc.get("dump_fixed_time", True)), scenes, n_seeds)


# --------------------------------------------------------------------------- workflow helpers

def workflow_study(config: Mapping[str, Any]) -> Study | None:
    """The study of a Snakemake config (None without an ``accuracy`` section); a bad config
    stops the workflow with one line on stderr, as workflows/rules/common.smk does."""
    if "accuracy" not in config:
        return None
    try:
        return load_study(config, "accuracy config (--configfile)")
    except SceneError as exc:
        sys.stderr.write(f"Error in the workflow input: {exc}\n")
        sys.exit(1)


def report_outputs(study: Study | None) -> list[str]:
    """Files of the report rule: the study's tables and figure, and the docs if asked."""
    if study is None:
        return []
    outs = [f"{study.out}/{name}" for name in ("accuracy.csv", "accuracy_ensemble.csv", "accuracy_verdicts.csv",
                                                "accuracy.md", "pareto.png", "spread.png")]
    if study.docs:
        outs += ["docs/accuracy.md", "docs/accuracy_summary.md", "docs/accuracy_pareto.png",
                 "docs/accuracy_spread.png"]
    return outs

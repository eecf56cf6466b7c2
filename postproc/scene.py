"""Scenes: load, validate and translate a scene file into deck variables.

A scene (``workflows/scenes/NAME.yaml``) holds every physical and numerical choice of one
impact study. It is an *overlay*: its keys are merged, section by section, over its base scene
(``base: NAME``, default ``_base``: ``_base.yaml`` of the same folder holds every default), so
a scene states only what it changes. Files whose name starts with ``_`` are bases, not scenes.
A scene file in a folder without ``_base.yaml`` and without a ``base:`` key stands alone.

This module is used by the Snakemake workflow (``workflows/rules/common.smk``) and by
``postproc validate``, so that bad input gets the same one-line message from both, before
LIGGGHTS starts. Messages name the file, the key, the value and what is allowed. The schemas
are package data (``postproc/schemas``; ``workflows/schemas`` links to them); the scene folder
is always passed in, never looked up from the package's location.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
import shutil
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import yaml

import postproc.analysis  # noqa: F401  (registers every analysis)
from postproc.analysis.base import PRODUCTS, REGISTRY, analysis_needs
from postproc.liggghts import format_value, var_args  # noqa: F401  (var_args: rules use it)
from postproc.realisations import (
    ENSEMBLE_DIR,
    REALISATIONS_DIR,
    ensemble_of,
    is_ensemble,
    offset_bounds,
    realisations,
    varies_seed,
)
from postproc.realisations import label as realisation_label

#: Largest accepted dt as a fraction of the Rayleigh time. Explicit DEM with Hertz contacts is
#: commonly run at 0.1-0.3 t_R; beyond ~0.5 the fastest contact mode is no longer resolved.
DT_FRACTION_MAX = 0.5
#: Largest accepted dt as a fraction of the Hertz contact time (about 20 steps per contact).
DT_HERTZ_FRACTION_MAX = 0.05
#: The sample must be at least this many projectile diameters long and deep.
MIN_SAMPLE_PROJECTILE_DIAMETERS = 4.0
#: First prime of the seed sequence; seed index k maps to the k-th prime from here.
SEED_PRIME_START = 15485863
#: Base scene of an overlay that names none.
DEFAULT_BASE = "_base"
#: Largest scene file read, bytes (a scene is a few kB; this refuses a stray large file).
MAX_SCENE_BYTES = 1 << 20


class _SceneLoader(yaml.SafeLoader):
    """Safe YAML with three changes for scenes: ``4e10`` is a number (as in YAML 1.2), a key
    given twice is an error (YAML would keep the last silently), and aliases are refused
    (a scene needs none, and nested aliases can expand without bound)."""

    def compose_node(self, parent, index):  # type: ignore[override]
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, "aliases (*name) are not allowed in scenes",
                                              event.start_mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):  # type: ignore[override]
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(None, None, f"key '{key}' is given twice",
                                                        key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_SceneLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                |[-+]?\.(?:inf|Inf|INF)
                |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def read_yaml(path: Path) -> Any:
    """Parse a scene or config YAML file (numbers like ``4e10`` are floats; duplicate keys and
    aliases are errors). Raises :class:`SceneError` naming the file for any problem."""
    path = Path(path)
    source = _display(path)
    try:
        if path.stat().st_size > MAX_SCENE_BYTES:
            raise SceneError(f"{source}: {path.stat().st_size} bytes: larger than a scene can be "
                             f"({MAX_SCENE_BYTES} bytes)")
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(f"{source}: not UTF-8 text (byte {exc.start}): not a scene file") from None
    except OSError as exc:
        raise SceneError(f"{source}: cannot be read: {exc.strerror}") from None
    try:
        return yaml.load(text, Loader=_SceneLoader)
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        line = f" (line {where.line + 1})" if where is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SceneError(f"{source}: not a valid scene YAML{line}: {problem}") from None


class SceneError(ValueError):
    """Bad scene or config input, with a message for people (one line)."""


@dataclass
class Run:
    """One impact run of the workflow.

    Attributes
    ----------
    run_id : str
        Path below ``results/``: ``SCENE`` or ``SCENE/sweep/KEY=VALUE,...``.
    scene_name : str
        Name of the scene file it comes from.
    scene : dict
        The scene with sweep values applied.
    swept : dict
        Dotted key -> value of the swept keys (empty for a base run).
    realisation : int
        k (1-based) of a realisation of an ensemble (:mod:`postproc.realisations`), else 0.
    ensemble_id : str or None
        Path below ``results/`` of the ensemble's statistics (``SCENE/ensemble`` or
        ``SCENE/sweep/KEY=VALUE/.../ensemble``) for a realisation, else None.
    """

    run_id: str
    scene_name: str
    scene: dict[str, Any]
    swept: dict[str, Any] = field(default_factory=dict)
    realisation: int = 0
    ensemble_id: str | None = None


def _error(source: str, key: str, value: Any, allowed: str) -> SceneError:
    return SceneError(f"{source}: {key} = {value!r}: {allowed}")


def analysis_names() -> list[str]:
    """Names a scene may list under ``analyses``: the registered analyses and the products."""
    return [*REGISTRY, *PRODUCTS]


def _schema(name: str) -> dict[str, Any]:
    """A schema of the package data; the scene's analysis names come from the registry."""
    schema = json.loads(resources.files("postproc.schemas").joinpath(f"{name}.schema.json").read_text())
    if name == "scene":
        schema["properties"]["analyses"]["items"] = {"enum": analysis_names()}
    return schema


def _path_of(error: jsonschema.ValidationError) -> str:
    return ".".join(str(p) for p in error.absolute_path) or "(top level)"


def _schema_message(error: jsonschema.ValidationError) -> str:
    """Say what is allowed, in words, for the common schema failures."""
    schema = error.schema if isinstance(error.schema, dict) else {}
    kind = error.validator
    if kind == "additionalProperties":
        allowed = sorted(schema.get("properties", {}))
        return f"unknown key; allowed keys here: {', '.join(allowed)}"
    if kind == "required":
        return error.message
    if kind in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
        sign = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}[kind]
        return f"must be {sign} {error.validator_value} ({schema.get('description', '')})".replace(" ()", "")
    if kind == "type":
        return f"must be of type {error.validator_value}"
    if kind == "enum":
        return f"must be one of {error.validator_value}"
    if kind == "minItems":
        return f"must list at least {error.validator_value} item(s)"
    if kind == "uniqueItems":
        return "must not list an item twice"
    return error.message


def validate_against_schema(data: Any, schema_name: str, source: str) -> None:
    """Validate ``data`` with ``workflows/schemas/<schema_name>.schema.json``.

    Raises
    ------
    SceneError
        On the first (deepest, then alphabetical) failure, naming ``source`` and the key.
    """
    validator = jsonschema.Draft202012Validator(_schema(schema_name))
    errors = sorted(validator.iter_errors(data), key=lambda e: (-len(e.absolute_path), _path_of(e)))
    if not errors:
        return
    err = errors[0]
    if err.validator == "additionalProperties":
        extra = sorted(set(err.instance) - set(err.schema.get("properties", {})))
        key = ".".join([*map(str, err.absolute_path), extra[0]]) if extra else _path_of(err)
        value = err.instance.get(extra[0]) if extra else err.instance
        raise _error(source, key, value, _schema_message(err))
    if err.validator == "required":
        raise SceneError(f"{source}: {_path_of(err)}: {err.message}")
    raise _error(source, _path_of(err), err.instance, _schema_message(err))


def _finite_numbers(data: Any, source: str, prefix: str = "") -> None:
    if isinstance(data, dict):
        for key, value in data.items():
            _finite_numbers(value, source, f"{prefix}{key}.")
    elif isinstance(data, float) and not math.isfinite(data):
        raise _error(source, prefix.rstrip("."), data, "must be a finite number")


def check_semantics(scene: dict[str, Any], source: str) -> None:
    """Checks a schema cannot express: relations between keys and numerical limits."""
    _finite_numbers(scene, source)
    sample, impact, num = scene["sample"], scene["impact"], scene["numerics"]
    effects, dep = scene["effects"], scene["deposition"]
    diameters = 2 * impact["projectile_radius_rm"]
    for key in ("length_rm", "depth_rm"):
        if sample[key] < MIN_SAMPLE_PROJECTILE_DIAMETERS * diameters:
            raise _error(source, f"sample.{key}", sample[key],
                         f"must be at least {MIN_SAMPLE_PROJECTILE_DIAMETERS:g} projectile diameters "
                         f"({MIN_SAMPLE_PROJECTILE_DIAMETERS * diameters:g} Rm)")
    check_ensemble(scene, source)
    if abs(impact["x_offset_rm"]) > sample["length_rm"] / 2 - diameters:
        raise _error(source, "impact.x_offset_rm", impact["x_offset_rm"],
                     f"must keep the impact one projectile diameter inside the walls "
                     f"(|offset| <= {sample['length_rm'] / 2 - diameters:g} Rm)")
    if num["dt_fraction"] > DT_FRACTION_MAX:
        raise _error(source, "numerics.dt_fraction", num["dt_fraction"],
                     f"must be <= {DT_FRACTION_MAX} of the Rayleigh time (stability limit of this scheme)")
    if num["dt_hertz_fraction"] > DT_HERTZ_FRACTION_MAX:
        raise _error(source, "numerics.dt_hertz_fraction", num["dt_hertz_fraction"],
                     f"must be <= {DT_HERTZ_FRACTION_MAX} of the Hertz time (about 20 steps per contact)")
    if dep["t_min"] > dep["t_max"]:
        raise _error(source, "deposition.t_min", dep["t_min"], f"must be <= deposition.t_max = {dep['t_max']}")
    if num["checkpoint_dt"] > num["t_end"] * 10:
        raise _error(source, "numerics.checkpoint_dt", num["checkpoint_dt"],
                     f"must be at most 10 x numerics.t_end = {num['t_end'] * 10:g} s")
    if effects["damping"] and effects["restitution"] >= 1.0:
        raise _error(source, "effects.restitution", effects["restitution"],
                     "must be < 1 when effects.damping is true (1 means no damping)")
    if not effects["damping"] and effects["restitution"] != 1.0:
        raise _error(source, "effects.restitution", effects["restitution"],
                     "must be 1.0 when effects.damping is false (set damping: true to use it)")
    if not effects["friction"] and effects["friction_deg"] != 0:
        raise _error(source, "effects.friction_deg", effects["friction_deg"],
                     "must be 0 when effects.friction is false")
    if not effects["rolling"] and effects["rolling_coefficient"] != 0:
        raise _error(source, "effects.rolling_coefficient", effects["rolling_coefficient"],
                     "must be 0 when effects.rolling is false")
    if effects["rolling"] and effects["rolling_coefficient"] <= 0:
        raise _error(source, "effects.rolling_coefficient", effects["rolling_coefficient"],
                     "must be > 0 when effects.rolling is true")
    if effects["rolling"] and "energies" in scene["analyses"]:
        raise _error(source, "analyses", scene["analyses"],
                     "'energies' needs effects.rolling false: the energy budget has no term for "
                     "the elastic rolling spring of epsd2")
    for name in scene["analyses"]:
        for needed in getattr(REGISTRY.get(name), "requires", ()):
            if needed not in scene["analyses"]:
                raise _error(source, "analyses", scene["analyses"],
                             f"'{name}' needs '{needed}' in the same list")
    if num["mode"] == "files" and num["table_every"] % num["dump_every"]:
        raise _error(source, "numerics.table_every", num["table_every"],
                     f"must be a multiple of numerics.dump_every = {num['dump_every']} in the files "
                     "mode (table rows are dump frames)")
    if num["end_on_rebound"] and "projectile" not in scene["analyses"]:
        raise _error(source, "numerics.end_on_rebound", num["end_on_rebound"],
                     "needs the 'projectile' analysis: the run would end before anything it reports")
    check_meaning(scene, source)


def check_ensemble(scene: dict[str, Any], source: str) -> None:
    """The realisations' seeds exist and their impact points stay one projectile diameter
    inside the walls."""
    ens = ensemble_of(scene)
    n = ens["realisations"]
    if n > 1 and varies_seed(scene) and scene["sample"]["seed"] + n - 1 > MAX_SEED:
        raise _error(source, "ensemble.realisations", n,
                     f"needs seeds up to {scene['sample']['seed'] + n - 1}, above the largest, {MAX_SEED}")
    if n < 2:
        return
    limit = scene["sample"]["length_rm"] / 2 - 2 * scene["impact"]["projectile_radius_rm"]
    low, high = offset_bounds(scene)
    if max(abs(low), abs(high)) > limit:
        raise _error(source, "ensemble.x_span_rm", ens["x_span_rm"],
                     f"puts impact points at {low:g} .. {high:g} Rm from the middle; they must stay one "
                     f"projectile diameter inside the walls (|offset| <= {limit:g} Rm)")


#: Initial gap between the projectile and the grain under it, Rm (decks/params/impact.lig GAP_RM).
GAP_RM = 0.01
#: Gravity of the decks (decks/params/numerics.lig G_ACC), m/s2.
G_ACC = 9.81
#: Default budgets of one run (scene keys numerics.max_steps and numerics.max_dump_gb).
MAX_STEPS_DEFAULT = 20_000_000
MAX_DUMP_GB_DEFAULT = 50.0
#: Bytes per dumped line: particles.dump (11 columns) and contacts.dump (9 columns).
PARTICLE_LINE_BYTES = 120
CONTACT_LINE_BYTES = 135
#: Contacts per particle in a dense quasi-2D packing (coordination ~4, two particles a contact).
CONTACTS_PER_PARTICLE = 2.0


def flight_time(scene: dict[str, Any]) -> float:
    """Time [s] the projectile takes to cross its initial gap (GAP_RM Rm) to the bed; inf if
    it never gets there (no speed towards the bed and no gravity)."""
    i = scene["impact"]
    gap = GAP_RM * scene["sample"]["rm"]
    v = i["speed"] * math.cos(math.radians(i["angle_deg"]))  # towards the bed
    g = G_ACC if scene["effects"]["gravity"] else 0.0
    if g > 0:
        return (-v + math.sqrt(v * v + 2.0 * g * gap)) / g
    return gap / v if v > 0 else math.inf


def check_free_space(scenes: list[dict[str, Any]], folder: Path, source: str) -> float:
    """Refuse runs whose estimated dumps (:func:`estimate_run`) exceed the free space of the
    file system of ``folder`` (LIGGGHTS ignores write errors: a full disk would only show as
    truncated dumps). Returns the bytes needed."""
    need = sum(estimate_run(scene)["dump_bytes"] for scene in scenes)
    where = Path(folder).resolve()
    while not where.exists():
        where = where.parent
    free = shutil.disk_usage(where).free
    if need > free:
        raise SceneError(f"{source}: the runs to do need about {need / 1e9:.3g} GB of dumps, "
                         f"{where} has {free / 1e9:.3g} GB free: free space, or lower "
                         "numerics.t_end / raise numerics.dump_every")
    return need


def estimate_run(scene: dict[str, Any]) -> dict[str, float]:
    """Estimates before a run: dt by the decks' rule (decks/lib/timestep.lig: the smaller of
    dt_fraction x Rayleigh time and dt_hertz_fraction x Hertz time of the smallest particle),
    steps (t_end / dt), particles (the sample's area over the mean disc area, an upper
    bound of a quasi-2D packing) and the bytes of the dumps the scene writes."""
    s, m, i, n = scene["sample"], scene["sample"]["material"], scene["impact"], scene["numerics"]
    rm, nu, shear, rho = s["rm"], m["poisson_ratio"], m["shear_modulus"], m["density"]
    ratio = s["mass_ratio"] ** (1.0 / 3.0)
    rmin = 2.0 * rm / (1.0 + ratio)
    rmax = rmin * ratio
    r_small = min(rmin, i["projectile_radius_rm"] * rm)
    t_rayleigh = math.pi * math.sqrt(rho / shear) / (0.1631 * nu + 0.8766) * r_small
    youngs = 2.0 * shear * (1.0 + nu)
    y_eff = youngs / (2.0 * (1.0 - nu * nu))
    m_small = 4.0 / 3.0 * math.pi * r_small ** 3 * rho
    v_ref = i["speed"] + abs(i["spin"]) * i["projectile_radius_rm"] * rm + 1e-9
    t_hertz = 2.87 * ((0.5 * m_small) ** 2 / (0.5 * r_small * y_eff ** 2 * v_ref)) ** 0.2
    dt = min(n["dt_fraction"] * t_rayleigh, n["dt_hertz_fraction"] * t_hertz)
    steps = math.ceil(n["t_end"] / dt)
    mean_r2 = ((rmax ** 3 - rmin ** 3) / (3.0 * (rmax - rmin))) if rmax > rmin else rmin ** 2
    particles = s["length_rm"] * s["depth_rm"] * rm * rm / (math.pi * mean_r2) + 1
    switches = output_switches(scene["analyses"], live=is_live(scene))
    frames = steps // n["dump_every"] + 1
    per_frame = (switches["DUMP_PARTICLES"] * PARTICLE_LINE_BYTES
                 + switches["DUMP_CONTACTS"] * CONTACT_LINE_BYTES * CONTACTS_PER_PARTICLE) * particles
    return {"dt": dt, "t_rayleigh": t_rayleigh, "t_hertz": t_hertz, "steps": float(steps),
            "particles": particles, "dump_bytes": frames * per_frame}


def check_meaning(scene: dict[str, Any], source: str) -> None:
    """Valid but meaningless scenes: a run that ends before the projectile reaches the bed or
    never reaches it, a sample thinner than one crown, a run above its step or dump budget."""
    i, e, n = scene["impact"], scene["effects"], scene["numerics"]
    if i["speed"] <= 0 and not e["gravity"]:
        raise _error(source, "impact.speed", i["speed"],
                     "must be > 0 when effects.gravity is false (the projectile would never move)")
    t_fly = flight_time(scene)
    if math.isinf(t_fly):
        raise _error(source, "impact.angle_deg", i["angle_deg"],
                     "sends the projectile away from the bed and gravity is off: it never arrives")
    if n["t_end"] <= t_fly:
        raise _error(source, "numerics.t_end", n["t_end"],
                     f"must be longer than the projectile's flight to the bed ({t_fly:.3g} s)")
    width = scene["crowns"]["width_rm"]
    if scene["sample"]["depth_rm"] < width:
        raise _error(source, "sample.depth_rm", scene["sample"]["depth_rm"],
                     f"must be at least one crown (crowns.width_rm = {width:g} Rm)")
    est = estimate_run(scene)
    max_steps = n.get("max_steps", MAX_STEPS_DEFAULT)
    if est["steps"] > max_steps:
        raise _error(source, "numerics.t_end", n["t_end"],
                     f"needs about {est['steps']:.3g} steps (dt {est['dt']:.3g} s), above the budget "
                     f"numerics.max_steps = {max_steps:.3g}; raise numerics.max_steps to run it")
    max_gb = n.get("max_dump_gb", MAX_DUMP_GB_DEFAULT)
    if est["dump_bytes"] > max_gb * 1e9:
        raise _error(source, "numerics.dump_every", n["dump_every"],
                     f"gives about {est['dump_bytes'] / 1e9:.3g} GB of dumps ({est['steps']:.3g} steps, "
                     f"~{est['particles']:.0f} particles), above the budget numerics.max_dump_gb = "
                     f"{max_gb:g}; raise numerics.max_dump_gb or numerics.dump_every")


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over`` merged into a copy of ``base``: mappings key by key, anything else replaced."""
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def resolve_scene(path: Path, _chain: tuple[Path, ...] = ()) -> dict[str, Any]:
    """A scene file merged over its base chain (not validated)."""
    path = Path(path)
    source = _display(path)
    data = read_yaml(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SceneError(f"{source}: a scene is a mapping of keys, got a {type(data).__name__}")
    explicit = "base" in data
    base_name = data.pop("base", None if path.stem == DEFAULT_BASE else DEFAULT_BASE)
    if base_name is None or (not explicit and not (path.parent / f"{DEFAULT_BASE}.yaml").is_file()):
        return data  # the base itself, or a stand-alone scene (no _base.yaml beside it)
    if not isinstance(base_name, str) or not SCENE_NAME.fullmatch(base_name.lstrip("_")):
        raise _error(source, "base", base_name, "must name a scene file of the same folder "
                     "(letters, digits, _ and -)")
    base_path = path.parent / f"{base_name}.yaml"
    if base_path.resolve() in {p.resolve() for p in (*_chain, path)}:
        raise _error(source, "base", base_name, "the scenes' bases form a loop")
    if not base_path.is_file():
        raise _error(source, "base", base_name, f"no such scene file {_display(base_path)}")
    return _merge(resolve_scene(base_path, (*_chain, path)), data)


def load_scene(path: Path) -> dict[str, Any]:
    """Read one scene file, merge it over its bases and validate it; raise
    :class:`SceneError` (one line naming the file) on bad input."""
    path = Path(path)
    source = _display(path)
    if not path.is_file():
        known = ", ".join(list_scenes(path.parent)) or "none"
        raise SceneError(f"{source}: no such scene file; known scenes: {known}")
    scene = resolve_scene(path)
    validate_against_schema(scene, "scene", source)
    check_semantics(scene, source)
    return scene


#: Scene names: a file name and a path component, safe in a shell word and a URL.
SCENE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")
SCENE_NAME_RULE = ("not a scene name: use letters, digits, _ and - only, starting with a "
                   "letter or digit")


def list_scenes(scene_dir: Path) -> list[str]:
    """Names of the scenes of a folder (``NAME.yaml`` files, bases ``_*`` excluded), sorted."""
    return sorted(p.stem for p in Path(scene_dir).glob("*.yaml") if SCENE_NAME.fullmatch(p.stem))


def _display(path: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def scene_names(config: dict[str, Any], source: str = "config") -> list[str]:
    """Scene names from ``config['scenes']`` (a list, one name, or 'a,b').

    Raises
    ------
    SceneError
        When no name is left (``scenes=,``) or a name is not a scene name (:data:`SCENE_NAME`:
        letters, digits, ``_`` and ``-``, first a letter or digit), so that no name can reach
        a shell command or a path outside ``results/``.
    """
    scenes = config.get("scenes")
    if isinstance(scenes, str):
        scenes = [s.strip() for s in scenes.split(",") if s.strip()]
    if not isinstance(scenes, list):
        raise _error(source, "scenes", scenes, "must be a scene name, a list of names or 'a,b'")
    if not scenes:
        raise _error(source, "scenes", config.get("scenes"), "names no scene (give at least one "
                     "scene name, e.g. scenes=demo)")
    for name in scenes:
        if not isinstance(name, str) or not SCENE_NAME.fullmatch(name):
            raise _error(source, "scenes", name, SCENE_NAME_RULE)
    return list(scenes)


def set_dotted(scene: dict[str, Any], dotted: str, value: Any, source: str) -> None:
    """Set ``scene['a']['b'] = value`` for ``dotted = 'a.b'``; the key must exist."""
    node = scene
    parts = dotted.split(".")
    for part in parts[:-1]:
        if not isinstance(node, dict) or part not in node:
            raise _error(source, dotted, value, "sweep key must name an existing scene key")
        node = node[part]
    if not isinstance(node, dict) or parts[-1] not in node:
        raise _error(source, dotted, value, "sweep key must name an existing scene key")
    node[parts[-1]] = value


def expand_runs(config: dict[str, Any], config_source: str, scene_dir: Path) -> list[Run]:
    """Validate the config and every scene it names; return the runs it asks for.

    A scene without sweeps gives one run (``run_id`` = scene name). A sweep gives one run per
    combination of values, ``run_id`` = ``SCENE/sweep/key=value/key2=value2/...`` (Hive partitions,
    one folder level per key, the last dotted part as key, in the sweep's order).
    """
    if isinstance(config, dict) and "scenes" in config:
        scene_names(config, config_source)  # the names first: one line about the bad one
    validate_against_schema(config, "config", config_source)
    sweeps = config.get("sweeps") or {}
    names = scene_names(config, config_source)
    for name in sweeps:
        if name not in names:
            raise _error(config_source, f"sweeps.{name}", sweeps[name], f"scene not listed in scenes {names}")
    runs: list[Run] = []
    for name in names:
        base = load_scene(scene_dir / f"{name}.yaml")
        sweep = sweeps.get(name) or {}
        if not sweep:
            source = _display(scene_dir / f"{name}.yaml")
            runs += _realisation_runs(Run(name, name, base), f"{REALISATIONS_DIR}/", source)
            continue
        keys = list(sweep)
        for values in itertools.product(*(sweep[k] for k in keys)):
            scene = copy.deepcopy(base)
            source = f"{config_source}: sweeps.{name}"
            for key, value in zip(keys, values):
                set_dotted(scene, key, value, source)
            # Hive partitions: one folder level per swept key (last dotted part), in config order
            label = "/".join(f"{k.split('.')[-1]}={format_value(v)}" for k, v in zip(keys, values))
            validate_against_schema(scene, "scene", f"{source} ({label})")
            check_semantics(scene, f"{source} ({label})")
            run = Run(f"{name}/sweep/{label}", name, scene, dict(zip(keys, values)))
            runs += _realisation_runs(run, "", f"{source} ({label})")
    return runs


def _realisation_runs(run: Run, folder: str, source: str) -> list[Run]:
    """``run`` itself, or for an ensemble scene its realisations (:mod:`postproc.realisations`):
    ``PARENT/{folder}r=NNN``, statistics in ``ENSEMBLE_PARENT/ensemble`` (for an un-swept scene
    ``SCENE/realisations/r=NNN`` and ``SCENE/ensemble``; for a sweep ``.../KEY=VALUE/r=NNN`` and
    ``.../KEY=VALUE/ensemble``). Each realisation is validated as a scene of its own."""
    if not is_ensemble(run.scene):
        return [run]
    ensemble_id = f"{run.run_id}/{ENSEMBLE_DIR}"
    out = []
    for k, scene in realisations(run.scene):
        tag = (f"{source} (realisation {k}: seed {scene['sample']['seed']}, "
               f"x_offset_rm {scene['impact']['x_offset_rm']:g})")
        check_semantics(scene, tag)
        out.append(Run(f"{run.run_id}/{folder}{realisation_label(k)}", run.scene_name, scene, dict(run.swept), k,
                       ensemble_id))
    return out


def seed_prime(index: int) -> int:
    """The ``index``-th prime (1-based) from :data:`SEED_PRIME_START`: distinct primes > 10000.

    The primes are counted with a deterministic Miller-Rabin test (no trial division up to
    the seed); the gaps between primes near 1.5e7 are about 17 on average, so seed k costs
    about 17 k tests. Seeds above :data:`MAX_SEED` are refused (one line).
    """
    if not isinstance(index, int) or index < 1:
        raise ValueError(f"seed index must be an integer >= 1, got {index!r}")
    if index > MAX_SEED:
        raise ValueError(f"seed index {index} is above the largest supported, {MAX_SEED}")
    count, candidate = 0, SEED_PRIME_START
    while True:
        if _is_prime(candidate):
            count += 1
            if count == index:
                return candidate
        candidate += 1


#: Largest seed index (about 3 s of prime counting): far more distinct samples than any study needs.
MAX_SEED = 100_000
#: Miller-Rabin witnesses that make the test exact for every n < 3.3e24 (all 64-bit integers).
_MR_BASES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41)


def _is_prime(n: int) -> bool:
    """Deterministic Miller-Rabin primality test (exact below 3.3e24)."""
    if n < 2:
        return False
    for p in _MR_BASES:
        if n % p == 0:
            return n == p
    d, r = n - 1, 0
    while d % 2 == 0:
        d //= 2
        r += 1
    for a in _MR_BASES:
        x = pow(a, d, n)
        if x in (1, n - 1):
            continue
        for _ in range(r - 1):
            x = x * x % n
            if x == n - 1:
                break
        else:
            return False
    return True


def _flag(value: bool) -> int:
    return 1 if value else 0


def deposit_vars(scene: dict[str, Any]) -> dict[str, Any]:
    """Variables of ``decks/deposit.lig`` for this scene."""
    s, m, d = scene["sample"], scene["sample"]["material"], scene["deposition"]
    return {
        "RM": s["rm"], "MASS_RATIO": s["mass_ratio"], "L_RM": s["length_rm"], "D_RM": s["depth_rm"],
        "SEED": seed_prime(s["seed"]), "RHO": m["density"], "G": m["shear_modulus"], "NU": m["poisson_ratio"],
        "FRICTION_DEP_DEG": d["friction_deg"], "E_DEP": d["restitution"], "FILL": d["fill"],
        "KE_STOP": d["ke_stop"], "T_MIN": d["t_min"], "T_MAX": d["t_max"],
    }


def impact_vars(scene: dict[str, Any]) -> dict[str, Any]:
    """Variables of ``decks/impact.lig`` for this scene (outputs follow the analyses)."""
    s, m, i = scene["sample"], scene["sample"]["material"], scene["impact"]
    e, n = scene["effects"], scene["numerics"]
    return {
        "RM": s["rm"], "L_RM": s["length_rm"], "D_RM": s["depth_rm"],
        "RHO": m["density"], "G": m["shear_modulus"], "NU": m["poisson_ratio"],
        "RP_RM": i["projectile_radius_rm"], "V": i["speed"], "ANGLE": i["angle_deg"], "SPIN": i["spin"],
        "X_OFFSET_RM": i["x_offset_rm"],
        "GRAVITY": _flag(e["gravity"]), "FRICTION": _flag(e["friction"]), "FRICTION_DEG": e["friction_deg"],
        "DAMPING": _flag(e["damping"]), "E_IMPACT": e["restitution"],
        "WALL_BOTTOM": _flag(e["walls"]["bottom"]), "WALL_SIDES": _flag(e["walls"]["sides"]),
        "ROLLING": _flag(e["rolling"]), "ROLLING_MU": e["rolling_coefficient"],
        "DT_FRAC": n["dt_fraction"], "DT_HERTZ_FRAC": n["dt_hertz_fraction"], "DUMP_EVERY": n["dump_every"],
        "T_END": n["t_end"], "CKPT_DT": n["checkpoint_dt"],
        "KE_END": n["ke_end"], "END_ON_REBOUND": _flag(n["end_on_rebound"]),
        **output_switches(scene["analyses"], live=is_live(scene)),
    }


def is_live(scene: dict[str, Any]) -> bool:
    """Whether the scene's impact runs live (``postproc live``): mode live and an analysis that
    reads particles or contacts (the projectile analysis alone reads projectile.txt, which the
    files mode writes at no cost)."""
    return scene["numerics"]["mode"] == "live" and any(
        analysis_needs(a) for a in scene["analyses"] if a in REGISTRY)


def output_switches(analyses: list[str], live: bool = False) -> dict[str, int]:
    """Deck output switches: a dump is written only if something reads it: a requested
    analysis (files mode) or product (vtk)."""
    readers = [a for a in analyses if not live or a in PRODUCTS]
    needs = set().union(*(analysis_needs(a) for a in readers))
    return {"DUMP_PARTICLES": _flag("particles" in needs), "DUMP_CONTACTS": _flag("contacts" in needs)}


def table_analyses(scene: dict[str, Any]) -> list[str]:
    """The analyses ``postproc analyse`` runs for this scene."""
    return [a for a in scene["analyses"] if a in REGISTRY]


def wants_figures(scene: dict[str, Any]) -> bool:
    """Crown figures need the sample tables, i.e. a dump-based table analysis."""
    return any(a in REGISTRY and "crowns" in REGISTRY[a].columns for a in scene["analyses"])


def deposit_key(scene: dict[str, Any]) -> str:
    """Short hash of everything the deposition depends on: equal keys share a deposit."""
    text = json.dumps(deposit_vars(scene), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:10]

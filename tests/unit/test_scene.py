"""postproc/scene.py: bad input is refused before LIGGGHTS starts, with one line naming file, key,
value and what is allowed; analyses decide which outputs the deck writes. (Snakemake refusing a
bad scene: integration/test_workflow.py.)"""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import REPO
from postproc.scene import DT_FRACTION_MAX, SceneError, expand_runs, impact_vars, load_scene

SCENE_DIR = Path(__file__).resolve().parents[2] / "workflows" / "scenes"

DEMO = load_scene(SCENE_DIR / "demo.yaml")


def _write(tmp_path: Path, scene: dict, name: str = "bad.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(scene))
    return path


def _set(scene: dict, dotted: str, value) -> dict:
    scene = copy.deepcopy(scene)
    node = scene
    *parents, last = dotted.split(".")
    for part in parents:
        node = node[part]
    if value is _DELETE:
        del node[last]
    else:
        node[last] = value
    return scene


_DELETE = object()

# (dotted key, bad value, words the message must contain)
BAD_INPUTS = [
    ("sample.rm", -0.3, "sample.rm = -0.3: must be > 0"),
    ("sample.rm", 0, "sample.rm = 0: must be > 0"),
    ("sample.mass_ratio", 0.5, "sample.mass_ratio = 0.5: must be >= 1"),
    ("sample.length_rm", 6, "sample.length_rm = 6: must be at least 4 projectile diameters (8 Rm)"),
    ("sample.depth_rm", 5, "sample.depth_rm = 5: must be at least 4 projectile diameters"),
    ("sample.seed", 0, "sample.seed = 0: must be >= 1"),
    ("sample.seed", 1.5, "sample.seed = 1.5: must be of type integer"),
    ("sample.material.poisson_ratio", 0.5, "poisson_ratio = 0.5: must be < 0.5"),
    ("sample.material.density", "heavy", "density = 'heavy': must be of type number"),
    ("numerics.dt_fraction", 0.8, f"numerics.dt_fraction = 0.8: must be <= {DT_FRACTION_MAX}"),
    ("numerics.dt_fraction", 0, "numerics.dt_fraction = 0: must be > 0"),
    ("numerics.dump_every", 0, "numerics.dump_every = 0: must be >= 1"),
    ("numerics.t_end", -1.0, "numerics.t_end = -1.0: must be > 0"),
    ("impact.speed", float("inf"), "impact.speed = inf: must be a finite number"),
    ("impact.speed", float("nan"), "impact.speed = nan: must be a finite number"),
    ("impact.speed", -20.0, "impact.speed = -20.0: must be >= 0"),
    ("impact.angle_deg", 95.0, "impact.angle_deg = 95.0: must be < 90"),
    ("impact.x_offset_rm", 25.0, "impact.x_offset_rm = 25.0: must keep the impact one projectile diameter inside"),
    ("deposition.restitution", 1.5, "deposition.restitution = 1.5: must be <= 1"),
    ("deposition.t_min", 30.0, "deposition.t_min = 30.0: must be <= deposition.t_max"),
    ("effects.restitution", 0.8, "effects.restitution = 0.8: must be 1.0 when effects.damping is false"),
    ("effects.friction_deg", 95.0, "effects.friction_deg = 95.0: must be < 90"),
    ("effects.gravity", "yes", "effects.gravity = 'yes': must be of type boolean"),
    ("effects.walls.top", True, "effects.walls.top = True: unknown key; allowed keys here: bottom, sides"),
    ("sample.colour", "grey", "sample.colour = 'grey': unknown key; allowed keys here:"),
    ("analyses", ["energies", "magic"], "analyses.1 = 'magic': must be one of"),
    ("analyses", [], "analyses = []: must list at least 1 item(s)"),
    ("analyses", ["events", "events"], "must not list an item twice"),
    ("numerics.t_end", _DELETE, "numerics: 't_end' is a required property"),
]


@pytest.mark.parametrize("key,value,message", BAD_INPUTS, ids=[f"{k}={v!r}" for k, v, _ in BAD_INPUTS])
def test_bad_input_is_refused_with_one_line(tmp_path: Path, key: str, value, message: str) -> None:
    path = _write(tmp_path, _set(DEMO, key, value))
    with pytest.raises(SceneError) as err:
        load_scene(path)
    text = str(err.value)
    assert text.startswith(f"{path}: "), text
    assert message in text, text
    assert "\n" not in text


def test_relations_between_effects_and_analyses_are_checked(tmp_path: Path) -> None:
    rolling = _set(_set(DEMO, "effects.rolling", True), "effects.rolling_coefficient", 0.05)
    with pytest.raises(SceneError, match="'energies' needs effects.rolling false"):
        load_scene(_write(tmp_path, rolling))
    no_networks = _set(DEMO, "analyses", ["events", "projectile"])
    with pytest.raises(SceneError, match="'events' needs 'networks'"):
        load_scene(_write(tmp_path, no_networks))
    rebound = _set(_set(DEMO, "numerics.end_on_rebound", True), "analyses", ["energies"])
    with pytest.raises(SceneError, match="end_on_rebound = True: needs the 'projectile' analysis"):
        load_scene(_write(tmp_path, rebound))


def test_yaml_exponent_without_sign_is_a_number(tmp_path: Path) -> None:
    base = (SCENE_DIR / "_base.yaml").read_text()
    assert "4.0e10" in base
    (tmp_path / "_base.yaml").write_text(base.replace("4.0e10", "4e10"))
    path = tmp_path / "g.yaml"
    path.write_text("sample: {material: {poisson_ratio: 2.5e-1}}\n")
    scene = load_scene(path)
    assert scene["sample"]["material"]["shear_modulus"] == 4e10
    assert scene["sample"]["material"]["poisson_ratio"] == 0.25


def test_bad_sweep_key_names_the_config() -> None:
    cfg = {"scenes": ["demo"], "sweeps": {"demo": {"impact.velocity": [10.0]}}}
    with pytest.raises(SceneError, match=r"^cfg.yaml: sweeps.demo: impact.velocity = 10.0: sweep key must name"):
        expand_runs(cfg, "cfg.yaml", SCENE_DIR)
    cfg = {"scenes": ["demo"], "sweeps": {"demo": {"numerics.dt_fraction": [0.1, 0.9]}}}
    with pytest.raises(SceneError, match=r"\(dt_fraction=0.9\): numerics.dt_fraction = 0.9: must be <= 0.5"):
        expand_runs(cfg, "cfg.yaml", SCENE_DIR)


def test_the_command_line_reports_one_line_without_traceback(tmp_path: Path) -> None:
    path = _write(tmp_path, _set(DEMO, "sample.mass_ratio", 0.2))
    proc = subprocess.run([sys.executable, "-m", "postproc", "validate", str(path)], cwd=REPO,
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"postproc validate: error: {path}: sample.mass_ratio = 0.2: must be >= 1 "
        "([-] mass of the largest over the smallest particle)"]


@pytest.mark.parametrize("analyses,particles,contacts", [
    (["projectile"], 0, 0),
    (["energies", "projectile"], 1, 1),
    (["coordination"], 1, 1),
])
def test_outputs_follow_the_analyses(analyses: list[str], particles: int, contacts: int) -> None:
    scene = _set(_set(DEMO, "analyses", analyses), "numerics.mode", "files")
    variables = impact_vars(scene)
    assert (variables["DUMP_PARTICLES"], variables["DUMP_CONTACTS"]) == (particles, contacts)


def test_scene_analyses_are_the_post_processors() -> None:
    from postproc.analysis.base import PRODUCTS, REGISTRY
    from postproc.cli import build_parser
    from postproc.scene import analysis_names

    # one registry: the scene's names, the command line's default list
    assert analysis_names() == [*REGISTRY, *PRODUCTS]
    args = build_parser().parse_args(["analyse", "run", "--out", "t"])
    assert args.analyses.split(",") == list(REGISTRY)

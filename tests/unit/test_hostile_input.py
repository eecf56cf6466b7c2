"""Issue 14: hostile but fair input is refused with one line; faults in the files are named.

Every input is written under tmp_path; nothing goes into the source tree."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
import yaml

from postproc.cli import main
from postproc.io.dump import DumpError
from postproc.io.runinfo import RunInfoError, write_run_json
from postproc.run import read_projectile_log
from postproc.scene import (
    SceneError,
    _is_prime,
    check_semantics,
    estimate_run,
    expand_runs,
    load_scene,
    read_yaml,
    seed_prime,
    validate_against_schema,
)

SCENE_DIR = Path(__file__).resolve().parents[2] / "workflows" / "scenes"
DEMO = load_scene(SCENE_DIR / "demo.yaml")


def _set(scene: dict, dotted: str, value) -> dict:
    out = copy.deepcopy(scene)
    node = out
    *parents, last = dotted.split(".")
    for part in parents:
        node = node[part]
    node[last] = value
    return out


# ---------------------------------------------------------------- 1. scene names
@pytest.mark.parametrize("scenes", ["zz$(touch INJECTED)", "../../etc", "a b", "demo;rm -rf x",
                                    ["demo", "../x"], "-demo"])
def test_scene_names_outside_the_pattern_are_refused(scenes) -> None:
    with pytest.raises(SceneError, match="not a scene name: use letters, digits, _ and -"):
        expand_runs({"scenes": scenes}, "cfg", SCENE_DIR)


@pytest.mark.parametrize("scenes", [",", " , ", []])
def test_a_scene_list_naming_nothing_is_an_error(scenes) -> None:
    with pytest.raises(SceneError, match="names no scene|must list at least 1"):
        expand_runs({"scenes": scenes}, "cfg", SCENE_DIR)


def test_the_config_schema_refuses_a_bad_name_too() -> None:
    with pytest.raises(SceneError, match="scenes"):
        validate_against_schema({"scenes": ["ok", "a/b"]}, "config", "cfg")


# ---------------------------------------------------------------- 2. whole-file errors, seeds
@pytest.mark.parametrize("content, message", [
    (bytes(range(256)) * 4, "not UTF-8 text"),
    (b"a: &a [x, x]\nb: &b [*a, *a]\nc: [*b, *b]\n", "aliases (*name) are not allowed"),
    (b"impact:\n  speed: 10\n  speed: 20\n", "key 'speed' is given twice"),
    (b"x" * (1 << 20 + 1), "larger than a scene can be"),
])
def test_a_broken_scene_file_is_one_line_naming_it(tmp_path: Path, content: bytes, message: str) -> None:
    path = tmp_path / "zz_broken.yaml"
    path.write_bytes(content)
    with pytest.raises(SceneError) as err:
        read_yaml(path)
    text = str(err.value)
    assert message in text and "zz_broken.yaml" in text and "\n" not in text


def test_validate_reports_a_broken_file_in_one_line(tmp_path: Path, capsys) -> None:
    (tmp_path / "zz_broken.yaml").write_bytes(b"\xff\xfe\x00garbage")
    assert main(["validate", "--scenes-dir", str(tmp_path), "zz_broken"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "not UTF-8" in err and "zz_broken.yaml" in err


def test_validate_with_nothing_to_validate_says_so(tmp_path: Path, capsys) -> None:
    assert main(["validate", "--scenes-dir", str(tmp_path)]) == 2
    assert "no scene files to validate" in capsys.readouterr().err


def test_seed_primes_keep_their_mapping_and_need_no_trial_division() -> None:
    assert [seed_prime(k) for k in (1, 2, 3)] == [15485863, 15485867, 15485917]
    slow = lambda n: n > 1 and all(n % d for d in range(2, math.isqrt(n) + 1))  # noqa: E731
    assert all(_is_prime(n) == slow(n) for n in range(20000))
    assert all(_is_prime(n) == slow(n) for n in range(15485800, 15486200))
    assert _is_prime(2 ** 61 - 1) and not _is_prime((2 ** 31 - 1) * (2 ** 61 - 1))


def test_a_huge_seed_is_refused_by_the_schema_not_a_hang(tmp_path: Path) -> None:
    path = tmp_path / "zz_seed.yaml"
    path.write_text(yaml.safe_dump(_set(DEMO, "sample.seed", 2000000)))
    with pytest.raises(SceneError, match=r"sample.seed = 2000000: must be <= 100000"):
        load_scene(path)
    with pytest.raises(ValueError, match="above the largest supported"):
        seed_prime(2000000)


# ---------------------------------------------------------------- 6. meaningless scenes
@pytest.mark.parametrize("changes, message", [
    ({"numerics.t_end": 1e-5, "numerics.checkpoint_dt": 1e-5},
     "numerics.t_end = 1e-05: must be longer than the projectile's flight"),
    ({"impact.speed": 0.0, "effects.gravity": False},
     "impact.speed = 0.0: must be > 0 when effects.gravity is false"),
    ({"sample.depth_rm": 20, "crowns.width_rm": 25.0},
     r"sample.depth_rm = 20: must be at least one crown \(crowns.width_rm = 25 Rm\)"),
    ({"numerics.t_end": 1.0e6, "numerics.checkpoint_dt": 1.0},
     r"numerics.t_end = 1000000.0: needs about 5.96e\+10 steps .*raise numerics.max_steps"),
    ({"numerics.t_end": 2000.0, "numerics.checkpoint_dt": 1.0, "numerics.max_steps": 10 ** 9,
      "numerics.mode": "files"},
     r"numerics.dump_every = 100: gives about .* GB of dumps .*numerics.max_dump_gb = 50"),
])
def test_valid_but_meaningless_scenes_are_refused(changes: dict, message: str) -> None:
    scene = DEMO
    for key, value in changes.items():
        scene = _set(scene, key, value)
    with pytest.raises(SceneError, match=message):
        check_semantics(scene, "s.yaml")


def test_speed_zero_with_gravity_falls_onto_the_bed() -> None:
    check_semantics(_set(DEMO, "impact.speed", 0.0), "s.yaml")  # no error


def test_the_step_estimate_follows_the_decks_time_step_rule() -> None:
    # the demo's dt recorded by LIGGGHTS (params.txt): 1.67500e-05 s; 0.5 s -> 29851 steps
    est = estimate_run(DEMO)
    assert est["dt"] == pytest.approx(1.675e-05, rel=2e-3)
    assert est["steps"] == pytest.approx(29851, rel=2e-3)


def test_a_budget_key_raises_the_budget() -> None:
    scene = _set(_set(DEMO, "numerics.t_end", 2000.0), "numerics.checkpoint_dt", 1.0)
    with pytest.raises(SceneError, match="max_steps"):
        check_semantics(scene, "s.yaml")
    check_semantics(_set(_set(scene, "numerics.max_steps", 10 ** 9), "numerics.max_dump_gb", 1e4),
                    "s.yaml")


# ---------------------------------------------------------------- 3, 4, 7. files of a run
PARTICLE_HEADER = "id type radius mass x y vx vy omegaz v_fwall_x v_fwall_y"


def _frame(step: int, n: int = 2, rows: int | None = None) -> str:
    lines = [f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\n",
             "ITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n-1 1\n", f"ITEM: ATOMS {PARTICLE_HEADER}\n"]
    lines += [f"{i + 1} 1 0.1 1 0.{i + 2} 0.5 0 0 0 0 0\n" for i in range(n if rows is None else rows)]
    return "".join(lines)


def _run_folder(tmp_path: Path, steps: list[int], last_step: int = 40) -> Path:
    run = tmp_path / "run"
    run.mkdir()
    (run / "params.txt").write_text(
        "PARAM PHASE impact [-]\nPARAM DUMP_EVERY 20 [steps]\nPARAM DUMP_PARTICLES 1 [0/1]\n"
        f"PARAM DUMP_CONTACTS 0 [0/1]\nPARAM n_steps {last_step} [-]\nPARAM last_step {last_step} [-]\n"
        "PARAM dt 1e-5 [s]\n")
    (run / "log.liggghts").write_text("IMPACT done at step 40: t_end\n")
    (run / "liggghts.log").write_text("LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled)\n")
    (run / "particles.dump").write_text("".join(_frame(s) for s in steps))
    return run


def test_provenance_accepts_a_complete_run(tmp_path: Path) -> None:
    run = _run_folder(tmp_path, [0, 20, 40])
    write_run_json(run)
    assert (run / "run.json").is_file()


@pytest.mark.parametrize("steps, cut, message", [
    ([0, 20], None, r"particles.dump: 2 of 3 frames \(first missing step 40\)"),
    ([0, 20, 40], 30, "truncated dump"),
])
def test_provenance_refuses_a_dump_missing_frames(tmp_path: Path, steps, cut, message) -> None:
    run = _run_folder(tmp_path, steps)
    if cut:
        text = (run / "particles.dump").read_bytes()
        (run / "particles.dump").write_bytes(text[:-cut])
    with pytest.raises(RunInfoError, match=message):
        write_run_json(run)
    assert not (run / "run.json").exists()


def test_provenance_refuses_a_cut_projectile_log(tmp_path: Path) -> None:
    run = _run_folder(tmp_path, [0, 20, 40])
    title = "# step x y vx vy omega fx fy ke_trans ke_rot n_atoms\n"
    (run / "projectile.txt").write_text(title + "20 1 2 3 4 5 6 7 8 9 3\n40 1 2 3")
    with pytest.raises(RunInfoError, match=r"projectile.txt: line 3 is cut"):
        write_run_json(run)


def test_a_nan_in_the_projectile_log_is_refused_with_its_line(tmp_path: Path) -> None:
    path = tmp_path / "projectile.txt"
    path.write_text("# step x y vx vy omega fx fy ke_trans ke_rot n_atoms\n"
                    "20 1 2 3 4 5 6 7 8 9 3\n40 1 2 3 4 5 6 7 nan 9 3\n")
    with pytest.raises(DumpError, match=r"projectile.txt: line 3: ke_trans is not a finite number"):
        read_projectile_log(path)


def test_an_os_error_is_one_line_naming_the_path(tmp_path: Path, capsys) -> None:
    run = _run_folder(tmp_path, [0, 20, 40])
    (run / "params.txt").unlink()
    (run / "params.txt").mkdir()  # reading it fails with IsADirectoryError (an OSError)
    assert main(["provenance", str(run)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(run / "params.txt") in err and "Traceback" not in err


def test_runs_that_would_fill_the_disk_are_refused_before_they_start(tmp_path, monkeypatch):
    import shutil
    from collections import namedtuple

    from postproc.scene import check_free_space, estimate_run, load_scene

    demo = load_scene(Path(__file__).resolve().parents[2] / "workflows" / "scenes" / "demo.yaml")
    need = estimate_run(demo)["dump_bytes"]
    assert need > 0  # the demo writes dumps for VTK
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage(10 * need, 9 * need, need / 2))
    with pytest.raises(SceneError, match=r"^free space: the runs to do need about .* GB of dumps, .* GB free"):
        check_free_space([demo], tmp_path / "results", "free space")
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage(10 * need, 0, 3 * need))
    assert check_free_space([demo, demo], tmp_path / "results", "free space") == 2 * need

"""Scenes as a base plus overlays, and the strict scene YAML loader."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from postproc.scene import SceneError, list_scenes, load_scene

SCENES = Path(__file__).resolve().parents[2] / "workflows" / "scenes"


@pytest.fixture
def scenes(tmp_path: Path) -> Path:
    shutil.copy(SCENES / "_base.yaml", tmp_path / "_base.yaml")
    return tmp_path


def test_a_three_key_scene_is_the_base_with_those_keys(scenes):
    (scenes / "small.yaml").write_text("sample: {length_rm: 30, depth_rm: 15}\nnumerics: {t_end: 0.2}\n")
    base, small = load_scene(scenes / "_base.yaml"), load_scene(scenes / "small.yaml")
    assert (small["sample"]["length_rm"], small["sample"]["depth_rm"], small["numerics"]["t_end"]) == (30, 15, 0.2)
    # everything else, nested keys of the same sections included, is the base's
    small["sample"].update(length_rm=base["sample"]["length_rm"], depth_rm=base["sample"]["depth_rm"])
    small["numerics"]["t_end"] = base["numerics"]["t_end"]
    assert small == base
    assert list_scenes(scenes) == ["small"]  # bases (_*) are not scenes


def test_overlay_of_an_overlay_and_lists_replace(scenes):
    (scenes / "a.yaml").write_text("impact: {speed: 10.0}\nanalyses: [projectile]\n")
    (scenes / "b.yaml").write_text("base: a\nimpact: {angle_deg: 30.0}\n")
    b = load_scene(scenes / "b.yaml")
    assert (b["impact"]["speed"], b["impact"]["angle_deg"], b["analyses"]) == (10.0, 30.0, ["projectile"])


@pytest.mark.parametrize("text, message", [
    ("impact: {speed: 10.0}\nimpact: {speed: 30.0}\n", "key 'impact' is given twice"),
    ("impact:\n  speed: 10.0\n  speed: 30.0\n", "key 'speed' is given twice"),
    ("x: &a [1]\ny: *a\n", "aliases (*name) are not allowed"),
    ("base: loop\n", "the scenes' bases form a loop"),
    ("base: nosuch\n", "no such scene file"),
    ("base: ../etc\n", "must name a scene file of the same folder"),
    ("- 1\n- 2\n", "a scene is a mapping of keys"),
    ("impact: {sped: 3}\n", "impact.sped = 3: unknown key"),
])
def test_bad_scene_files_give_one_line_naming_the_file(scenes, text, message):
    (scenes / "loop.yaml").write_text(text)
    with pytest.raises(SceneError) as info:
        load_scene(scenes / "loop.yaml")
    assert message in str(info.value)
    assert "loop.yaml" in str(info.value) and "\n" not in str(info.value)


def test_bytes_that_are_not_text_are_one_line(scenes):
    (scenes / "junk.yaml").write_bytes(bytes(range(128, 256)) * 4)
    with pytest.raises(SceneError, match=r"junk.yaml: not UTF-8 text \(byte 0\)"):
        load_scene(scenes / "junk.yaml")

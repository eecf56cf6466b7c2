"""Snakemake, in a temporary copy of the workflow (conftest ``workflow_copy``): both scenes plan
without running, the workflow lints, bad input stops early, scenes share deposits."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from conftest import snakemake
from postproc.scene import deposit_key, load_scene

SCENE_DIR = Path(__file__).resolve().parents[2] / "workflows" / "scenes"

pytestmark = pytest.mark.slow


def _job_counts(out: str) -> dict[str, int]:
    table = out[out.index("Job stats"):]
    return {line.split()[0]: int(line.split()[1]) for line in table.splitlines()[3:14]
            if len(line.split()) == 2 and line.split()[1].isdigit()}


@pytest.mark.parametrize("scene, impact_rules", [
    ("demo", {"live": 1}),                            # the default: live, every step analysed
    ("paper", {"live": 1}),
    ("projectile", {"impact": 1, "analyse": 1}),      # projectile.txt only: the files mode
])
def test_dry_run_plans_every_step(scene: str, impact_rules: dict, workflow_copy: Path) -> None:
    proc = snakemake(workflow_copy, "-n", "--cores", "2", "--config", f"scenes={scene}", "--forceall")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    counts = _job_counts(out)
    assert counts["deposit"] == 1
    for rule in ("live", "impact", "analyse"):
        assert counts.get(rule, 0) == impact_rules.get(rule, 0), (rule, counts)
    assert counts.get("figures", 0) == (scene != "projectile")
    assert f"results/{scene}/impact/run.json" in out


def test_sweep_shares_one_deposition(workflow_copy: Path) -> None:
    proc = snakemake(workflow_copy, "-n", "--cores", "2", "--forceall", "--configfile",
                     "workflows/config/sweep-speed.yaml")
    assert proc.returncode == 0, proc.stderr[-3000:]
    counts = _job_counts(proc.stdout + proc.stderr)
    assert counts["deposit"] == 1 and counts["live"] == 3


def test_lint_is_clean(workflow_copy: Path) -> None:
    # every rule has a log and an environment file (workflows/envs/), no hard-coded paths
    proc = snakemake(workflow_copy, "--lint")
    lints = [line.strip() for line in (proc.stdout + proc.stderr).splitlines() if line.strip().startswith("* ")]
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert lints == []


def test_unknown_scene_is_refused_before_anything_runs(workflow_copy: Path) -> None:
    proc = snakemake(workflow_copy, "-n", "--cores", "1", "--config", "scenes=nosuchscene")
    assert proc.returncode != 0
    from postproc.scene import list_scenes

    known = ", ".join(list_scenes(workflow_copy / "workflows" / "scenes"))
    assert f"workflows/scenes/nosuchscene.yaml: no such scene file; known scenes: {known}" in proc.stderr
    assert known.startswith("demo, ") and ", paper, " in known
    assert "Traceback" not in proc.stderr


def test_snakemake_refuses_a_bad_scene_before_any_rule(workflow_copy: Path) -> None:
    scene = load_scene(SCENE_DIR / "demo.yaml")
    scene["impact"]["angle_deg"] = -120.0
    (workflow_copy / "workflows" / "scenes" / "zz_test_bad.yaml").write_text(yaml.safe_dump(scene))
    proc = snakemake(workflow_copy, "-n", "--cores", "1", "--config", "scenes=zz_test_bad")
    assert proc.returncode != 0
    assert ("Error in the workflow input: workflows/scenes/zz_test_bad.yaml: impact.angle_deg = -120.0: "
            "must be > -90") in proc.stderr
    assert "Traceback" not in proc.stderr


def test_projectile_scene_shares_the_demo_deposit(workflow_copy: Path) -> None:
    proc = snakemake(workflow_copy, "-n", "--cores", "1", "--forceall", "--config", "scenes=projectile")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout + proc.stderr
    demo_key = deposit_key(load_scene(SCENE_DIR / "demo.yaml"))
    assert f"results/_deposits/{demo_key}/deposit.restart" in out and "results/projectile/deposit" not in out
    assert "rule figures" not in out

"""Snakemake: both scenes plan without running, the workflow lints, bad input stops early."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

SNAKEMAKE = [sys.executable, "-m", "snakemake"]


def _snakemake(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*SNAKEMAKE, *args], cwd=REPO, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("scene", ["demo", "paper"])
def test_dry_run_plans_every_step(scene: str, tmp_path: Path) -> None:
    proc = _snakemake("-n", "--cores", "2", "--config", f"scenes={scene}", "--forceall")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    for rule in ("deposit", "impact", "analyse", "figures"):
        assert f"rule {rule}:" in out or f"{rule}  " in out or f"\n{rule}" in out, rule
    assert f"results/{scene}/impact/run.json" in out


def test_sweep_shares_one_deposition() -> None:
    proc = _snakemake("-n", "--cores", "2", "--forceall", "--configfile", "workflows/config/sweep-speed.yaml")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    table = out[out.index("Job stats"):]
    counts = {line.split()[0]: int(line.split()[1]) for line in table.splitlines()[3:10] if len(line.split()) == 2}
    assert counts["deposit"] == 1 and counts["impact"] == 3


def test_lint_finds_nothing_but_the_missing_conda_environments() -> None:
    # The software environment is the project's own: Debian's LIGGGHTS and the pinned .venv,
    # installed by scripts/setup.sh; no conda or container exists on the target machines, so
    # that one lint is expected. Every other lint (hard-coded paths, env vars, ...) fails here.
    proc = _snakemake("--lint")
    lints = [line.strip() for line in (proc.stdout + proc.stderr).splitlines() if line.strip().startswith("* ")]
    assert lints, "snakemake --lint printed no lint at all: has its output format changed?"
    others = [line for line in lints if "Specify a conda environment or container" not in line]
    assert others == []


def test_unknown_scene_is_refused_before_anything_runs() -> None:
    proc = _snakemake("-n", "--cores", "1", "--config", "scenes=nosuchscene")
    assert proc.returncode != 0
    assert "workflows/scenes/nosuchscene.yaml: no such scene file; known scenes: demo, paper" in proc.stderr
    assert "Traceback" not in proc.stderr

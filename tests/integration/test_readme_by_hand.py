"""The README's "By hand" block, extracted from README.md itself and run exactly as printed on a
fresh clone of the repository (the committed HEAD), with the project's .venv on PATH; and the
impact deck's clear error when the sample asked for is larger than the deposit."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pytest

from conftest import REPO, run_deck

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]


def by_hand_block(readme: str) -> str:
    """The ```sh block of the README's ``## By hand`` section."""
    section = readme.split("\n## By hand\n", 1)[1].split("\n## ", 1)[0]
    match = re.search(r"```sh\n(.*?)```", section, re.DOTALL)
    assert match, "README.md: no ```sh block in ## By hand"
    return match.group(1)


def fresh_clone(dest: Path) -> Path:
    if shutil.which("git") is None:
        pytest.skip("git not installed")
    subprocess.run(["git", "clone", "-q", str(REPO), str(dest)], check=True, timeout=120)
    return dest


def test_by_hand_block_runs_on_a_fresh_clone(tmp_path: Path) -> None:
    block = by_hand_block((REPO / "README.md").read_text())
    clone = fresh_clone(tmp_path / "clone")
    env = {**os.environ, "PATH": f"{REPO / '.venv' / 'bin'}:{os.environ['PATH']}", "MPLBACKEND": "Agg"}
    script = "set -e\n" + block
    proc = subprocess.run(["bash", "-c", script], cwd=clone, env=env, capture_output=True, text=True,
                          errors="replace", timeout=900)
    assert proc.returncode == 0, f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    # nothing outside results/ (no folder named -p, no log.liggghts in the root)
    status = subprocess.run(["git", "status", "--porcelain", "--ignored"], cwd=clone,
                            capture_output=True, text=True, check=True).stdout
    stray = [line for line in status.splitlines() if not line[3:].startswith("results/")]
    assert not stray, stray
    assert not (clone / "-p").exists() and not (clone / "log.liggghts").exists()
    paths = re.findall(r"results/manual/\S+", block)
    assert paths, block
    v30 = clone / "results/manual/v30"
    for name in ("run.json", "log.liggghts", "tables/summary.json", "tables/crowns.parquet",
                 "figures/fig2a.png", "vtk/particles.pvd", "vtk/contacts.pvd"):
        assert (v30 / name).is_file(), name
    assert (clone / "results/manual/dep40/log.liggghts").is_file()
    # run.json: paths relative to the run folder (the results can be moved)
    info = json.loads((v30 / "run.json").read_text())
    assert info["params"]["OUT"] == "." and info["params"]["DEPOSIT"] == "../dep40/deposit.restart"
    assert (clone / "results/manual/runs.csv").is_file()
    assert (clone / "results/manual/runs.units.json").is_file()
    crowns = pd.read_parquet(v30 / "tables/crowns.parquet")
    assert crowns.attrs["units"]["time"] == "s"


def test_impact_larger_than_its_deposit_stops_with_a_sentence(small_deposit: Path,
                                                              tmp_path: Path) -> None:
    """Without the deposit's L_RM/D_RM the impact deck's defaults (100 x 50 Rm) do not fit in
    the 40 x 20 Rm deposit: a clear ERROR line, not LIGGGHTS's `Lost atoms`."""
    proc = run_deck("decks/impact.lig", tmp_path / "long", check=False,
                    DEPOSIT=small_deposit / "deposit.restart", T_END=0.01)
    assert proc.returncode != 0
    assert "Lost atoms" not in proc.stdout
    pattern = r"ERROR: sample length L_RM = 100 Rm .* is larger than the deposit .*40 Rm"
    assert re.search(pattern, proc.stdout), \
        proc.stdout[-1500:]
    proc = run_deck("decks/impact.lig", tmp_path / "deep", check=False,
                    DEPOSIT=small_deposit / "deposit.restart", T_END=0.01, L_RM=40, D_RM=60)
    assert proc.returncode != 0
    assert re.search(r"ERROR: sample depth D_RM = 60 Rm .* is larger than the deposit", proc.stdout), \
        proc.stdout[-1500:]


def test_thermo_shows_time_and_wall_time_left(small_deposit: Path, tmp_path: Path) -> None:
    proc = run_deck("decks/impact.lig", tmp_path / "run", DEPOSIT=small_deposit / "deposit.restart",
                    T_END=0.02, CHECKPOINT=0, DUMP_PARTICLES=0, DUMP_CONTACTS=0, L_RM=40, D_RM=20)
    header = next(line for line in proc.stdout.splitlines() if "ke_trans" in line).split()
    for word in ("Step", "Time", "Elapsed", "CPU", "CPULeft", "t_left"):
        assert word in header, header

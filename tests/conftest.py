"""Shared fixtures: the repository root, a LIGGGHTS runner, one small real deposit and impact.

The deposit and impact are real LIGGGHTS runs of the project's decks, made once per test
session (about 15 s in all) and shared by the deck, contract and workflow tests.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]

#: Small sample for the tests: 40 Rm x 20 Rm gives about 250 deposited particles.
SMALL_SAMPLE = {"L_RM": 40, "D_RM": 20}


def run_deck(deck: str, out: Path, check: bool = True, **variables: object) -> subprocess.CompletedProcess:
    """Run ``liggghts -in deck`` from the repository root with ``-var`` overrides."""
    if shutil.which("liggghts") is None:
        pytest.fail("liggghts is not installed; run `make test`, which installs it")
    args = ["stdbuf", "-o0", "-e0", "liggghts", "-echo", "none", "-in", deck, "-var", "OUT", str(out)]
    for name, value in variables.items():
        args += ["-var", name, str(value)]
    # LIGGGHTS prints stray bytes after some errors: decode leniently
    proc = subprocess.run(args, cwd=REPO, capture_output=True, text=True, errors="replace", timeout=600)
    if check and proc.returncode != 0:
        tail = "\n".join(proc.stdout.splitlines()[-15:])
        raise AssertionError(f"{deck} failed (exit {proc.returncode}):\n{tail}\n{proc.stderr[-2000:]}")
    return proc


def last_frame(path: Path) -> tuple[list[str], np.ndarray]:
    """Columns and values of the last frame of a small text dump (test helper, not the reader)."""
    text = path.read_text().split("ITEM: TIMESTEP")[-1].splitlines()
    start = next(i for i, line in enumerate(text) if line.startswith(("ITEM: ATOMS", "ITEM: ENTRIES")))
    columns = text[start].split()[2:]
    rows = [line.split() for line in text[start + 1:] if line.strip()]
    return columns, np.array(rows, dtype=float).reshape(len(rows), len(columns))


def first_frame(path: Path) -> tuple[list[str], np.ndarray]:
    """Columns and values of the first frame of a small text dump (test helper)."""
    text = path.read_text().split("ITEM: TIMESTEP")[1].splitlines()
    start = next(i for i, line in enumerate(text) if line.startswith(("ITEM: ATOMS", "ITEM: ENTRIES")))
    columns = text[start].split()[2:]
    rows = [line.split() for line in text[start + 1:] if line.strip()]
    return columns, np.array(rows, dtype=float).reshape(len(rows), len(columns))


@pytest.fixture(scope="session")
def small_deposit(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real deposition of about 250 particles (decks/deposit.lig)."""
    out = tmp_path_factory.mktemp("deposit")
    run_deck("decks/deposit.lig", out, **SMALL_SAMPLE)
    return out


@pytest.fixture(scope="session")
def small_impact(small_deposit: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real 0.05 s impact on :func:`small_deposit`, output every 50 steps."""
    out = tmp_path_factory.mktemp("impact")
    run_deck("decks/impact.lig", out, DEPOSIT=small_deposit / "deposit.restart",
             T_END=0.05, DUMP_EVERY=50, **SMALL_SAMPLE)
    return out

"""Shared fixtures of the whole suite: the repository root, the one LIGGGHTS runner, one small
real deposit and the two small impacts made from it, and temporary copies of the workflow.

Layout: ``unit/`` tests one package module on hand-made data (no LIGGGHTS), ``integration/``
runs real decks or the Snakemake workflow, ``validation/`` holds the physics-validation runs
(hard cases H1-H8). Markers: ``liggghts`` (runs the real binary; implies ``slow``) and ``slow``;
``pytest -m "not slow"`` is the fast tier (``make test-fast``).

Nothing is written into the source tree: every run goes to ``tmp_path``/``tmp_path_factory``,
and Snakemake runs in a temporary copy of the workflow (:func:`workflow_copy`).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from postproc.liggghts import liggghts_argv, missing_tools

REPO = Path(__file__).resolve().parents[1]

#: Small sample for the tests: 40 Rm x 20 Rm gives about 250 deposited particles (the demo
#: scene's sample: same size and seed).
SMALL_SAMPLE = {"L_RM": 40, "D_RM": 20}
#: The smaller sample trimmed from it by :func:`impacts_12x8`.
SAMPLE_12X8 = {"L_RM": 12, "D_RM": 8}


def run_deck(deck: str | Path, out: Path, check: bool = True, ranks: int = 1, timeout: float = 600,
             **variables: Any) -> subprocess.CompletedProcess:
    """Run a deck with :func:`postproc.liggghts.liggghts_argv` from the repository root.

    ``deck`` is relative to the root (or absolute); ``-var OUT out`` comes first, then
    ``variables`` in order. Output is captured as text (LIGGGHTS prints stray bytes after some
    errors: decoded leniently). With ``check``, a non-zero exit raises with the output's tail.
    """
    missing = missing_tools(ranks)
    if missing:
        pytest.fail(f"{', '.join(missing)} not installed; run `make test`, which installs LIGGGHTS")
    argv = liggghts_argv(deck, variables, out=out, ranks=ranks)
    proc = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, errors="replace",
                          timeout=timeout)
    if check and proc.returncode != 0:
        tail = "\n".join(proc.stdout.splitlines()[-15:])
        raise AssertionError(f"{deck} failed (exit {proc.returncode}):\n{tail}\n{proc.stderr[-2000:]}")
    return proc


def _frame(path: Path, which: int) -> tuple[list[str], np.ndarray]:
    text = path.read_text().split("ITEM: TIMESTEP")[which].splitlines()
    start = next(i for i, line in enumerate(text) if line.startswith(("ITEM: ATOMS", "ITEM: ENTRIES")))
    columns = text[start].split()[2:]
    rows = [line.split() for line in text[start + 1:] if line.strip()]
    return columns, np.array(rows, dtype=float).reshape(len(rows), len(columns))


def last_frame(path: Path) -> tuple[list[str], np.ndarray]:
    """Columns and values of the last frame of a small text dump (test helper, not the reader)."""
    return _frame(path, -1)


def first_frame(path: Path) -> tuple[list[str], np.ndarray]:
    """Columns and values of the first frame of a small text dump (test helper)."""
    return _frame(path, 1)


def provenance(run_dir: Path, *args: str) -> None:
    """``postproc provenance run_dir ARGS`` (writes run.json), as the workflow does after a run."""
    subprocess.run([sys.executable, "-m", "postproc", "provenance", str(run_dir), *args], cwd=REPO,
                   check=True, capture_output=True, timeout=60)


# ------------------------------------------------------------------ real runs (session)
@pytest.fixture(scope="session")
def small_deposit(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The one shared real deposition: about 250 particles, 40 x 20 Rm (decks/deposit.lig).

    Every test that only needs "a small deposit" uses this one; the few that need their own
    (a determinism check, the 3D variant, the hard cases' samples) say why.
    """
    out = tmp_path_factory.mktemp("deposit")
    run_deck("decks/deposit.lig", out, **SMALL_SAMPLE)
    return out


@pytest.fixture(scope="session")
def impact_40x20(small_deposit: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real 0.05 s impact on the whole :func:`small_deposit`, output every 50 steps (no run.json)."""
    out = tmp_path_factory.mktemp("impact_40x20")
    run_deck("decks/impact.lig", out, DEPOSIT=small_deposit / "deposit.restart",
             T_END=0.05, DUMP_EVERY=50, **SMALL_SAMPLE)
    return out


@pytest.fixture(scope="session")
def impacts_12x8(small_deposit: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Two 0.03 s impacts on a 12 x 8 Rm sample trimmed from :func:`small_deposit`, output every
    20 steps, each followed by ``postproc provenance``: ``{"friction": dir, "frictionless": dir}``."""
    base = tmp_path_factory.mktemp("impacts_12x8")
    runs = {}
    for name, extra in (("friction", {}), ("frictionless", {"FRICTION": 0})):
        out = base / name
        run_deck("decks/impact.lig", out, timeout=120, DEPOSIT=small_deposit / "deposit.restart",
                 **SAMPLE_12X8, T_END=0.03, DUMP_EVERY=20, **extra)
        provenance(out)
        runs[name] = out
    return runs


# ------------------------------------------------------------------ the workflow, copied
#: What a Snakemake run needs. postproc/ is copied too: the Snakefile imports postproc from its
#: own folder (common.smk: sys.path.insert(0, workflow.basedir)) and postproc/scene.py finds
#: the scenes relative to its own file (SCENE_DIR), so a scene written into the copy is seen.
WORKFLOW_PARTS = ("Snakefile", "workflows", "decks", "postproc", "scripts")


def copy_workflow(dest: Path) -> Path:
    """A private copy of the workflow at ``dest`` (Snakefile, workflows/, decks/, postproc/)."""
    dest.mkdir(parents=True, exist_ok=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.so")
    for part in WORKFLOW_PARTS:
        src = REPO / part
        if src.is_dir():
            shutil.copytree(src, dest / part, ignore=ignore)
        else:
            shutil.copy2(src, dest / part)
    return dest


@pytest.fixture
def workflow_copy(tmp_path: Path) -> Path:
    """A temporary copy of the workflow; run Snakemake with it as the working directory."""
    return copy_workflow(tmp_path / "workflow")


def snakemake(workdir: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m snakemake ARGS`` run in ``workdir`` (a :func:`copy_workflow` copy)."""
    assert (workdir / "Snakefile").is_file() and workdir.resolve() != REPO, workdir
    return subprocess.run([sys.executable, "-m", "snakemake", "--directory", str(workdir), *args],
                          cwd=workdir, capture_output=True, text=True, timeout=timeout)


# ------------------------------------------------------------------ markers
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """A test that runs LIGGGHTS is slow: ``-m "not slow"`` never starts the binary."""
    for item in items:
        if item.get_closest_marker("liggghts") and not item.get_closest_marker("slow"):
            item.add_marker(pytest.mark.slow)

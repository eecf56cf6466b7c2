"""Issue 14, item 5: a resumed run keeps the tangential contact history; item 4: a truncated
run is refused by analyse, or analysed to its common end with the truncation recorded."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, SMALL_SAMPLE
from postproc.io.checkpoint import checkpoints, last_printed_step, prepare_run_dir
from postproc.io.contract import CONTACT_COLUMNS
from postproc.io.dump import DumpReader, find_markers
from postproc.io.runinfo import RunInfoError, write_run_json
from postproc.liggghts import liggghts_argv, var_argv
from postproc.pipeline import analyse
from postproc.run import IncompleteRunError

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

ARGS = {**SMALL_SAMPLE, "T_END": 0.1, "DUMP_EVERY": 50, "CKPT_DT": 0.02}
DECKS = sorted((REPO / "decks").rglob("*.lig"))
KEY = " ".join(f"-var {k} {v}" for k, v in ARGS.items())


def _cmd(out: Path, extra: list[str]) -> list[str]:
    return liggghts_argv("decks/impact.lig", out=out) + extra + var_argv(ARGS)


def _contacts_at(path: Path, step: int) -> np.ndarray:
    reader = DumpReader(path, CONTACT_COLUMNS)
    data = reader.read(int(np.flatnonzero(reader.steps == step)[0])).data
    return data[np.lexsort((data[:, 1], data[:, 0]))]


@pytest.fixture(scope="module")
def whole_and_resumed(small_deposit: Path, tmp_path_factory) -> tuple[Path, Path, int]:
    base = tmp_path_factory.mktemp("resume_history")
    restart = small_deposit / "deposit.restart"
    whole, killed = base / "whole", base / "killed"
    subprocess.run(_cmd(whole, prepare_run_dir(whole, restart, KEY, DECKS)), cwd=REPO, check=True,
                   capture_output=True)
    write_run_json(whole)
    proc = subprocess.Popen(_cmd(killed, prepare_run_dir(killed, restart, KEY, DECKS)), cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        if [s for s in checkpoints(killed) if s < last_printed_step(killed / "projectile.txt")]:
            proc.send_signal(signal.SIGKILL)
            break
        time.sleep(0.005)
    proc.wait()
    args = prepare_run_dir(killed, restart, KEY, DECKS)
    assert args[:3] == ["-var", "RESUME", "1"], "the run ended before a checkpoint was complete"
    step = int(Path(args[-1]).name.split(".")[1])
    subprocess.run(_cmd(killed, args), cwd=REPO, check=True, capture_output=True)
    write_run_json(killed)
    return whole, killed, step


def test_resume_keeps_the_tangential_history_at_the_checkpoint(whole_and_resumed) -> None:
    whole, killed, step = whole_and_resumed
    a, b = _contacts_at(whole / "contacts.dump", step), _contacts_at(killed / "contacts.dump", step)
    np.testing.assert_array_equal(a[:, :2], b[:, :2])  # the same contacts
    shear_a, shear_b = np.abs(a[:, 5:8]).sum(axis=1), np.abs(b[:, 5:8]).sum(axis=1)
    assert np.count_nonzero(shear_a) > 0
    # every spring of the uninterrupted run is there (before the fix: all zero)
    np.testing.assert_array_equal(shear_a > 0, shear_b > 0)
    # the resumed frame is the set-up's re-evaluation (LIGGGHTS recomputes the forces once at the
    # start of a run): the history agrees to 2 % in sum (measured 0.6 %)
    assert shear_b.sum() == pytest.approx(shear_a.sum(), rel=0.02)


def test_resumed_runs_are_flagged_in_the_summary(whole_and_resumed, tmp_path: Path) -> None:
    whole, killed, _ = whole_and_resumed
    analyse(whole, tmp_path / "a", ["energies"])
    analyse(killed, tmp_path / "b", ["energies"])
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["run"]["resumed"] is False
    assert json.loads((tmp_path / "b" / "summary.json").read_text())["run"]["resumed"] is True


def test_dumps_cut_after_the_run_are_refused_or_recorded(whole_and_resumed, tmp_path: Path) -> None:
    run = tmp_path / "cut"
    shutil.copytree(whole_and_resumed[0], run)
    frames = [int(m) for m in find_markers(run / "particles.dump")]
    with open(run / "particles.dump", "r+b") as handle:
        handle.truncate(frames[len(frames) // 2])  # at a frame boundary
    with pytest.raises(IncompleteRunError, match="frames, run.json records"):
        analyse(run, tmp_path / "t1", ["energies"])
    with pytest.raises(RunInfoError, match=r"particles.dump: \d+ of \d+ frames"):
        write_run_json(run)
    analyse(run, tmp_path / "t2", ["energies"], allow_truncated=True)
    summary = json.loads((tmp_path / "t2" / "summary.json").read_text())["run"]
    assert summary["truncated"] is True and summary["frames_analysed"] == len(frames) // 2

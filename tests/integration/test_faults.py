"""Faults: a killed impact resumes from its latest checkpoint without mixing frames; a failed
LIGGGHTS run fails its rule and leaves nothing complete-looking; the same scene and seed give
identical tables."""

from __future__ import annotations

import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from conftest import REPO, SMALL_SAMPLE, provenance, run_deck, snakemake
from postproc.io.checkpoint import checkpoints, last_printed_step, prepare_run_dir
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
from postproc.io.dump import DumpReader
from postproc.io.runinfo import RunInfoError, write_run_json
from postproc.liggghts import liggghts_argv, var_argv
from postproc.pipeline import analyse
from postproc.scene import deposit_key, load_scene

SCENE_DIR = Path(__file__).resolve().parents[2] / "workflows" / "scenes"

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

IMPACT_ARGS = {**SMALL_SAMPLE, "T_END": 0.3, "DUMP_EVERY": 50, "CKPT_DT": 0.02}


def _command(out: Path, extra: list[str]) -> list[str]:
    """The impact deck's command line: OUT, then ``extra`` (prepare_run_dir's), then IMPACT_ARGS."""
    argv = liggghts_argv("decks/impact.lig", out=out)
    return argv + extra + var_argv(IMPACT_ARGS)


#: The deck files of an impact run, as the workflow's impact rule passes them.
DECKS = sorted((REPO / "decks").rglob("*.lig"))


def _key() -> str:
    return " ".join(f"-var {k} {v}" for k, v in IMPACT_ARGS.items())


def _run_to_end(out: Path, restart: Path) -> None:
    extra = prepare_run_dir(out, restart, _key(), DECKS)
    subprocess.run(_command(out, extra), cwd=REPO, check=True, capture_output=True)
    write_run_json(out)


def _run_and_kill(out: Path, restart: Path) -> int:
    """Start a fresh run and SIGKILL it once a checkpoint is known complete; return its step."""
    extra = prepare_run_dir(out, restart, _key(), DECKS)
    proc = subprocess.Popen(_command(out, extra), cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        done = [s for s in checkpoints(out) if s < last_printed_step(out / "projectile.txt")]
        if done:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            return max(done)
        time.sleep(0.005)
    proc.kill()
    pytest.fail("the run ended before it could be killed after a checkpoint")


def _frames(path: Path, columns) -> DumpReader:
    return DumpReader(path, columns)


def test_killed_run_resumes_without_mixing_frames(small_deposit: Path, tmp_path: Path) -> None:
    restart = small_deposit / "deposit.restart"
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    _run_to_end(whole, restart)
    _run_and_kill(killed, restart)
    assert not (killed / "run.json").exists()
    resume_args = prepare_run_dir(killed, restart, _key(), DECKS)
    assert resume_args[:4] == ["-var", "RESUME", "1", "-var"]
    resumed_at = int(Path(resume_args[-1]).name.split(".")[1])
    subprocess.run(_command(killed, resume_args), cwd=REPO, check=True, capture_output=True)
    write_run_json(killed)

    for name, columns in (("particles.dump", PARTICLE_COLUMNS), ("contacts.dump", CONTACT_COLUMNS)):
        a, b = _frames(whole / name, columns), _frames(killed / name, columns)
        # every output step exactly once, as in the uninterrupted run
        np.testing.assert_array_equal(a.steps, b.steps)
        for k in np.flatnonzero(a.steps < resumed_at):
            np.testing.assert_array_equal(a.read(int(k)).data, b.read(int(k)).data)
    # the resumed run writes the checkpoint's frame again: same state (row order may differ)
    a, b = _frames(whole / "particles.dump", PARTICLE_COLUMNS), _frames(killed / "particles.dump", PARTICLE_COLUMNS)
    k = int(np.flatnonzero(a.steps == resumed_at)[0])
    fa, fb = a.read(k).data, b.read(k).data
    state = slice(0, 9)  # id .. omegaz; wall forces are re-evaluated at the set-up
    np.testing.assert_array_equal(fa[np.argsort(fa[:, 0]), state], fb[np.argsort(fb[:, 0]), state])
    def steps(path):
        return [int(line.split()[0]) for line in path.read_text().splitlines()
                if line and not line.startswith("#")]

    assert steps(whole / "projectile.txt") == steps(killed / "projectile.txt")

    ta, tb = tmp_path / "ta", tmp_path / "tb"
    analyse(whole, ta)
    analyse(killed, tb)
    sa, sb = pd.read_parquet(ta / "sample.parquet"), pd.read_parquet(tb / "sample.parquet")
    before = sa.step < resumed_at
    pd.testing.assert_frame_equal(sa[before].reset_index(drop=True), sb[before].reset_index(drop=True))
    # After the checkpoint the runs are alike, not identical: LIGGGHTS re-evaluates granular
    # forces with full-step velocities when a run starts (read_restart documentation), and the
    # flow then diverges chaotically. The energy budget stays within 1 % of the input
    # (measured: 0.3 %), which a wrong restart (lost contact history, wrong dt) exceeds.
    e_input = sa.e_input.iloc[0]
    assert np.max(np.abs(sa.e_total - sb.e_total)) / e_input < 0.01
    assert not (killed / "final.dump.tmp").exists()


def test_changed_arguments_never_resume_an_old_run(small_deposit: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    _run_and_kill(out, small_deposit / "deposit.restart")
    args = prepare_run_dir(out, small_deposit / "deposit.restart", _key() + " -var V 30", DECKS)
    assert args == ["-var", "DEPOSIT", str(small_deposit / "deposit.restart")]
    assert not checkpoints(out) and not (out / "particles.dump").exists()


def test_same_scene_and_seed_give_identical_tables(tmp_path: Path) -> None:
    tables = []
    for k in range(2):
        dep, imp = tmp_path / f"dep{k}", tmp_path / f"imp{k}"
        run_deck("decks/deposit.lig", dep, L_RM=12, D_RM=8, T_MAX=3, T_MIN=0.5)
        run_deck("decks/impact.lig", imp, L_RM=12, D_RM=8, T_END=0.02, DUMP_EVERY=20,
                 DEPOSIT=dep / "deposit.restart")
        write_run_json(imp)
        analyse(imp, tmp_path / f"t{k}")
        tables.append({n: pd.read_parquet(tmp_path / f"t{k}" / f"{n}.parquet")
                       for n in ("crowns", "sample", "projectile")})
    for name in tables[0]:
        pd.testing.assert_frame_equal(tables[0][name], tables[1][name], check_exact=True)


def test_failed_liggghts_run_fails_its_rule_with_the_error_in_the_log(workflow_copy: Path,
                                                                     small_deposit: Path) -> None:
    # the scene keeps the demo sample, whose deposit the workflow keeps in
    # results/_deposits/<hash of the sample>: the shared test deposit is that sample (same size
    # and seed), so it is put there instead of depositing again
    scene = load_scene(SCENE_DIR / "demo.yaml")
    deposit = workflow_copy / "results" / "_deposits" / deposit_key(scene)
    shutil.copytree(small_deposit, deposit)
    provenance(deposit, "--scene-name", "demo")
    scene["effects"]["walls"]["sides"] = False  # the grains spread out of the box: lost atoms
    scene["numerics"]["t_end"] = 2.0
    (workflow_copy / "workflows" / "scenes" / "zz_test_fail.yaml").write_text(yaml.safe_dump(scene))
    results = workflow_copy / "results" / "zz_test_fail"
    proc = snakemake(workflow_copy, "--cores", "1", "--config", "scenes=zz_test_fail", "--",
                     "results/zz_test_fail/impact/run.json", timeout=900)
    log = (results / "impact" / "liggghts.log").read_text(errors="replace")
    assert proc.returncode != 0
    assert "ERROR" in log and "Lost atoms" in log, log[-2000:]
    assert not (results / "impact" / "run.json").exists()
    assert "rule deposit" not in proc.stdout + proc.stderr  # the seeded deposit was used


def test_ctrl_c_writes_nothing_outside_the_run_and_is_not_taken_for_complete(small_deposit: Path,
                                                                            tmp_path: Path) -> None:
    # LIGGGHTS started in a folder of its own (as the rules start it in the project root): on
    # SIGINT it would write restart_forced_liggghts_<step>.data there; the decks turn that off
    start = tmp_path / "project"
    shutil.copytree(REPO / "decks", start / "decks")
    out = tmp_path / "run"
    extra = prepare_run_dir(out, small_deposit / "deposit.restart", _key(), DECKS)
    proc = subprocess.Popen(_command(out, extra), cwd=start, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and last_printed_step(out / "projectile.txt") < 200:
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    output, _ = proc.communicate(timeout=120)
    assert "SIGINT/SIGTERM caught - quitting on first occasion" in output
    assert sorted(p.name for p in start.iterdir()) == ["decks"]  # no restart_forced_*.data
    assert not list(out.glob("restart_forced*"))
    # LIGGGHTS exits 0 after the signal: provenance is what refuses the cut run
    with pytest.raises(RunInfoError, match="no .IMPACT done. line: LIGGGHTS did not finish this run"):
        write_run_json(out)
    assert not (out / "run.json").exists()

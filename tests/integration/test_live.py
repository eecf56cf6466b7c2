"""The live mode: LIGGGHTS stepped in-process through its C library, every step analysed.

Three claims are tested on the small test deposit:
* stepping through the library reproduces ``liggghts -in decks/impact.lig`` bit for bit (the
  final state of both, written by the same deck file with 10 significant digits, and every
  line of projectile.txt, are identical text);
* the live tables equal the file-mode tables when the file mode dumps every step: every integer
  column (contact counts, events, grain counts) exactly, every float column to the rounding of
  the text dumps (contact dump: 6 significant digits, %g);
* a LIGGGHTS error is one line with LIGGGHTS's own ERROR text, and no run.json is written.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import REPO, SMALL_SAMPLE, provenance, run_deck

pytestmark = pytest.mark.liggghts

#: 0.012 s after release: the projectile's first contacts and the wave across the 40 x 20 test
#: sample (about 700 steps at dt = 1.7e-5 s).
T_END = 0.012
#: Relative precision of the contact dump's %g values (6 significant digits: half a unit of
#: the sixth digit), the coarsest text the file mode reads.
DUMP_RTOL = 5e-6


def _vars(deposit: Path, **more) -> dict:
    return {"DEPOSIT": deposit / "deposit.restart", "T_END": T_END, **SMALL_SAMPLE, **more}


def _live(out: Path, tables: Path, variables: dict, *, table_every: int = 1,
          analyses: str | None = None) -> subprocess.CompletedProcess:
    args = [sys.executable, "-m", "postproc", "live", "--tables", str(tables),
            "--table-every", str(table_every)]
    if analyses:
        args += ["--analyses", analyses]
    args += ["--", "-var", "OUT", str(out)]
    for name, value in variables.items():
        args += ["-var", name, str(value)]
    return subprocess.run(args, cwd=REPO, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def both_modes(small_deposit: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The same 40 x 20 impact in the file mode (dumps every step, then analyse) and live."""
    root = tmp_path_factory.mktemp("live")
    files = root / "files"
    run_deck("decks/impact.lig", files, **_vars(small_deposit, DUMP_EVERY=1))
    provenance(files)
    proc = subprocess.run([sys.executable, "-m", "postproc", "analyse", str(files), "--out",
                           str(root / "files_tables"), "-q"], cwd=REPO, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    proc = _live(root / "live", root / "live_tables", _vars(small_deposit, DUMP_EVERY=1))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return {"files": files, "files_tables": root / "files_tables", "live": root / "live",
            "live_tables": root / "live_tables"}


def test_stepping_through_the_library_reproduces_liggghts_in(both_modes):
    files, live = both_modes["files"], both_modes["live"]
    final_files, final_live = (files / "final.dump").read_text(), (live / "final.dump").read_text()
    assert final_files.count("\n") > 170  # a real frame of the ~175 particles, not an empty file
    assert final_live == final_files
    assert (live / "projectile.txt").read_text() == (files / "projectile.txt").read_text()
    # the dumps the live run wrote (DUMP_EVERY 1: every step) are the file mode's too
    assert (live / "contacts.dump").read_bytes() == (files / "contacts.dump").read_bytes()
    info = json.loads((live / "run.json").read_text())
    assert info["mode"] == "live" and info["params"]["LIVE"] == 1
    assert info["params"]["end_reason"] == "t_end"


@pytest.mark.parametrize("table", ["crowns", "sample", "projectile", "peaks"])
def test_live_tables_equal_the_file_tables_at_dump_every_1(both_modes, table):
    live = pd.read_parquet(both_modes["live_tables"] / f"{table}.parquet")
    files = pd.read_parquet(both_modes["files_tables"] / f"{table}.parquet")
    assert list(live.columns) == list(files.columns)
    assert len(live) == len(files) > 0
    for name in live.columns:
        a, b = live[name].to_numpy(), files[name].to_numpy()
        if a.dtype.kind in "iu":
            np.testing.assert_array_equal(a, b, err_msg=f"{table}.{name}")
        else:
            # float columns: the file mode read values rounded to the dump's digits; a sum of
            # such values is off by at most DUMP_RTOL of the largest term it could hold; the
            # friction work (and its drop) is e_input + S - e_total: its terms are the energies
            terms = files["e_total"].to_numpy() if name in ("w_friction", "w_friction_drop") else b
            scale = np.nanmax(np.abs(terms)) if np.isfinite(terms).any() else 0.0
            np.testing.assert_allclose(a, b, rtol=0, atol=20 * DUMP_RTOL * scale + 1e-300,
                                       err_msg=f"{table}.{name}")
    if table == "sample":
        assert live["openings_cum"].iloc[-1] > 0 and live["weak_to_strong_cum"].iloc[-1] > 0


def test_live_without_dumps_counts_every_step_and_writes_rows_at_the_table_interval(
        small_deposit, tmp_path, both_modes):
    proc = _live(tmp_path / "run", tmp_path / "tables", _vars(small_deposit, DUMP_PARTICLES=0,
                                                              DUMP_CONTACTS=0), table_every=50)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert not (tmp_path / "run" / "particles.dump").exists()
    sample = pd.read_parquet(tmp_path / "tables" / "sample.parquet")
    assert (sample["step"] % 50 == 0).iloc[:-1].all()
    every = pd.read_parquet(both_modes["live_tables"] / "sample.parquet").set_index("step")
    # the counts at the rows kept are those of the every-step run: nothing is lost between rows
    for col in ("openings_cum", "creations_cum", "weak_to_strong_cum", "strong_to_weak_cum"):
        np.testing.assert_array_equal(sample[col].to_numpy(), every.loc[sample["step"], col].to_numpy())


def test_a_liggghts_error_is_one_line_and_leaves_no_run_json(tmp_path):
    proc = _live(tmp_path / "run", tmp_path / "tables",
                 {"DEPOSIT": tmp_path / "missing.restart", **SMALL_SAMPLE})
    assert proc.returncode == 2
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("postproc live: error: LIGGGHTS or the live analyses failed (exit 1):")
    assert "ERROR" in last and "missing.restart" in last
    assert not (tmp_path / "run" / "run.json").exists()
    assert not (tmp_path / "tables" / "summary.json").exists()


def test_a_killed_live_run_resumes_with_its_counts(small_deposit, tmp_path):
    """Kill a live run after its first checkpoint, resume it: the rows up to the checkpoint
    equal the uninterrupted run's, and the counts carry on from there (none reset)."""
    import os
    import signal
    import time

    from postproc.io.checkpoint import prepare_run_dir

    variables = _vars(small_deposit, T_END=0.05, CKPT_DT=0.01, DUMP_PARTICLES=0, DUMP_CONTACTS=0)
    variables.pop("DEPOSIT")
    key = " ".join(f"-var {k} {v}" for k, v in variables.items())
    decks = sorted((REPO / "decks").rglob("*.lig"))
    restart = small_deposit / "deposit.restart"
    # the uninterrupted run
    whole = tmp_path / "whole"
    args = prepare_run_dir(whole, restart, key, decks, live=True)
    proc = _live(whole, tmp_path / "whole_tables", {**dict(zip(args[1::3], args[2::3])), **variables},
                 table_every=20)
    assert proc.returncode == 0, proc.stderr[-3000:]
    # the killed one: stopped once a checkpoint and its analysis state are on disk
    killed = tmp_path / "killed"
    args = prepare_run_dir(killed, restart, key, decks, live=True)
    cmd = [sys.executable, "-m", "postproc", "live", "--tables", str(tmp_path / "killed_tables"),
           "--table-every", "20", "--", "-var", "OUT", str(killed)]
    for name, value in {**dict(zip(args[1::3], args[2::3])), **variables}.items():
        cmd += ["-var", name, str(value)]
    child = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    from postproc.io.checkpoint import last_printed_step

    def saved() -> int | None:  # the first checkpoint whose state is saved and a later line printed
        states = sorted(int(p.name.split(".")[1]) for p in killed.glob("live_state.*.pkl"))
        if states and last_printed_step(killed / "projectile.txt") > states[0]:
            return states[0]
        return None

    deadline = time.monotonic() + 300
    while saved() is None and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert child.poll() is None, "the run ended before it could be killed after a checkpoint"
    os.killpg(child.pid, signal.SIGKILL)
    child.wait()
    assert not (killed / "run.json").exists()
    resume = prepare_run_dir(killed, restart, key, decks, live=True)
    assert resume[:3] == ["-var", "RESUME", "1"], resume
    at = int(Path(resume[-1]).name.split(".")[1])
    proc = _live(killed, tmp_path / "killed_tables", {**dict(zip(resume[1::3], resume[2::3])),
                                                      **variables}, table_every=20)
    assert proc.returncode == 0, proc.stderr[-3000:]
    a = pd.read_parquet(tmp_path / "whole_tables" / "sample.parquet")
    b = pd.read_parquet(tmp_path / "killed_tables" / "sample.parquet")
    assert b["step"].tolist() == a["step"].tolist()  # every row once, none repeated or lost
    before = a["step"] <= at
    pd.testing.assert_frame_equal(b[before].reset_index(drop=True), a[before].reset_index(drop=True))
    for col in ("openings_cum", "creations_cum", "weak_to_strong_cum", "strong_to_weak_cum"):
        assert (np.diff(b[col].to_numpy()) >= 0).all(), col  # carried on, never reset
        assert b[col].iloc[-1] > b.loc[before, col].iloc[-1], col
    info = json.loads((killed / "run.json").read_text())
    assert info["params"]["RESUME"] == 1

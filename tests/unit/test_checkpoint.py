"""postproc/io/checkpoint.py on small hand-written files: which checkpoints exist, the last
printed step, and cutting dumps and projectile.txt at a checkpoint."""

from __future__ import annotations

from handmade import frame_text
from postproc.io.checkpoint import (
    checkpoints,
    last_printed_step,
    prepare_run_dir,
    truncate_dump_before,
    truncate_print_after,
)

ROW = [1, 1, 0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
PRINT = "# step x y\n0 0.0 1.0\n100 0.0 0.9\n200 0.0 0.8\n300 0.0 0.7\n"


def test_checkpoints_by_step(tmp_path):
    for name in ("checkpoint.200.restart", "checkpoint.1000.restart", "checkpoint.50.restart",
                 "checkpoint.x.restart", "checkpoint.300.restart.tmp", "deposit.restart"):
        (tmp_path / name).write_text("")
    found = checkpoints(tmp_path)
    assert list(found) == [50, 200, 1000]  # numeric order, other names ignored
    assert found[200] == tmp_path / "checkpoint.200.restart"
    assert checkpoints(tmp_path / "nothing") == {}


def test_last_printed_step_ignores_title_and_a_cut_line(tmp_path):
    path = tmp_path / "projectile.txt"
    assert last_printed_step(path) == -1  # no file
    path.write_text("# step x y\n")
    assert last_printed_step(path) == -1  # title only
    path.write_text(PRINT + "400 0.0 0.")  # the line of step 400 is cut (no newline)
    assert last_printed_step(path) == 300


def test_truncate_dump_before(tmp_path):
    frames = [frame_text(s, [ROW]) for s in (0, 100, 200, 300)]
    path = tmp_path / "particles.dump"
    path.write_text("".join(frames))
    truncate_dump_before(path, 150)  # first frame of step >= 150 is 200: keep 0 and 100
    assert path.read_text() == frames[0] + frames[1]
    truncate_dump_before(path, 100)  # a step that is a frame: that frame goes too
    assert path.read_text() == frames[0]
    truncate_dump_before(path, 500)  # no frame at or after 500: unchanged
    assert path.read_text() == frames[0]
    truncate_dump_before(tmp_path / "missing.dump", 0)  # no file: nothing happens
    assert not (tmp_path / "missing.dump").exists()


def test_truncate_print_after(tmp_path):
    path = tmp_path / "projectile.txt"
    path.write_text(PRINT + "400 0.0 0.")
    truncate_print_after(path, 200)  # title and the lines of steps 0, 100, 200
    assert path.read_text() == "# step x y\n0 0.0 1.0\n100 0.0 0.9\n200 0.0 0.8\n"
    path.write_text(PRINT + "400 0.0 0.")
    truncate_print_after(path, 1000)  # every complete line, the cut one dropped
    assert path.read_text() == PRINT
    truncate_print_after(path, -1)  # before every step: the title only
    assert path.read_text() == "# step x y\n"


def test_prepare_run_dir_resumes_from_the_latest_complete_checkpoint(tmp_path):
    run, restart = tmp_path / "run", tmp_path / "deposit.restart"
    deck = tmp_path / "impact.lig"
    deck.write_text("run 100\n")
    decks = [deck]
    # a fresh start clears earlier outputs and records the key
    run.mkdir()
    (run / "final.dump").write_text("old")
    assert prepare_run_dir(run, restart, "-var V 20", decks) == ["-var", "DEPOSIT", str(restart)]
    assert not (run / "final.dump").exists() and (run / "resume.key").is_file()
    # killed after printing step 300: checkpoints 100 and 200 are complete, 300 is not
    # (complete once a later step is printed)
    frames = [frame_text(s, [ROW]) for s in (0, 100, 200, 300)]
    for name in ("particles.dump", "contacts.dump"):
        (run / name).write_text("".join(frames))
    (run / "projectile.txt").write_text(PRINT)
    for s in (100, 200, 300):
        (run / f"checkpoint.{s}.restart").write_text("")
    args = prepare_run_dir(run, restart, "-var  V 20", decks)  # same arguments (spacing aside)
    assert args == ["-var", "RESUME", "1", "-var", "DEPOSIT", str(run / "checkpoint.200.restart")]
    assert list(checkpoints(run)) == [100, 200]  # the later one is removed
    assert (run / "particles.dump").read_text() == frames[0] + frames[1]  # 200 is written again
    assert (run / "projectile.txt").read_text() == "# step x y\n0 0.0 1.0\n100 0.0 0.9\n200 0.0 0.8\n"
    # other arguments: never resumed, everything cleared
    assert prepare_run_dir(run, restart, "-var V 30", decks) == ["-var", "DEPOSIT", str(restart)]
    assert checkpoints(run) == {} and not (run / "particles.dump").exists()


def test_an_edited_deck_is_never_resumed(tmp_path):
    run, restart = tmp_path / "run", tmp_path / "deposit.restart"
    deck = tmp_path / "impact.lig"
    deck.write_text("run 100\n")
    assert prepare_run_dir(run, restart, "-var V 20", [deck]) == ["-var", "DEPOSIT", str(restart)]
    for name in ("particles.dump", "contacts.dump"):
        (run / name).write_text("".join(frame_text(s, [ROW]) for s in (0, 100, 200, 300)))
    (run / "projectile.txt").write_text(PRINT)
    (run / "checkpoint.100.restart").write_text("")
    deck.write_text("run 200\n")  # the deck that runs now is not the one that wrote the checkpoint
    assert prepare_run_dir(run, restart, "-var V 20", [deck]) == ["-var", "DEPOSIT", str(restart)]
    assert checkpoints(run) == {}


def test_a_finished_run_is_not_resumed_by_a_forced_rerun(tmp_path):
    """After run.json (provenance removes the resume key), the checkpoints of a finished run are
    never resumed: a rerun whose run.json Snakemake removed starts afresh."""
    from postproc.io.runinfo import RESUME_KEY

    run, restart = tmp_path / "run", tmp_path / "deposit.restart"
    deck = tmp_path / "impact.lig"
    deck.write_text("run 100\n")
    prepare_run_dir(run, restart, "-var V 20", [deck])
    for name in ("particles.dump", "contacts.dump"):
        (run / name).write_text("".join(frame_text(s, [ROW]) for s in (0, 100, 200, 300)))
    (run / "projectile.txt").write_text(PRINT)
    (run / "checkpoint.100.restart").write_text("")
    (run / RESUME_KEY).unlink()  # what write_run_json does once the run has finished
    assert prepare_run_dir(run, restart, "-var V 20", [deck]) == ["-var", "DEPOSIT", str(restart)]
    assert checkpoints(run) == {}

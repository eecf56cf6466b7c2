"""Restart a killed impact run from its latest complete checkpoint, without mixing frames.

``decks/outputs/checkpoint.lig`` writes ``checkpoint.<step>.restart`` every CKPT_DT at
a multiple of DUMP_EVERY. A checkpoint at step s is known to be complete once
``projectile.txt`` holds a line of a later step: LIGGGHTS writes the restart at the end of
step s and prints the projectile line of step s + DUMP_EVERY only after that.

:func:`prepare_run_dir` is called before every impact run (``postproc checkpoint``). It either

* resumes: cuts ``particles.dump`` and ``contacts.dump`` before the first frame of a step >= s
  (the resumed run writes frame s again at its start) and ``projectile.txt`` after the line of
  step s, removes later checkpoints, and returns ``-var RESUME 1 -var DEPOSIT <checkpoint>``; or
* starts afresh: removes every output of an earlier attempt and returns ``-var DEPOSIT <restart>``.

A run resumes only if it was started with the same deck arguments and deck files
(``resume.key``), so a changed scene or deck never continues an old trajectory.
"""

from __future__ import annotations

import hashlib
import logging
import os
from pathlib import Path
from typing import Sequence

from postproc.io.dump import find_markers
from postproc.layout import CONTACTS, FINAL, PARTICLES, PROJECTILE, RESUME_KEY, RUN_JSON, RunFolder

log = logging.getLogger(__name__)

DUMPS = (PARTICLES, CONTACTS)
OUTPUTS = (*DUMPS, PROJECTILE, FINAL, RUN_JSON)
KEY_FILE = RESUME_KEY
LIVE_STATE_GLOB = "live_state.*.pkl"  #: analysis states of a live run (postproc.live)


def checkpoints(run_dir: Path) -> dict[int, Path]:
    """Checkpoint restarts of a run folder, by step."""
    return RunFolder(run_dir).checkpoints()


def last_printed_step(path: Path) -> int:
    """Step of the last complete line of ``projectile.txt``; -1 if there is none."""
    if not path.is_file():
        return -1
    last = -1
    with open(path, "rb") as handle:
        for line in handle:
            if line.endswith(b"\n") and not line.startswith(b"#") and line.strip():
                last = int(line.split(maxsplit=1)[0])
    return last


def _frame_steps(path: Path) -> list[tuple[int, int]]:
    """(byte offset, step) of every frame of a dump; a frame cut before its step is dropped."""
    frames = []
    with open(path, "rb") as handle:
        for offset in find_markers(path):
            handle.seek(int(offset))
            head = handle.read(64).split(b"\n")
            if len(head) > 2 and head[1].strip().isdigit():
                frames.append((int(offset), int(head[1])))
    return frames


def truncate_dump_before(path: Path, step: int) -> None:
    """Cut ``path`` just before its first frame of step >= ``step``."""
    if not path.is_file():
        return
    cut = next((offset for offset, s in _frame_steps(path) if s >= step), None)
    if cut is not None:
        os.truncate(path, cut)
        log.info("%s: cut before step %d (byte %d)", path, step, cut)


def truncate_print_after(path: Path, step: int) -> None:
    """Keep the title and the complete lines of ``projectile.txt`` up to ``step``."""
    if not path.is_file():
        return
    keep = 0
    with open(path, "rb") as handle:
        for line in handle:
            if not line.endswith(b"\n"):
                break
            if not line.startswith(b"#") and line.strip() and int(line.split(maxsplit=1)[0]) > step:
                break
            keep += len(line)
    os.truncate(path, keep)


def run_key(deck_args: str, deck_files: Sequence[Path]) -> str:
    """Fingerprint of a run: its deck arguments and the path and text of each deck file it runs.

    Parameters
    ----------
    deck_args : str
        The deck arguments other than OUT/DEPOSIT/RESUME (white space is normalised).
    deck_files : sequence of Path
        The deck files the run includes (the rule's deck inputs), as given.
    """
    digest = hashlib.sha256(" ".join(deck_args.split()).encode())
    for path in sorted(Path(p) for p in deck_files):
        digest.update(path.as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def prepare_run_dir(run_dir: Path, fresh_restart: Path, deck_args: str,
                    deck_files: Sequence[Path], live: bool = False) -> list[str]:
    """Make ``run_dir`` ready for an impact run; return the ``-var`` arguments it needs.

    Parameters
    ----------
    run_dir : Path
        The impact deck's ``OUT`` folder.
    fresh_restart : Path
        The deposit restart to start from when there is nothing to resume.
    deck_args : str
        The other deck arguments; a resume needs the same ones.
    deck_files : sequence of Path
        The deck files of the run; a resume needs them unchanged.
    live : bool
        A live run (``postproc live``): a checkpoint is complete only with the analysis state
        saved beside it (``live_state.<step>.pkl``), so that the counts continue.

    Returns
    -------
    list of str
        ``["-var", "RESUME", "1", "-var", "DEPOSIT", checkpoint]`` or ``["-var", "DEPOSIT", restart]``.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    key_path = run_dir / KEY_FILE
    key = run_key(deck_args, deck_files)
    same_run = key_path.is_file() and key_path.read_text().strip() == key
    printed = last_printed_step(run_dir / PROJECTILE)
    complete = [s for s in checkpoints(run_dir) if s < printed] if same_run else []
    if live:
        states = {int(p.name.split(".")[1]) for p in run_dir.glob(LIVE_STATE_GLOB)}
        complete = [s for s in complete if s in states]
    if complete:
        step = max(complete)
        for later, path in checkpoints(run_dir).items():
            if later > step:
                path.unlink()
        for name in DUMPS:
            truncate_dump_before(run_dir / name, step)
        truncate_print_after(run_dir / PROJECTILE, step)
        for name in (FINAL, RUN_JSON):
            (run_dir / name).unlink(missing_ok=True)
        log.info("%s: resuming from the checkpoint of step %d", run_dir, step)
        return ["-var", "RESUME", "1", "-var", "DEPOSIT", str(checkpoints(run_dir)[step])]
    for name in OUTPUTS:
        (run_dir / name).unlink(missing_ok=True)
    for path in [*checkpoints(run_dir).values(), *run_dir.glob(LIVE_STATE_GLOB)]:
        path.unlink()
    key_path.write_text(key + "\n")
    return ["-var", "DEPOSIT", str(fresh_restart)]

"""Run provenance: ``run.json`` beside every deposit and impact run.

A deck writes ``params.txt`` (lines ``PARAM NAME VALUE [unit]`` and ``EFFECT text``, see
``decks/lib/begin.lig``). :func:`write_run_json` turns it into ``run.json`` together with the
LIGGGHTS version, the git revision and the scene, after LIGGGHTS has exited successfully.
Because ``run.json`` is written last and atomically, its presence marks a complete run.
"""

from __future__ import annotations

import json
import logging
import os
import re
import subprocess
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from postproc.io.atomic import atomic_write_text
from postproc.layout import CONTACTS, DECK_LOG, PARAMS, PARTICLES, PROJECTILE, RESUME_KEY, RULE_LOG, RUN_JSON

log = logging.getLogger(__name__)

_PARAM = re.compile(r"^PARAM\s+(\S+)\s+(.*?)\s+\[([^\]]*)\]\s*$")
_VERSION = re.compile(r"LIGGGHTS \(Version ([^,)]+)")
_LOOP = re.compile(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs", re.M)


class RunInfoError(RuntimeError):
    """A run folder lacks what provenance needs."""


def typed_value(text: str) -> Any:
    """Return ``text`` as int or float when it is one, else the string."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def parse_params(path: Path) -> tuple[dict[str, Any], dict[str, str], list[str]]:
    """Read a deck's ``params.txt``.

    Returns
    -------
    params : dict
        Parameter name to value (int, float or str), the last definition winning.
    units : dict
        Parameter name to unit string.
    effects : list of str
        The ``EFFECT`` lines, in the order the deck included them.
    """
    params: dict[str, Any] = {}
    units: dict[str, str] = {}
    effects: list[str] = []
    for line in path.read_text().splitlines():
        match = _PARAM.match(line)
        if match:
            name, value, unit = match.groups()
            params[name] = typed_value(value)
            units[name] = unit
        elif line.startswith("EFFECT "):
            effects.append(line[len("EFFECT "):].strip())
    if not params:
        raise RunInfoError(f"{path}: no 'PARAM' lines; was it written by a deck of decks/?")
    return params, units, effects


def liggghts_version(log_path: Path | None = None, binary: str = "liggghts") -> str:
    """Version string of LIGGGHTS, e.g. ``LIGGGHTS-PUBLIC 3.8.0``.

    Taken from the first lines of ``log_path`` when they carry it (a log started with
    ``-log``), else from ``liggghts -h`` (the decks switch logs after the banner).
    """
    lines: list[str] = []
    if log_path is not None and Path(log_path).is_file():
        with open(log_path, errors="replace") as handle:
            lines = [line for _, line in zip(range(20), handle)]
    if not any(_VERSION.search(line) for line in lines):
        try:
            # -log none: `liggghts -h` would otherwise leave a log.liggghts in the working folder
            lines = subprocess.run([binary, "-log", "none", "-h"], capture_output=True, text=True,
                                   timeout=30).stdout.splitlines()[:5]
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise RunInfoError(f"cannot run '{binary} -h' to read the LIGGGHTS version: {exc}") from exc
    for line in lines:
        match = _VERSION.search(line)
        if match:
            return match.group(1).strip()
    raise RunInfoError(f"no 'LIGGGHTS (Version ...)' line in {log_path} nor in '{binary} -h'")


def git_revision(repo: Path | None = None) -> str:
    """Git revision of the project that ran, with ``-dirty`` if its tree has changes.

    ``repo`` defaults to the working directory: decks are run from the project root (their
    ``include`` lines are relative to it), so that is the checkout whose decks ran.
    """
    repo = repo or Path.cwd()
    try:
        rev = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return rev + ("-dirty" if dirty else "")


def _banner_log(run_dir: Path) -> Path | None:
    """The rule's log (LIGGGHTS stdout) starts with the version banner; the deck's log does not."""
    for name in (RULE_LOG, DECK_LOG):
        path = Path(run_dir) / name
        if path.is_file():
            with open(path, errors="replace") as handle:
                if any(_VERSION.search(line) for _, line in zip(range(20), handle)):
                    return path
    return None


def require_finished(run_dir: Path, phase: str) -> None:
    """Refuse a run whose deck did not reach its last line (``DEPOSIT done`` / ``IMPACT done``)."""
    marker = f"{phase.upper()} done"
    log_path = Path(run_dir) / DECK_LOG
    text = log_path.read_text(errors="replace") if log_path.is_file() else ""
    if marker not in text:
        raise RunInfoError(f"{log_path}: no '{marker}' line: LIGGGHTS did not finish this run "
                           "(see its ERROR line); run.json is not written")


def expected_steps(params: dict[str, Any]) -> list[int]:
    """Output steps of a finished impact run: 0, DUMP_EVERY, ... up to ``last_step`` (the deck
    writes every DUMP_EVERY steps; a run ends on a multiple of it or at n_steps)."""
    every = int(params["DUMP_EVERY"])
    last = int(params.get("last_step", params.get("n_steps", 0)))
    return list(range(0, last + 1, every))


def _dump_steps(path: Path) -> list[int]:
    """Steps of the complete frames of a dump, in file order; RunInfoError naming the file and
    the frame if one is cut (fewer rows than its count, or a header cut)."""
    from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS  # noqa: PLC0415
    from postproc.io.dump import DumpError, DumpReader  # noqa: PLC0415 (light import here)

    columns = CONTACT_COLUMNS if path.name == CONTACTS else PARTICLE_COLUMNS
    try:
        return [int(s) for s in DumpReader(path, columns).steps]
    except DumpError as exc:
        raise RunInfoError(f"{exc}; run.json is not written") from None


def check_complete(run_dir: Path, params: dict[str, Any]) -> dict[str, int]:
    """Check that every dump and projectile.txt hold all the run's output steps, complete.

    LIGGGHTS ignores write errors (a full disk) and exits 0, so a finished log does not mean
    complete files. Returns file name -> number of frames; raises :class:`RunInfoError`
    naming the file, the frames found and the first missing step."""
    expected = expected_steps(params)
    counts: dict[str, int] = {}
    files = {PARTICLES: int(params.get("DUMP_PARTICLES", 1)), CONTACTS: int(params.get("DUMP_CONTACTS", 1))}
    for name, wanted in files.items():
        path = Path(run_dir) / name
        if not path.is_file():
            if wanted and int(params.get("LIVE", 0)) == 0:
                raise RunInfoError(f"{path}: missing (the deck was asked to write it); run.json is "
                                   "not written")
            continue
        counts[name] = _compare(path, _dump_steps(path), expected)
    path = Path(run_dir) / PROJECTILE
    if path.is_file():
        # fix print writes no line at a run's set-up: projectile.txt starts at DUMP_EVERY
        counts[PROJECTILE] = _compare(path, _projectile_steps(path), expected[1:])
    return counts


def _projectile_steps(path: Path) -> list[int]:
    steps = []
    with open(path, "rb") as handle:
        for number, line in enumerate(handle, 1):
            if line.startswith(b"#") or not line.strip():
                continue
            fields = line.split()
            if not line.endswith(b"\n") or len(fields) != 11:
                raise RunInfoError(f"{path}: line {number} is cut ({len(fields)} of 11 fields); "
                                   "run.json is not written")
            steps.append(int(fields[0]))
    return steps


def _compare(path: Path, found: list[int], expected: list[int]) -> int:
    if found != expected:
        missing = sorted(set(expected) - set(found))
        first = f"first missing step {missing[0]}" if missing else "steps out of order or repeated"
        raise RunInfoError(f"{path}: {len(found)} of {len(expected)} frames ({first}): the file is "
                           "incomplete (a full disk?); run.json is not written")
    return len(found)


def loop_time(log_path: Path) -> tuple[float, int]:
    """Total LIGGGHTS loop time [s] of all runs in a log and the number of MPI ranks."""
    text = Path(log_path).read_text(errors="replace") if Path(log_path).is_file() else ""
    loops = _LOOP.findall(text)
    return sum(float(t) for t, _ in loops), max((int(n) for _, n in loops), default=0)


def relative_paths(run_dir: Path, params: dict[str, Any], units: dict[str, str],
                   effects: list[str]) -> tuple[dict[str, Any], list[str]]:
    """Path parameters (unit ``path``: OUT, DEPOSIT) relative to the run folder, and the run
    folder in the effect lines as ``.``: run.json stays right when the results are moved.
    A relative value in params.txt is relative to the folder LIGGGHTS ran in, the current one."""
    root = Path(run_dir).resolve()
    out_value = str(params.get("OUT", ""))
    params = dict(params)
    for name, unit in units.items():
        if unit == "path" and isinstance(params.get(name), str) and params[name]:
            params[name] = os.path.relpath(Path(params[name]).resolve(), root)
    if out_value:
        effects = [line.replace(out_value.rstrip("/") + "/", "./") for line in effects]
    return params, effects


def write_run_json(run_dir: Path, scene: dict[str, Any] | None = None,
                   extra: dict[str, Any] | None = None, check_finished: bool = True) -> Path:
    """Write ``run_dir/run.json`` from the deck's ``params.txt`` and ``log.liggghts``.

    Parameters
    ----------
    run_dir : Path
        Folder given to the deck as ``OUT``.
    scene : dict, optional
        The validated scene the run came from.
    extra : dict, optional
        More keys to record (e.g. wall time, command line).
    check_finished : bool
        Refuse a run whose log lacks the deck's final line (tests of the stability check
        switch it off to force a broken run through).

    Returns
    -------
    Path
        The written ``run.json``.
    """
    run_dir = Path(run_dir)
    params, units, effects = parse_params(run_dir / PARAMS)
    params, effects = relative_paths(run_dir, params, units, effects)
    if check_finished:
        require_finished(run_dir, str(params.get("PHASE", "")))
    # a finished run is never resumed: without its key, a later attempt in this folder (a forced
    # rerun, whose run.json Snakemake removes first) starts afresh instead of from a checkpoint
    (run_dir / RESUME_KEY).unlink(missing_ok=True)
    info: dict[str, Any] = {
        "phase": params.get("PHASE"),
        "dt": params.get("dt"),
        "liggghts_version": liggghts_version(_banner_log(run_dir)),
        "git_revision": git_revision(),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "effects": effects,
        "params": params,
        "units": units,
        "files": sorted(p.name for p in run_dir.iterdir() if p.is_file() and p.name != RUN_JSON),
    }
    if check_finished and params.get("PHASE") == "impact":
        info["frames"] = check_complete(run_dir, params)
    info["wall_time_s"], info["mpi_ranks"] = loop_time(run_dir / DECK_LOG)
    info["dump_bytes"] = sum(p.stat().st_size for p in run_dir.glob("*.dump") if p.name != "final.dump")
    if scene is not None:
        info["scene"] = scene
    if extra:
        info.update(extra)
    out = run_dir / RUN_JSON
    atomic_write_text(out, json.dumps(info, indent=2, sort_keys=False) + "\n")
    log.info("wrote %s", out)
    return out


def load_run(run_dir: Path) -> dict[str, Any]:
    """Read ``run_dir/run.json``; a missing file means the run did not complete."""
    path = Path(run_dir) / RUN_JSON
    if not path.is_file():
        raise RunInfoError(f"{path}: missing; the run did not finish (run.json is written last)")
    return json.loads(path.read_text())

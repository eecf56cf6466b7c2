"""File names of a run folder and of a tables folder, written once.

A deck's ``OUT`` folder (``results/<run>/deposit`` or ``results/<run>/impact``) holds what
LIGGGHTS writes and ``run.json``; ``postproc analyse`` writes a tables folder. Every module
that opens one of these files takes its name from here.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

RUN_JSON = "run.json"  #: provenance, written last: its presence marks a complete run
PARAMS = "params.txt"  #: the deck's parameter record (PARAM / EFFECT lines)
DECK_LOG = "log.liggghts"  #: the deck's own LIGGGHTS log (``log ${OUT}/log.liggghts``)
RULE_LOG = "liggghts.log"  #: LIGGGHTS's stdout as the workflow captures it (version banner)
PARTICLES = "particles.dump"
CONTACTS = "contacts.dump"
PROJECTILE = "projectile.txt"
FINAL = "final.dump"
CHECKPOINT_GLOB = "checkpoint.*.restart"
RESUME_KEY = "resume.key"  #: fingerprint of the attempt a checkpoint belongs to (postproc checkpoint)
CHECKPOINT_RE = re.compile(r"^checkpoint\.(\d+)\.restart$")

#: Tables folder.
TABLE_FILES = {"crowns": "crowns.parquet", "sample": "sample.parquet",
               "projectile": "projectile.parquet"}
SUMMARY = "summary.json"


@dataclass(frozen=True)
class RunFolder:
    """Paths of one run folder.

    Attributes
    ----------
    root : Path
        The deck's ``OUT`` folder.
    """

    root: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root))

    @property
    def run_json(self) -> Path:
        return self.root / RUN_JSON

    @property
    def params(self) -> Path:
        return self.root / PARAMS

    @property
    def deck_log(self) -> Path:
        return self.root / DECK_LOG

    @property
    def particles(self) -> Path:
        return self.root / PARTICLES

    @property
    def contacts(self) -> Path:
        return self.root / CONTACTS

    @property
    def projectile(self) -> Path:
        return self.root / PROJECTILE

    @property
    def final(self) -> Path:
        return self.root / FINAL

    def checkpoints(self) -> dict[int, Path]:
        """Step -> checkpoint restart file, for every checkpoint present."""
        found: dict[int, Path] = {}
        for path in self.root.glob(CHECKPOINT_GLOB):
            match = CHECKPOINT_RE.match(path.name)
            if match:
                found[int(match.group(1))] = path
        return dict(sorted(found.items()))


def table_path(tables_dir: Path, table: str) -> Path:
    """Parquet file of ``table`` in a tables folder."""
    return Path(tables_dir) / TABLE_FILES[table]

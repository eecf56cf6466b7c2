"""Generated documents are up to date: the deck README tables and the README sections quoting
docs/ (scripts/gen_deck_docs.py --check, scripts/gen_readme.py --check; nothing is written)."""

from __future__ import annotations

import subprocess
import sys

from conftest import REPO


def test_deck_readme_tables_are_generated_from_the_params() -> None:
    proc = subprocess.run([sys.executable, "scripts/gen_deck_docs.py", "--check"], cwd=REPO,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_readme_sections_are_generated_from_docs() -> None:
    proc = subprocess.run([sys.executable, "scripts/gen_readme.py", "--check"], cwd=REPO,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr

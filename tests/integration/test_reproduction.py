"""scripts/reproduction.py on a real small run: every statement of the paper gets a row with its
criterion, a measurement and a verdict, and the count line adds up."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from conftest import REPO
from postproc.pipeline import analyse

pytestmark = pytest.mark.liggghts


def test_the_report_has_every_statement_with_a_verdict(impacts_12x8, tmp_path):
    analyse(impacts_12x8["friction"], tmp_path / "tables")
    out = tmp_path / "reproduction.md"
    proc = subprocess.run([sys.executable, "scripts/reproduction.py", str(tmp_path / "tables"),
                           "--out", str(out)], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    sys.path.insert(0, str(REPO / "scripts"))
    import reproduction

    text = out.read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| §")]
    assert len(rows) == len(reproduction.CHECKS)
    verdicts = [line.rsplit("|", 2)[-2].strip() for line in rows]
    assert set(verdicts) <= {"holds", "**does not hold**", "not measurable"}
    held = int(re.search(r"(\d+) of (\d+) statements hold", text).group(1))
    assert held == verdicts.count("holds")
    for _, quote, criterion, _ in reproduction.CHECKS:
        assert quote in text and criterion in text

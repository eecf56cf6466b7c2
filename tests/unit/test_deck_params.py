"""Deck parameters are declared once and recorded once: scripts/gen_deck_docs.py check_params.

Every user parameter is ``variable NAME index DEFAULT  # [unit] meaning`` and has exactly one
provenance record ``print "PARAM NAME ${NAME} [unit]" append ${params_file}`` with the same
unit; no PARAM line names a variable that does not exist.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _gen_deck_docs():
    spec = importlib.util.spec_from_file_location("gen_deck_docs", REPO / "scripts" / "gen_deck_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


check_params = _gen_deck_docs().check_params

GOOD = '''# params/toy.lig -- a hand-made params file.
variable RM    index 0.3    # [m] mean particle radius
variable L_RM  index 40     # [Rm] sample length
variable size  equal ${L_RM}*${RM}   # [m] derived, not recorded
print "PARAM RM ${RM} [m]" append ${params_file}
print "PARAM L_RM ${L_RM} [Rm]" append ${params_file}
'''


def _decks(tmp_path: Path, params: str) -> Path:
    decks = tmp_path / "decks"
    (decks / "params").mkdir(parents=True)
    (decks / "params" / "toy.lig").write_text(params)
    return decks


def test_the_real_decks_pass() -> None:
    assert check_params() == []
    proc = subprocess.run([sys.executable, "scripts/gen_deck_docs.py", "--check"], cwd=REPO,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_a_consistent_hand_made_file_passes(tmp_path: Path) -> None:
    assert check_params(_decks(tmp_path, GOOD)) == []


@pytest.mark.parametrize(("edit", "name", "what"), [
    (lambda t: t.replace('print "PARAM L_RM ${L_RM} [Rm]" append ${params_file}\n', ""),
     "L_RM", "no PARAM record line"),
    (lambda t: t.replace("PARAM RM ${RM} [m]", "PARAM RM ${RM} [Rm]"),
     "RM", "declared with unit [m] but recorded with unit [Rm]"),
    (lambda t: t + 'print "PARAM W_RM ${W_RM} [Rm]" append ${params_file}\n',
     "W_RM", "orphan PARAM record"),
    (lambda t: t + 'print "PARAM RM ${RM} [m]" append ${params_file}\n',
     "RM", "2 PARAM record lines"),
    (lambda t: t.replace("# [Rm] sample length", "# sample length"),
     "L_RM", "without a '# [unit] meaning' comment"),
], ids=["missing record", "wrong unit", "orphan record", "two records", "no unit"])
def test_a_drifted_record_fails_naming_file_and_variable(tmp_path: Path, edit, name: str, what: str) -> None:
    problems = check_params(_decks(tmp_path, edit(GOOD)))
    assert problems, "the check passed a drifted params file"
    assert any(p.startswith(f"decks/params/toy.lig: {name}: ") and what in p for p in problems), problems


def test_deck_top_parameters_are_recorded_by_the_deck_or_its_lib_files(tmp_path: Path) -> None:
    decks = _decks(tmp_path, GOOD)
    (decks / "lib").mkdir()
    (decks / "lib" / "begin.lig").write_text('print "PARAM OUT ${OUT} [path]" append ${params_file}\n')
    (decks / "impact.lig").write_text(
        "variable OUT     index out       # [path] output folder\n"
        "variable DEPOSIT index d.restart # [path] restart to read\n"
        "include decks/lib/begin.lig\n"
        'print "PARAM DEPOSITS ${DEPOSIT} [path]" append ${params_file}\n')
    problems = check_params(decks)
    assert not any(": OUT: " in p for p in problems), problems
    assert any(p.startswith("decks/impact.lig: DEPOSIT: no PARAM record line") for p in problems), problems
    assert any(p.startswith("decks/impact.lig: DEPOSITS: ") and "orphan" in p for p in problems), problems

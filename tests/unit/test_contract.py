"""postproc/io/contract.py: the decks' dump and print lines follow the column contract; every deck
parameter is printed and documented. (Real dump headers: integration/test_decks.py.)"""

from __future__ import annotations

import re
from pathlib import Path

from conftest import REPO
from postproc.io import contract


def _dump_line_columns(deck: Path, dump_id: str) -> list[str]:
    text = deck.read_text().replace("&\n", " ")
    line = next(l for l in text.splitlines() if l.strip().startswith("dump ") and dump_id in l)
    tokens = line.split()
    # dump ID group style N file columns...
    return tokens[tokens.index(dump_id) + 5:] if tokens[1] == dump_id else []


def test_particle_dump_line_follows_the_contract() -> None:
    cols = _dump_line_columns(REPO / "decks/outputs/particles.lig", "dump_particles")
    assert cols == contract.headers(contract.PARTICLE_COLUMNS)


def test_contact_dump_line_follows_the_contract() -> None:
    cols = _dump_line_columns(REPO / "decks/outputs/contacts.lig", "dump_contacts")
    assert cols == contract.headers(contract.CONTACT_COLUMNS)


def test_projectile_print_follows_the_contract() -> None:
    text = (REPO / "decks/outputs/projectile.lig").read_text()
    title = re.search(r'title "# ([^"]+)"', text).group(1).split()
    assert title == contract.headers(contract.PROJECTILE_COLUMNS)


def test_every_deck_parameter_is_printed_and_documented() -> None:
    readme = (REPO / "decks/README.md").read_text()
    for path in sorted((REPO / "decks/params").glob("*.lig")):
        text = path.read_text()
        names = re.findall(r"^variable\s+([A-Z][A-Z0-9_]*)\s+index\s+\S+\s+#\s*\[[^\]]*\]", text, re.M)
        assert names, path
        for name in names:
            assert f'print "PARAM {name} ${{{name}}}' in text, f"{path.name}: {name} is not printed"
            assert f"`{name}`" in readme, f"decks/README.md does not document {name}"

"""Regenerate the variable tables of decks/README.md from decks/params/*.lig.

    python scripts/gen_deck_docs.py          rewrite the tables in place
    python scripts/gen_deck_docs.py --check  exit 1 if the README is out of date (tests use it)
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
README = REPO / "decks" / "README.md"
BEGIN, END = "<!-- BEGIN VARIABLES (scripts/gen_deck_docs.py) -->", "<!-- END VARIABLES -->"
VARIABLE = re.compile(r"^variable\s+([A-Z][A-Z0-9_]*)\s+index\s+(\S+)\s+#\s*\[([^\]]*)\]\s*(.*)$", re.M)


def tables() -> str:
    """Markdown tables, one per params file, of every user-facing variable."""
    parts = []
    for path in sorted((REPO / "decks" / "params").glob("*.lig")):
        title = path.read_text().splitlines()[0].lstrip("# ").strip()
        rows = [f"| `{n}` | {d} | {u} | {m.strip()} |" for n, d, u, m in VARIABLE.findall(path.read_text())]
        parts.append(f"**{title}**\n\n| variable | default | unit | meaning |\n|---|---|---|---|\n" + "\n".join(rows))
    return "\n\n".join(parts)


def render(text: str) -> str:
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{tables()}\n{END}{tail}"


def main() -> int:
    text = README.read_text()
    new = render(text)
    if "--check" in sys.argv:
        if new != text:
            print("decks/README.md is out of date: run python scripts/gen_deck_docs.py", file=sys.stderr)
            return 1
        return 0
    README.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Fill the generated sections of README.md from docs/*.md and the tables section of
postproc/README.md from the analysis registry (never edit them by hand).

A section is ``<!-- BEGIN docs/NAME.md -->`` ... ``<!-- END docs/NAME.md -->``; its body is
replaced by the current text of docs/NAME.md (or a note that it has not been generated).

    .venv/bin/python scripts/gen_readme.py [--check]
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SECTION = re.compile(r"(<!-- BEGIN (docs/[\w.-]+) -->\n)(.*?)(<!-- END \2 -->)", re.S)


def render(text: str) -> str:
    def body(match: re.Match) -> str:
        path = REPO / match.group(2)
        missing = f"*{match.group(2)} not generated yet.*\n"
        content = path.read_text().rstrip() + "\n" if path.is_file() else missing
        return f"{match.group(1)}{content}{match.group(4)}"

    return SECTION.sub(body, text)


TABLES = re.compile(r"(<!-- BEGIN TABLES [^\n]*-->\n)(.*?)(<!-- END TABLES -->)", re.S)


def render_tables(text: str) -> str:
    """postproc/README.md: the tables section from the analysis registry's declarations."""
    from postproc.tables import markdown_docs

    return TABLES.sub(lambda m: f"{m.group(1)}{markdown_docs()}{m.group(3)}", text)


def main() -> int:
    stale = []
    for path, fill in ((REPO / "README.md", render), (REPO / "postproc" / "README.md", render_tables)):
        text = path.read_text()
        new = fill(text)
        if new != text:
            stale.append(path.relative_to(REPO))
            if "--check" not in sys.argv:
                path.write_text(new)
    if stale and "--check" in sys.argv:
        print(f"generated sections of {', '.join(map(str, stale))} are out of date: run "
              "scripts/gen_readme.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Fill the generated sections of README.md from docs/*.md (never edit them by hand).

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


def main() -> int:
    readme = REPO / "README.md"
    text = readme.read_text()
    new = render(text)
    if "--check" in sys.argv:
        if new != text:
            print("README.md generated sections are out of date: run scripts/gen_readme.py", file=sys.stderr)
            return 1
        return 0
    readme.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())

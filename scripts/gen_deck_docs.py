"""Regenerate the variable tables of decks/README.md from decks/params/*.lig, and check the records.

    python scripts/gen_deck_docs.py          rewrite the tables in place
    python scripts/gen_deck_docs.py --check  exit 1 if the README is out of date or a parameter
                                             and its PARAM record line disagree (tests use it)

Every user parameter is declared once, ``variable NAME index DEFAULT  # [unit] meaning``, and
recorded for provenance by ``print "PARAM NAME ${NAME} [unit]" append ${params_file}``.
``check_params`` finds the ways the two drift apart (see its docstring).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DECKS = REPO / "decks"
README = DECKS / "README.md"
BEGIN, END = "<!-- BEGIN VARIABLES (scripts/gen_deck_docs.py) -->", "<!-- END VARIABLES -->"
VARIABLE = re.compile(r"^variable\s+([A-Z][A-Z0-9_]*)\s+index\s+(\S+)\s+#\s*\[([^\]]*)\]\s*(.*)$", re.M)
#: any `index` declaration, with its `# [unit]` comment when there is one
INDEX = re.compile(r"^[ \t]*variable\s+(\w+)\s+index\b[^#\n]*(?:#\s*\[([^\]]*)\])?", re.M)
#: a provenance record `print "PARAM NAME VALUE [unit]" ...` (also inside an `if` command)
RECORD = re.compile(r"""print\s+["']PARAM\s+(\S+)\s+(.*?)\s*\[([^\]]*)\]["']""")
#: every variable a deck file declares, whatever its style (also inside an `if` command)
DECLARED = re.compile(r"\bvariable\s+(\w+)\s+(?:index|string|equal|atom|loop|format|getenv|file|"
                      r"atomfile|world|universe|uloop|internal|python)\b")
#: a literal include of a lib/ file by a deck (switch includes `decks/${fx_...}.lig` hold no records)
LIB_INCLUDE = re.compile(r"^[ \t]*include\s+decks/(lib/\w+\.lig)\s*$", re.M)


def tables() -> str:
    """Markdown tables, one per params file, of every user-facing variable."""
    parts = []
    for path in sorted((REPO / "decks" / "params").glob("*.lig")):
        title = path.read_text().splitlines()[0].lstrip("# ").strip()
        rows = [f"| `{n}` | {d} | {u} | {m.strip()} |" for n, d, u, m in VARIABLE.findall(path.read_text())]
        head = "| variable | default | unit | meaning |\n|---|---|---|---|\n"
        parts.append(f"**{title}**\n\n{head}" + "\n".join(rows))
    return "\n\n".join(parts)


def render(text: str) -> str:
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{tables()}\n{END}{tail}"


def _records(path: Path) -> list[tuple[str, str, str, int]]:
    """(name, value, unit, line number) of every PARAM record line of a file (comments skipped)."""
    out = []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if line.lstrip().startswith("#"):
            continue
        out += [(n, v, u, number) for n, v, u in RECORD.findall(line)]
    return out


def _show(path: Path, root: Path) -> str:
    try:
        return path.relative_to(root).as_posix()
    except ValueError:
        return str(path)


def check_params(decks: Path = DECKS, deck_files: tuple[str, ...] = ("deposit.lig", "impact.lig"),
                 root: Path | None = None) -> list[str]:
    """Problems between the parameter declarations and their PARAM record lines; [] if none.

    Checked: every ``index`` variable of ``decks/params/*.lig`` and of the decks ``deck_files``
    (both relative to ``decks``; a missing one is skipped) has a ``# [unit]`` comment and exactly
    one record ``PARAM NAME ${NAME} [unit]`` with the same unit -- in its own file for a params
    file, in the deck or a ``lib/`` file the deck includes (``lib/begin.lig`` records ``OUT``)
    for a deck. A params file records only its own parameters, and no PARAM line of any
    ``decks/**/*.lig`` names (as NAME or as its ``${value}``) a variable no deck file declares.
    Each message reads ``FILE: NAME: what is wrong``; ``root`` shortens the paths (default:
    the parent of ``decks``).
    """
    root = decks.parent if root is None else root
    problems: list[str] = []
    every = sorted(decks.rglob("*.lig"))
    declared = {name for path in every for name in DECLARED.findall(path.read_text())}

    def check_unit(owner: Path, name: str, unit: str | None, records: list, where: str) -> None:
        mine = [r for r in records if r[1][0] == name]
        show = _show(owner, root)
        if unit is None:
            problems.append(f"{show}: {name}: declared without a '# [unit] meaning' comment")
        if not mine:
            problems.append(f'{show}: {name}: no PARAM record line (expected print "PARAM {name} '
                            f'${{{name}}} [{unit or "unit"}]" append ${{params_file}} in {where})')
            return
        if len(mine) > 1:
            lines = ", ".join(f"{_show(p, root)}:{r[3]}" for p, r in mine)
            problems.append(f"{show}: {name}: {len(mine)} PARAM record lines ({lines}); expected exactly one")
        for path, (_, value, rec_unit, number) in mine:
            at = f"{_show(path, root)}:{number}"
            if value != f"${{{name}}}":
                problems.append(f"{show}: {name}: the PARAM record at {at} prints {value}, not ${{{name}}}")
            if unit is not None and rec_unit != unit:
                problems.append(f"{show}: {name}: declared with unit [{unit}] but recorded with "
                                f"unit [{rec_unit}] at {at}")

    for path in sorted((decks / "params").glob("*.lig")):
        params = {n: (u or None) for n, u in INDEX.findall(path.read_text())}
        records = [(path, r) for r in _records(path)]
        for name, unit in params.items():
            check_unit(path, name, unit, records, "this file")
        for _, (name, _value, _unit, number) in records:
            if name not in params:
                what = ("no deck file declares it" if name not in declared
                        else "it is not an index variable of this file")
                problems.append(f"{_show(path, root)}: {name}: orphan PARAM record at line {number}: {what}")

    for deck in deck_files:
        path = decks / deck
        if not path.exists():
            continue
        text = path.read_text()
        sources = [path] + [decks / lib for lib in LIB_INCLUDE.findall(text) if (decks / lib).exists()]
        records = [(src, r) for src in sources for r in _records(src)]
        for name, unit in INDEX.findall(text):
            check_unit(path, name, unit or None, records, f"{deck} or a lib/ file it includes")

    for path in every:
        if path.parent == decks / "params":
            continue  # its records are of its own index variables: checked above
        for name, value, _unit, number in _records(path):
            # NAME is a variable when it prints itself or is UPPERCASE (the parameters' convention);
            # a derived value may carry a record name of its own (PARAM p_x0 ${px})
            named = [name] if value == f"${{{name}}}" or re.fullmatch(r"[A-Z][A-Z0-9_]*", name) else []
            named += [v for v in re.findall(r"\$\{(\w+)\}", value) if v not in named]
            for var in named:
                if var not in declared:
                    problems.append(f"{_show(path, root)}: {var}: the PARAM record at line {number} names a "
                                    f"variable that no deck file declares (orphan record)")
    return list(dict.fromkeys(problems))


def main() -> int:
    text = README.read_text()
    new = render(text)
    if "--check" in sys.argv:
        status = 0
        if new != text:
            print("decks/README.md is out of date: run python scripts/gen_deck_docs.py", file=sys.stderr)
            status = 1
        for problem in check_params():
            print(problem, file=sys.stderr)
            status = 1
        return status
    README.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())

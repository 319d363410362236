"""Write the benchmark tables of ``benchmarks/results.json`` into README.md and the docs.

Each table sits between ``<!-- results.json: KEY -->`` and ``<!-- end -->`` in one of
:data:`FILES`, where KEY names a list of markdown lines in results.json (``table``,
``ideal_table``, ``command_table``). This script replaces what is between the markers;
``--check`` only reports whether every file is current (``tests/test_readme_tables.py``
runs that).

Usage:  python benchmarks/readme_tables.py [--check]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- results\.json: (\w+) -->\n)(.*?)(<!-- end -->)", re.S)
FILES = ("README.md", "docs/performance.md", "docs/ideal_plant.md")
"""The files, relative to the repository's root, whose marked tables come from results.json."""


def render(readme: str, results: dict) -> str:
    """``readme`` with every marked block replaced by its table from ``results``."""

    def table(match: re.Match) -> str:
        key = match.group(2)
        if key not in results:
            raise KeyError(f"a document asks for {key!r}, which results.json lacks")
        return match.group(1) + "\n".join(results[key]) + "\n" + match.group(4)

    return BLOCK.sub(table, readme)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check the files are current")
    args = parser.parse_args()
    results = json.loads((ROOT / "benchmarks" / "results.json").read_text())
    stale = []
    for name in FILES:
        path = ROOT / name
        text = path.read_text()
        new = render(text, results)
        if new == text:
            continue
        stale.append(name)
        if not args.check:
            path.write_text(new)
            print(f"{name}: {len(BLOCK.findall(new))} tables from benchmarks/results.json")
    if args.check and stale:
        print(f"{', '.join(stale)}: tables differ from benchmarks/results.json", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Write the benchmark tables of ``benchmarks/results.json`` into README.md.

Each table in README.md sits between ``<!-- results.json: KEY -->`` and ``<!-- end -->``,
where KEY names a list of markdown lines in results.json (``table``, ``ideal_table``,
``command_table``). This script replaces what is between the markers; ``--check`` only
reports whether README.md is current (``tests/test_readme_tables.py`` runs that).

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


def render(readme: str, results: dict) -> str:
    """``readme`` with every marked block replaced by its table from ``results``."""

    def table(match: re.Match) -> str:
        key = match.group(2)
        if key not in results:
            raise KeyError(f"README.md asks for {key!r}, which results.json lacks")
        return match.group(1) + "\n".join(results[key]) + "\n" + match.group(4)

    return BLOCK.sub(table, readme)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check README.md is current")
    args = parser.parse_args()
    readme = (ROOT / "README.md").read_text()
    new = render(readme, json.loads((ROOT / "benchmarks" / "results.json").read_text()))
    if args.check:
        if new != readme:
            print("README.md's tables differ from benchmarks/results.json", file=sys.stderr)
            return 1
        return 0
    (ROOT / "README.md").write_text(new)
    print(f"README.md: {len(BLOCK.findall(new))} tables from benchmarks/results.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""README.md's benchmark tables are the ones in benchmarks/results.json, not hand-edited."""

from __future__ import annotations

import json

from benchmarks.readme_tables import BLOCK, ROOT, render


def test_readme_tables_are_generated_from_results_json():
    readme = (ROOT / "README.md").read_text()
    keys = [m.group(2) for m in BLOCK.finditer(readme)]
    assert {"table", "ideal_table", "command_table"} <= set(keys), keys
    results = json.loads((ROOT / "benchmarks" / "results.json").read_text())
    assert render(readme, results) == readme, "run: python benchmarks/readme_tables.py"

"""The benchmark tables of README.md and the docs are the ones in benchmarks/results.json,
not hand-edited."""

from __future__ import annotations

import json

from benchmarks.readme_tables import BLOCK, FILES, ROOT, render


def test_tables_are_generated_from_results_json():
    results = json.loads((ROOT / "benchmarks" / "results.json").read_text())
    keys = {}
    for name in FILES:
        text = (ROOT / name).read_text()
        keys[name] = {m.group(2) for m in BLOCK.finditer(text)}
        assert render(text, results) == text, f"{name}: run python benchmarks/readme_tables.py"
    assert {"table", "ideal_table", "command_table"} <= keys["README.md"], keys
    assert {"table"} <= keys["docs/performance.md"], keys
    assert {"ideal_table"} <= keys["docs/ideal_plant.md"], keys

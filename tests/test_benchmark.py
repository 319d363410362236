"""The throughput benchmark runs and reports its table (numbers are reported, not asserted)."""

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "throughput.py"


def test_benchmark_script_runs(tmp_path):
    out = tmp_path / "bench.json"
    # What --no-ideal does not measure, it keeps (and other benchmarks' keys too).
    kept = {"ideal": [{"scenario": "x"}], "ideal_table": ["| x |"], "command": {"a": 1}}
    out.write_text(json.dumps(kept))
    proc = subprocess.run(
        [
            sys.executable,
            str(SCRIPT),
            "--quick",
            "--robots",
            "5",
            "20",
            "--no-ideal",
            "--repeat",
            "1",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    assert "| robots |" in proc.stdout
    written = json.loads(out.read_text())
    assert all(written[k] == v for k, v in kept.items()), written.keys()
    rows = written["mujoco"]
    assert [r["robots"] for r in rows] == [5, 20]
    for r in rows:
        shares = r["physics_share"] + r["controller_share"] + r["logging_share"] + r["other_share"]
        assert abs(shares - 1) < 1e-9 and r["throughput"] > 0 and r["bare_throughput"] > 0

"""The throughput benchmark runs and reports its table (timings are reported, not asserted),
and its bare side replays exactly the physics the closed loop ran."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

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
        # The replay ran the closed loop's physics exactly (timed and reference paths).
        assert r["replay_qpos_max_diff"] == 0 and r["closed_loop_qpos_max_diff"] == 0, r
        assert "replay_note" not in r and "reference_overhead_cpu" in r


def test_replay_check_sees_a_one_period_shift():
    """The replay ends exactly where the closed loop ends, and the check would see the
    controls replayed one period early (the initial hold skipped)."""
    from benchmarks.throughput import (
        BareReplay,
        _plant,
        applied_controls,
        interleaved,
        mujoco_scenario,
    )
    from coopmj.scenario import build, load_scenario

    setup = build(load_scenario(mujoco_scenario(5, 0.3)))
    applied = applied_controls(setup)
    assert len(applied.ctrl) == 30 and np.any(applied.ctrl[0] != applied.ctrl[1])
    run = interleaved(setup, applied)
    assert run["replay_qpos_max_diff"] == 0 and run["closed_loop_qpos_max_diff"] == 0
    exact = BareReplay(setup, applied, _plant(setup))
    exact.to(len(applied.ctrl))
    assert exact.qpos_max_diff(applied.qpos) == 0
    applied.ctrl[:] = np.vstack([applied.ctrl[1:], applied.ctrl[-1:]])  # one period early
    shifted = BareReplay(setup, applied, _plant(setup))
    shifted.to(len(applied.ctrl))
    assert shifted.qpos_max_diff(applied.qpos) > 1e-6

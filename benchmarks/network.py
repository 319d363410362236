"""What the network model (docs/network.md) costs on the main job.

A run with a network model takes the MuJoCo plant's compiled blocks, with the network's
random inputs drawn in numpy ahead of each block and the delivery, the law on the held
values and the faults in the compiled loop. This times, in one process and taking turns
(a shared host's speed drifts between runs minutes apart), the runner's loop
(:func:`coopmj.sim.runner.simulate`, its ``wall_time_s``) on:

- ``fused``: scenarios/mujoco_circle.yaml as shipped (compiled blocks, physics included);
- ``step``: the same on the step-by-step path without a network (``fused: False``), which
  separates the cost of leaving the compiled blocks from the cost of the messages;
- ``network``: the same with a perfect network (zero per-link delays: the same run to
  rounding, tests/test_network.py);
- ``lossy``: scenarios/mujoco_lossy.yaml (20 % loss, 50 ms jitter, link failures).

Usage:  python benchmarks/network.py [--duration 20] [--repeat 3] [--out results.json]
(with --out, the table is stored under ``network`` in that file, other keys kept).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
from pathlib import Path

from coopmj.scenario import build, load_scenario
from coopmj.sim.loop import build_controller, make_plant
from coopmj.sim.runner import simulate

ROOT = Path(__file__).resolve().parents[1]


def _setups(duration: float) -> dict:
    circle = ROOT / "scenarios" / "mujoco_circle.yaml"
    over = [f"duration={duration}", f"expect.after={duration / 2}"]
    base = build(load_scenario(circle, over))
    perfect = build(load_scenario(circle, [*over, "graph.delays=[[0, 1, 0.0]]"]))
    lossy = build(load_scenario(ROOT / "scenarios" / "mujoco_lossy.yaml", over))
    return {
        "fused": (base, True),
        "step": (base, False),
        "network": (perfect, True),
        "lossy": (lossy, True),
    }


def _run(setup, fused: bool) -> float:
    cfg = setup.plant if fused else dataclasses.replace(setup.plant, fused=False)
    controller = build_controller(setup)
    from coopmj.plants.mujoco_plant import MujocoPlant

    plant = MujocoPlant(cfg, setup.initial, controller)
    return simulate(setup, plant=plant, progress=False).metrics["wall_time_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    setups = _setups(args.duration)
    for setup, fused in setups.values():  # compile every kernel before timing
        make_plant(setup, build_controller(setup))
        _run(
            build(load_scenario(ROOT / "scenarios" / "mujoco_circle.yaml", ["duration=0.1"])), fused
        )
    walls: dict[str, list[float]] = {k: [] for k in setups}
    for _ in range(args.repeat):  # taking turns: each round sees the same machine
        for name, (setup, fused) in setups.items():
            walls[name].append(_run(setup, fused))
    fused = statistics.median(walls["fused"])
    rows = []
    for name, w in walls.items():
        wall = statistics.median(w)
        rows.append(
            {
                "path": name,
                "wall_s": wall,
                "real_time_factor": args.duration / wall,
                "vs_fused": wall / fused,
            }
        )
    lines = [
        f"main job, {args.duration:g} s simulated, median of {args.repeat}:",
        "",
        "| path | loop wall [s] | real-time factor | wall / fused |",
        "|---|---|---|---|",
    ]
    lines += [
        f"| {r['path']} | {r['wall_s']:.2f} | {r['real_time_factor']:.1f} | {r['vs_fused']:.2f} |"
        for r in rows
    ]
    print("\n".join(lines))
    if args.out:
        path = Path(args.out)
        data = json.loads(path.read_text()) if path.exists() else {}
        data["network"] = {"duration": args.duration, "repeat": args.repeat, "rows": rows}
        path.write_text(json.dumps(data, indent=1) + "\n")


if __name__ == "__main__":
    main()

"""The off-screen renderer's frame rate on this machine: ``coopmj render`` of
scenarios/mujoco_circle.yaml at the default size (640x480, 30 fps, follow camera).

Two numbers, each in a fresh process with ``MUJOCO_GL`` as set (default egl):

- ``draw``: frames per second of :meth:`FrameRenderer.draw` alone (scene update, overlays,
  GL render and read-back, the clock), over ``--frames`` frames of a posed scene, with the
  default multisampling and without it (``samples=0``), side by side in one process;
- ``render``: frames per second of the whole :func:`coopmj.viz.render.render` of the first
  ``--seconds`` simulated seconds (simulation, drawing and MP4 encoding), the same
  simulation alone beside it, and the minutes a 60 s video would take at that rate.

Wall times depend on what else the host runs (the load average is recorded with them);
process CPU time (all threads: llvmpipe renders on several) depends less on it.

Results go into ``benchmarks/results.json`` under ``render`` (other keys are kept).

Usage:  python benchmarks/render.py [--out benchmarks/results.json] [--frames 60] [--seconds 10]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

SCENARIO = "scenarios/mujoco_circle.yaml"

_DRAW = """
import json, sys, time
from coopmj.scenario import build, load_scenario
from coopmj.viz.overlays import PoseScene
from coopmj.viz.render import FrameRenderer
setup = build(load_scenario(sys.argv[1]))
frames, out = int(sys.argv[2]), {}
for samples in (8, 0, 8):  # the default twice: the first one warms the GL up
    r = FrameRenderer(setup, PoseScene(setup), 640, 480, "follow", samples=samples)
    got = r._renderer._mjr_context.offSamples
    r.draw(0.0, setup.pose0)
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(frames):
        r.draw(k / 30, setup.pose0)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    out[f"samples_{got}"] = {"fps": frames / wall, "frames_per_cpu_s": frames / cpu}
    r.close()
print(json.dumps(out))
"""

_RENDER = """
import json, sys, time, tempfile, os
from coopmj.scenario import build, load_scenario
from coopmj.sim.runner import simulate
from coopmj.viz.render import render
setup = build(load_scenario(sys.argv[1], [f"duration={sys.argv[2]}"]))
simulate(setup, progress=False)  # compiles or loads the kernels
t0 = time.perf_counter()
simulate(setup, progress=False)
sim = time.perf_counter() - t0
with tempfile.TemporaryDirectory() as tmp:
    t0, c0 = time.perf_counter(), time.process_time()
    result = render(setup, os.path.join(tmp, "v.mp4"), progress=False)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({"frames": result.frames, "wall_s": wall, "cpu_s": cpu, "simulate_s": sim}))
"""


def _python(code: str, *args: str) -> dict:
    env = dict(os.environ)
    env.setdefault("MUJOCO_GL", "egl")
    done = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, env=env, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="benchmarks/results.json")
    p.add_argument("--frames", type=int, default=60)
    p.add_argument("--seconds", type=float, default=10.0)
    args = p.parse_args()
    draw = _python(_DRAW, SCENARIO, str(args.frames))
    whole = _python(_RENDER, SCENARIO, str(args.seconds))
    fps = whole["frames"] / whole["wall_s"]
    result = {
        "gl": os.environ.get("MUJOCO_GL", "egl"),
        "draw_fps": draw,
        "render_fps": fps,
        "render_frames": whole["frames"],
        "render_wall_s": whole["wall_s"],
        "render_cpu_s": whole["cpu_s"],  # all threads (llvmpipe renders on several)
        "simulate_only_s": whole["simulate_s"],
        "load_average_1min": os.getloadavg()[0],
        "minutes_per_60s_video": 60 * 30 / fps / 60,
    }
    print(json.dumps(result, indent=2))
    path = Path(args.out)
    data = json.loads(path.read_text()) if path.is_file() else {}
    data["render"] = result
    path.write_text(json.dumps(data, indent=2) + "\n")


if __name__ == "__main__":
    main()

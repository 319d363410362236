"""The live viewer's pacing: simulated seconds per wall second at a speed setting.

The viewer's loop (:meth:`coopmj.viz.viewer.Viewer.run`) runs in a thread on a scenario,
without a browser (no client: the loop does the same work, the scene updates reach nobody),
playing from the start. After ``--warmup`` wall seconds (kernels compiled, first frames
sent), the simulated time advanced over ``--seconds`` of wall time is read twice and
divided: 1.00 is real time at speed 1. Each run reports the ratio over the speed asked; a
plant slower than the speed asks for shows below 1 (the loop drops the backlog rather than
race), so the light scenario is the one whose figure says whether pacing is right.

Usage:  python benchmarks/viewer_pacing.py [SCENARIO.yaml ...] [--speed 1 5]
        [--seconds 10] [--warmup 2]
"""

from __future__ import annotations

import argparse
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = [ROOT / "scenarios" / "mujoco_circle.yaml"]


def measure(path: Path, speed: float, seconds: float, warmup: float) -> tuple[float, float]:
    """(simulated seconds advanced, wall seconds) over ``seconds`` of playing at ``speed``."""
    import viser

    from coopmj.scenario import build, load_scenario
    from coopmj.viz.viewer import LiveSource, Viewer, ViewerCommand

    setup = build(load_scenario(path))
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    viewer = Viewer(server, LiveSource(setup), path.stem)
    stop = threading.Event()
    loop = threading.Thread(target=viewer.run, args=(stop,), daemon=True)
    try:
        loop.start()
        viewer.commands.put((ViewerCommand.SPEED, speed))
        viewer.commands.put((ViewerCommand.TOGGLE, None))
        time.sleep(warmup)
        w0, s0 = time.perf_counter(), viewer.src.time
        time.sleep(seconds)
        w1, s1 = time.perf_counter(), viewer.src.time
    finally:
        stop.set()
        loop.join(timeout=10)
        server.stop()
    if s1 >= setup.scenario.duration - 1e-9:
        raise SystemExit(f"{path.name}: the run ended while measuring; use fewer --seconds")
    return s1 - s0, w1 - w0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", type=Path, default=DEFAULT)
    ap.add_argument("--speed", type=float, nargs="+", default=[1.0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--warmup", type=float, default=2.0)
    args = ap.parse_args(argv)
    print(f"{'scenario':<28} {'speed':>6} {'sim [s]':>8} {'wall [s]':>9} {'ratio/speed':>12}")
    for path in args.scenarios:
        for speed in args.speed:
            sim, wall = measure(path, speed, args.seconds, args.warmup)
            ratio = sim / wall / speed
            print(f"{path.name:<28} {speed:>6g} {sim:>8.3f} {wall:>9.3f} {ratio:>12.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Closed-loop throughput against bare ``mj_step`` of the same compiled model.

One process, one run: for 5, 20, 100 and 500 robots (ring graph) at the default rates
(physics 2 ms, control 10 ms, record 20 ms), plus a denser graph, it measures simulated
seconds per wall second and where the time goes. The ideal plant is measured apart
(:func:`ideal_plant`): the compiled integrator against scipy's, on paper_fig3.yaml and
paper_fig3_delays.yaml.
Bare stepping replays the torques the closed loop applied, so both do the same physics.

The closed loop runs as the runner runs it: whole blocks of control periods, physics
included and samples taken, in one compiled call per block of 256 control instants
(``kernels.mujoco_loop.run_periods``, which calls ``mj_step`` through MuJoCo's C API). The reference path, one ``mj_step`` call from
Python per period (``compiled_physics: False``), is timed the same way beside it (its own
bare replay interleaved) unless ``--no-reference``.

Where the time goes is timed on the reference path's pieces, since a compiled block cannot
be split by timers:

- physics: inside ``mj_step``;
- controller: the one compiled call per control period between physics calls
  (``kernels.mujoco_loop.control_period``: state read-out, contact and warning checks, laws
  (13)-(14) and (18)-(19), the estimate update, the torque limit);
- logging: taking snapshots and recording them (the derived series -- errors, Lyapunov
  functions -- and the metrics are computed once at the end and counted in "other");
- other: the rest of the loop (Python between those calls, the reference in blocks).

Throughput comes from uninstrumented runs of the runner's own loop
(:func:`coopmj.sim.runner.simulate` on a plant handed to it); the shares from one more run of
the same (deterministic) scenario, stepped period by period through the plant's public
pieces (``step_physics``, ``end_period``, ``snapshot``) with each timed by ``perf_counter``. In each timed run
the closed loop and the bare replay take turns every 0.5 s simulated, or every block on the
compiled path (:func:`interleaved`),
so that both see the same machine: on a shared 2-core host, separate runs minutes apart
differed by up to 40 % in speed, which swamped the overhead being measured. Over
``--repeat`` runs (7) the table gives the median throughputs and the median, and range, of
each run's overhead (closed-loop wall / bare wall - 1); the median overhead is close to,
not exactly, the ratio of the median throughputs.
Usage:  python benchmarks/throughput.py [--out results.json] [--quick] [--robots 5 20 ...]
        [--no-ideal | --no-mujoco] [--repeat 7]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import time
from pathlib import Path

import mujoco
import numpy as np

from coopmj.plants.config import MujocoPlantCfg
from coopmj.plants.mujoco_plant import MujocoPlant
from coopmj.resources import scenarios_dir
from coopmj.scenario import Setup, build, load_scenario
from coopmj.scenario.loader import read_mapping
from coopmj.sim.loop import build_controller, make_plant
from coopmj.sim.recorder import Recorder
from coopmj.sim.runner import record_times, simulate


def _plant(setup: Setup, compiled_physics: bool = True) -> MujocoPlant:
    if not compiled_physics:
        assert isinstance(setup.plant, MujocoPlantCfg)
        cfg = dataclasses.replace(setup.plant, compiled_physics=False)
        return MujocoPlant(cfg, setup.initial, build_controller(setup))
    plant = make_plant(setup, build_controller(setup))
    assert isinstance(plant, MujocoPlant) and plant.compiled_physics
    return plant


def _grid_offsets(n: int, spacing: float) -> list[list[float]]:
    side = int(np.ceil(np.sqrt(n)))
    k = np.arange(n)
    return (np.column_stack([k % side, k // side]) * spacing).tolist()


def mujoco_scenario(n: int, duration: float, neighbours: int = 1) -> dict:
    data = read_mapping(scenarios_dir() / "mujoco_circle.yaml")
    data.update(name=f"bench-{n}", duration=duration)
    data.pop("expect", None)
    data["robots"]["count"] = n
    data["robots"]["initial"] = {
        "position_spread": 0.05,
        "heading_spread": 0.02,
        "velocity": "reference",
    }
    data["formation"] = {"shape": "custom", "offsets": _grid_offsets(n, 1.0)}
    if neighbours == 1:
        data["graph"] = {"topology": "ring", "weight": 0.1}
    else:  # each robot linked to the next `neighbours` robots around a ring: E = n * neighbours
        edges = [[i, (i + d) % n, 0.1] for i in range(n) for d in range(1, neighbours + 1)]
        data["graph"] = {"topology": "custom", "edges": edges}
    return data


def interleaved(
    setup: Setup, controls: list, chunk: float = 0.5, compiled_physics: bool = True
) -> tuple[float, float]:
    """Wall seconds of the closed loop (``compiled_physics``: as the runner runs it; False:
    the reference path) and of bare ``mj_step``, measured in one run, taking turns every
    ``chunk`` simulated seconds so that both see the same machine.

    The bare side replays the control vectors the closed loop applied (``controls``, from
    :func:`shares`) on a second copy of the same compiled model and initial state, so the
    physics does the same work (same motion, same contacts) without the controller. Its
    turns run between the runner's blocks of samples (or from its ``on_sample`` hook, on
    the reference path), are timed apart and taken out of the closed loop's wall time; the closed loop comes back to a colder cache after each, so if
    anything its share is overstated."""
    plant, bare = _plant(setup, compiled_physics), _plant(setup)
    model, data = bare.model, bare.data
    per_chunk = max(1, round(chunk / setup.scenario.control_dt))
    replayed, bare_wall = 0, 0.0

    def replay(upto: int) -> None:
        nonlocal replayed, bare_wall
        start = time.perf_counter()
        for ctrl, nstep in controls[replayed:upto]:
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data, nstep=nstep)
        bare_wall += time.perf_counter() - start
        replayed = upto

    def take_turns() -> None:
        if plant.periods >= replayed + per_chunk:
            replay(plant.periods)

    if compiled_physics:
        # The runner takes the samples in blocks (plant.samples, one per block of
        # references): the bare turns run between blocks, from a wrapper of that method.
        blocks = plant.samples

        def samples_with_turns(times):
            for block in blocks(times):
                yield block
                take_turns()

        setattr(plant, "samples", samples_with_turns)  # noqa: B010 (a method replaced)
        start = time.perf_counter()
        simulate(setup, plant=plant, progress=False)
    else:  # the hook keeps the runner on its snapshot-per-sample loop
        start = time.perf_counter()
        simulate(setup, plant=plant, progress=False, on_sample=lambda snap: take_turns())
    wall = time.perf_counter() - start - bare_wall
    replay(len(controls))  # the last turn, after the closed loop's clock stopped
    assert plant.periods == len(controls), "the replay must cover the whole run"
    return wall, bare_wall


def shares(setup: Setup) -> dict:
    """Where the time goes, from a run stepped through the plant's public pieces with each
    timed (the timers slow the loop, so its wall time is not the throughput); also the
    applied controls, for the bare replay."""
    plant = _plant(setup, compiled_physics=False)
    times = record_times(setup)
    recorder = Recorder.for_run(setup, plant, len(times))
    physics = control = logging = 0.0
    controls = []
    clock = time.perf_counter
    start = clock()
    for t in times:
        periods = round(t / setup.scenario.control_dt)
        while plant.periods < periods:
            t0 = clock()
            plant.step_physics()
            t1 = clock()
            plant.end_period()
            t2 = clock()
            physics, control = physics + (t1 - t0), control + (t2 - t1)
            controls.append((plant.data.ctrl.copy(), plant.substeps))
        t3 = clock()
        recorder.add(plant.snapshot())
        logging += clock() - t3
    recorder.timeseries()  # the derived series, as the runner computes them
    timed_wall = clock() - start
    return {
        "physics_share": physics / timed_wall,
        "controller_share": control / timed_wall,
        "logging_share": logging / timed_wall,
        "other_share": 1 - (physics + control + logging) / timed_wall,
        "controller_us_per_period": 1e6 * control / max(len(controls), 1),
        "controls": controls,
    }


IDEAL_SCENARIOS = ("paper_fig3", "paper_fig3_delays")


def _ideal_run(name: str, backend: str, duration: float | None) -> dict:
    """One run of a shipped ideal-plant scenario on one integrator backend: wall and CPU
    seconds of the runner's loop (plant construction included), and its final errors."""
    data = read_mapping(scenarios_dir() / f"{name}.yaml")
    data.setdefault("integrator", {})["backend"] = backend
    if duration is not None:
        data.update(duration=duration)
        data.pop("expect", None)
    setup = build(load_scenario(data))
    wall, cpu = time.perf_counter(), time.process_time()
    result = simulate(setup, progress=False)
    m = result.metrics
    return {
        "wall_s": time.perf_counter() - wall,
        "cpu_s": time.process_time() - cpu,
        "sim_s": m["sim_time_s"],
        "rhs_evaluations": m["rhs_evaluations"],
        "formation_error_final": m["formation_error_final"],
        "centroid_error_final": m["centroid_error_final"],
    }


def ideal_plant(repeat: int, quick: bool) -> list[dict]:
    """The ideal plant, compiled integrator against the scipy reference, on paper_fig3 and
    paper_fig3_delays. Per scenario: one scipy run between compiled runs (``repeat`` of
    them, median taken), so both see the same machine; the speedup is scipy's CPU time over
    the compiled median's. The delay ratio compares the compiled runs with and without
    delays (the same scenario otherwise)."""
    duration = 0.5 if quick else None
    for name in IDEAL_SCENARIOS:  # compile (or load) the kernels before timing anything
        _ideal_run(name, "compiled", 0.2)  # longer than the longest delay (0.1 s)
    rows = []
    for name in IDEAL_SCENARIOS:
        half = max(1, repeat // 2)
        compiled = [_ideal_run(name, "compiled", duration) for _ in range(half)]
        scipy = _ideal_run(name, "scipy", duration)
        compiled += [_ideal_run(name, "compiled", duration) for _ in range(repeat - half)]
        cpu = float(np.median([r["cpu_s"] for r in compiled]))
        wall = float(np.median([r["wall_s"] for r in compiled]))
        last = compiled[-1]
        rows.append(
            {
                "scenario": name,
                "sim_s": last["sim_s"],
                "compiled_wall_s": wall,
                "compiled_cpu_s": cpu,
                "compiled_cpu_range_s": [
                    min(r["cpu_s"] for r in compiled),
                    max(r["cpu_s"] for r in compiled),
                ],
                "scipy_wall_s": scipy["wall_s"],
                "scipy_cpu_s": scipy["cpu_s"],
                "speedup_cpu": scipy["cpu_s"] / cpu,
                "compiled_rhs_evaluations": last["rhs_evaluations"],
                "scipy_rhs_evaluations": scipy["rhs_evaluations"],
                "compiled_formation_error_final": last["formation_error_final"],
                "scipy_formation_error_final": scipy["formation_error_final"],
                "formation_error_final_rel_diff": abs(
                    last["formation_error_final"] / scipy["formation_error_final"] - 1
                ),
                "centroid_error_final_rel_diff": abs(
                    last["centroid_error_final"] / scipy["centroid_error_final"] - 1
                ),
                "repeat": repeat,
            }
        )
    plain, delayed = rows
    # The delay ratio from pairs run back to back (delayed, then plain), the median of the
    # pairs' ratios: the medians above come from runs seconds apart, which a shared host's
    # changing load moves by tens of percent.
    pairs = [
        _ideal_run(IDEAL_SCENARIOS[1], "compiled", duration)["cpu_s"]
        / _ideal_run(IDEAL_SCENARIOS[0], "compiled", duration)["cpu_s"]
        for _ in range(repeat)
    ]
    delayed["delay_ratio_cpu"] = float(np.median(pairs))
    delayed["delay_ratio_cpu_range"] = [float(min(pairs)), float(max(pairs))]
    delayed["delay_ratio_cpu_of_medians"] = delayed["compiled_cpu_s"] / plain["compiled_cpu_s"]
    delayed["delay_ratio_cpu_scipy"] = delayed["scipy_cpu_s"] / plain["scipy_cpu_s"]
    return rows


def ideal_table(rows: list[dict]) -> list[str]:
    lines = [
        "| scenario | simulated [s] | compiled CPU [s] | scipy CPU [s] | speedup | "
        "RHS evaluations, compiled / scipy | final formation error, relative difference | "
        "compiled CPU over the run without delays (back-to-back pairs: median, range) |",
        "|" + "---|" * 8,
    ]
    for r in rows:
        ratio = "-"
        if "delay_ratio_cpu" in r:
            low, high = r["delay_ratio_cpu_range"]
            ratio = f"{r['delay_ratio_cpu']:.2f}x ({low:.2f}-{high:.2f}x)"
        lines.append(
            f"| {r['scenario']} | {r['sim_s']:g} | {r['compiled_cpu_s']:.2f} | "
            f"{r['scipy_cpu_s']:.2f} | {r['speedup_cpu']:.1f}x | "
            f"{r['compiled_rhs_evaluations']} / {r['scipy_rhs_evaluations']} | "
            f"{r['formation_error_final_rel_diff']:.1e} | {ratio} |"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/results.json")
    parser.add_argument("--quick", action="store_true", help="shorter runs (a smoke test)")
    parser.add_argument(
        "--robots",
        type=int,
        nargs="+",
        default=[5, 20, 100, 500],
        help="robot counts (ring graph); 100 also runs with 10 neighbours each",
    )
    parser.add_argument(
        "--no-ideal",
        action="store_true",
        help="skip the ideal-plant runs: the ideal rows already in --out kept",
    )
    parser.add_argument(
        "--no-mujoco",
        action="store_true",
        help="skip the MuJoCo runs: only the ideal plant, the MuJoCo rows already in --out kept",
    )
    parser.add_argument(
        "--no-reference",
        action="store_true",
        help="skip timing the reference path (one mj_step call from Python per period)",
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=7,
        help="timed runs per case (closed loop and bare replay interleaved in each)",
    )
    args = parser.parse_args()
    cases = [(n, k) for n in args.robots for k in ((1, 10) if n == 100 else (1,))]
    if args.no_mujoco:
        cases = []
    rows = []
    # Compile (or load) the numba kernels before timing anything.
    shares(build(load_scenario(mujoco_scenario(5, 0.1))))
    for n, neighbours in cases:
        duration = (2.0 if n <= 20 else 1.0 if n <= 100 else 0.4) * (0.2 if args.quick else 10.0)
        setup = build(load_scenario(mujoco_scenario(n, duration, neighbours)))
        split = shares(setup)
        controls = split.pop("controls")
        sim = float(record_times(setup)[-1])
        walls, bares = np.array([interleaved(setup, controls) for _ in range(args.repeat)]).T
        ratios = bares / walls  # closed-loop throughput over bare, per run
        reference = {}
        if not args.no_reference:
            pairs = [
                interleaved(setup, controls, compiled_physics=False) for _ in range(args.repeat)
            ]
            ref_walls, ref_bares = np.array(pairs).T
            ref_over = ref_walls / ref_bares - 1
            reference = {
                "reference_throughput": sim / np.median(ref_walls),
                "reference_overhead": float(np.median(ref_over)),
                "reference_overhead_range": [float(np.min(ref_over)), float(np.max(ref_over))],
            }
        row = {
            "robots": n,
            "edges": len(setup.graph.edges),
            "sim_s": sim,
            "wall_s": float(np.median(walls)),
            "throughput": sim / np.median(walls),
            **split,
            "bare_throughput": sim / np.median(bares),
            "ratio_to_bare": float(np.median(ratios)),
            "overhead": float(np.median(1 / ratios - 1)),
            "overhead_range": [float(np.min(1 / ratios - 1)), float(np.max(1 / ratios - 1))],
            **reference,
            "repeat": args.repeat,
        }
        rows.append(row)
        print(
            f"{n:>5} robots {row['edges']:>5} edges: {row['throughput']:8.2f} sim s/s, "
            f"bare {row['bare_throughput']:8.2f}, "
            f"overhead {100 * row['overhead']:6.1f} %"
            + (
                f" (reference path {100 * reference['reference_overhead']:.1f} %)"
                if reference
                else ""
            ),
            flush=True,
        )
    ideal = None if args.no_ideal else ideal_plant(max(1, min(args.repeat, 5)), args.quick)
    header = (
        "| robots | edges | closed loop [sim s / s] | bare mj_step [sim s / s] | overhead | "
        "overhead, range | overhead, reference path | physics | controller | logging | other | "
        "controller per period [us] |"
    )
    lines = [header, "|" + "---|" * 12]
    for r in rows:
        lines.append(
            f"| {r['robots']} | {r['edges']} | {r['throughput']:.2f} | {r['bare_throughput']:.2f} | "
            f"{100 * r['overhead']:.1f} % | {100 * r['overhead_range'][0]:.1f} to "
            f"{100 * r['overhead_range'][1]:.1f} % | "
            + (f"{100 * r['reference_overhead']:.1f} % | " if "reference_overhead" in r else "- | ")
            + f"{100 * r['physics_share']:.1f} % | "
            f"{100 * r['controller_share']:.1f} % | {100 * r['logging_share']:.1f} % | "
            f"{100 * r['other_share']:.1f} % | {r['controller_us_per_period']:.1f} |"
        )
    print("\n".join(lines))
    ideal_lines = ideal_table(ideal) if ideal else []
    if ideal:
        delayed = ideal[1]
        print("\n".join(["", "ideal plant, compiled integrator against scipy's:", *ideal_lines]))
        print(
            f"with delays / without, compiled: {delayed['delay_ratio_cpu']:.2f}x CPU, median of "
            f"back-to-back pairs ({delayed['delay_ratio_cpu_range'][0]:.2f}-"
            f"{delayed['delay_ratio_cpu_range'][1]:.2f}x; scipy: "
            f"{delayed['delay_ratio_cpu_scipy']:.2f}x)"
        )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    machine = {
        "python": platform.python_version(),
        "cpu": platform.processor(),
        "mujoco": mujoco.__version__,
    }
    mujoco_machine = ideal_machine = machine
    data = json.loads(out.read_text()) if out.exists() else {}  # other benchmarks' keys kept
    if args.no_mujoco:  # keep the MuJoCo rows measured before, and on what
        rows, lines = data.get("mujoco", []), data.get("table", [])
        mujoco_machine = data.get("machine", machine)
    if args.no_ideal:  # likewise the ideal plant's
        ideal, ideal_lines = data.get("ideal"), data.get("ideal_table", [])
        ideal_machine = data.get("ideal_machine", machine)
    data.update(
        machine=mujoco_machine,
        ideal_machine=ideal_machine,
        mujoco=rows,
        ideal=ideal,
        table=lines,
        ideal_table=ideal_lines,
    )
    out.write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

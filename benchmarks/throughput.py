"""Closed-loop throughput against bare ``mj_step`` of the same compiled model.

One process, one run: for 5, 20, 100 and 500 robots (ring graph) at the default rates
(physics 2 ms, control 10 ms, record 20 ms), plus a denser graph, it measures simulated
seconds per wall second, the closed loop's overhead over bare stepping in wall and in CPU
time, and where the time goes. The ideal plant is measured apart (:func:`ideal_plant`): the
compiled integrator against scipy's, on paper_fig3.yaml and paper_fig3_delays.yaml.

The bare side replays exactly the controls the closed loop applied: an untimed run of the
same deterministic scenario (:func:`applied_controls`) captures ``MjData.ctrl`` over every
control period, from the hold the plant's constructor sets before the first physics step
to the last period's; the bare side (:class:`BareReplay`) starts from a copy of the timed
closed loop's initial ``MjData`` and, per period, sets that ctrl and makes the same number
of ``mj_step`` calls, through MuJoCo's C API as the compiled loop does. MuJoCo is
deterministic, so every timed closed loop must end at the capture run's final ``qpos`` and
every replay at the closed loop's: each row records the largest absolute difference of the
final ``qpos`` (``replay_qpos_max_diff``, and ``closed_loop_qpos_max_diff`` against the
capture run), 0 unless something broke, and then says so (``replay_note``).

The closed loop runs as the runner runs it: whole blocks of control periods, physics
included and samples taken, in one compiled call per block of 256 control instants
(``kernels.mujoco_loop.run_periods``, which calls ``mj_step`` through MuJoCo's C API). The
reference path, one ``mj_step`` call from Python per period (``compiled_physics: False``),
is timed the same way beside it (its own bare replay interleaved) unless ``--no-reference``.

In each timed run the closed loop and the bare replay take turns, every block on the
compiled path and every 0.5 s simulated on the reference path (:func:`interleaved`), so
that both see the same machine: on a shared 2-core host, separate runs minutes apart
differed by up to 40 % in speed, which swamped the overhead being measured. Each side is
timed by ``time.perf_counter`` (wall) and ``time.process_time`` (CPU: what the process ran,
not what other load on the host took from it). Over ``--repeat`` runs (7) the table gives
the median throughputs and the median, and range, of each run's overhead (closed loop /
bare - 1), for wall and for CPU time; the median overhead is close to, not exactly, the
ratio of the median throughputs.

Where the time goes is timed on the reference path's pieces, since a compiled block cannot
be split by timers (:func:`shares`, which steps a subclass of the plant, :class:`_Halves`,
through a period's two halves):

- physics: inside ``mj_step``;
- controller: the one compiled call per control period between physics calls
  (``kernels.mujoco_loop.control_period``: state read-out, contact and warning checks, laws
  (13)-(14) and (18)-(19), the estimate update, the torque limit);
- logging: taking snapshots and recording them (the derived series -- errors, Lyapunov
  functions -- and the metrics are computed once at the end and counted in "other");
- other: the rest of the loop (Python between those calls, the reference in blocks).

The timers slow that run, so its wall time is not a throughput; the throughputs come from
the uninstrumented timed runs of the runner's own loop (:func:`coopmj.sim.runner.simulate`
on a plant handed to it).

Usage:  python benchmarks/throughput.py [--out results.json] [--quick] [--robots 5 20 ...]
        [--no-ideal | --no-mujoco] [--repeat 7] [--scipy-repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import time
from pathlib import Path

import mujoco
import numba
import numpy as np

from coopmj.kernels.mujoco_loop import call_c
from coopmj.plants import mujoco_c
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


@dataclasses.dataclass
class Applied:
    """The controls a closed-loop run applied, from an untimed run (:func:`applied_controls`)."""

    ctrl: np.ndarray
    """(periods, nu): row k is ``MjData.ctrl`` over period k, row 0 the constructor's hold."""
    nstep: int
    """``mj_step`` calls per control period."""
    qpos: np.ndarray
    """The final ``qpos``: the timed closed loop must end exactly there."""


def _periods(setup: Setup) -> int:
    """Control periods the runner runs for ``setup`` (to its last record time)."""
    return round(float(record_times(setup)[-1]) / setup.scenario.control_dt)


def applied_controls(setup: Setup) -> Applied:
    """The ctrl vector held over every control period of ``setup``'s closed loop, initial
    hold included, from an untimed run of the same (deterministic) scenario on the runner's
    plant, advanced one period at a time through :meth:`MujocoPlant.advance`: before the
    first physics step ``MjData.ctrl`` holds the torques the constructor evaluated at t = 0,
    and after each period the ones held over the next (with the motors' back-EMF,
    tau + k omega: whatever the actuators receive). One period per call runs the same
    compiled block of one period the runner's blocks run, so the run is the same bit for
    bit (checked: the timed runs must end at :attr:`Applied.qpos`)."""
    plant = _plant(setup)
    cfg = setup.plant
    assert isinstance(cfg, MujocoPlantCfg)
    nstep = round(cfg.control_dt / cfg.physics_dt)
    dt, n = setup.scenario.control_dt, _periods(setup)
    ctrl = np.empty((n, plant.model.nu))
    for k in range(n):
        ctrl[k] = plant.data.ctrl
        plant.advance((k + 1) * dt)
    return Applied(ctrl, nstep, plant.data.qpos.copy())


@numba.njit(nogil=True)
def _replay_c(step: np.ndarray, controls: np.ndarray, ctrl: np.ndarray) -> None:
    """For each row of ``controls``: ``ctrl[:] = row``, then ``step[3]`` calls of ``mj_step``
    through MuJoCo's C API (``step``: its address, the MjModel's, the MjData's), the calls
    the closed loop's compiled blocks make, with nothing else between them."""
    for k in range(controls.shape[0]):
        for j in range(controls.shape[1]):
            ctrl[j] = controls[k, j]
        for _ in range(step[3]):
            call_c(step[0], step[1], step[2])


class BareReplay:
    """Bare ``mj_step`` replaying :class:`Applied` controls on a second copy of the compiled
    model, from a copy of the closed loop's initial ``MjData`` (``plant``, before it runs):
    the same physics, without the controller. Stepped through the C API as the compiled
    loop steps (:func:`_replay_c`), or, where that is unavailable, from Python (one
    ``mj_step(nstep=...)`` call per period, which adds the binding's call to the bare
    side). Each call of :meth:`to` is timed by wall and CPU clocks."""

    def __init__(self, setup: Setup, applied: Applied, plant: MujocoPlant):
        bare = _plant(setup)
        self.model, self.data, self.applied = bare.model, bare.data, applied
        mujoco.mj_copyData(self.data, self.model, plant.data)
        self._step: np.ndarray | None = None
        try:
            addr = mujoco_c.mj_step_address()
            self._step = np.array(
                [addr, self.model._address, self.data._address, applied.nstep], dtype=np.int64
            )
            self.stepping = "C API"
        except mujoco_c.Unavailable:
            self.stepping = "Python"
        self.done, self.wall, self.cpu = 0, 0.0, 0.0

    def to(self, upto: int) -> None:
        """Replay the periods up to ``upto`` (counted from 0, exclusive)."""
        rows = self.applied.ctrl[self.done : upto]
        wall, cpu = time.perf_counter(), time.process_time()
        if self._step is not None:
            _replay_c(self._step, rows, self.data.ctrl)
        else:
            model, data, nstep = self.model, self.data, self.applied.nstep
            for row in rows:
                data.ctrl[:] = row
                mujoco.mj_step(model, data, nstep=nstep)
        self.cpu += time.process_time() - cpu
        self.wall += time.perf_counter() - wall
        self.done = max(self.done, upto)

    def qpos_max_diff(self, qpos: np.ndarray) -> float:
        return float(np.max(np.abs(self.data.qpos - qpos)))


def interleaved(
    setup: Setup, applied: Applied, chunk: float = 0.5, compiled_physics: bool = True
) -> dict:
    """Wall and CPU seconds of the closed loop (``compiled_physics``: as the runner runs it;
    False: the reference path) and of bare ``mj_step`` (:class:`BareReplay`), measured in one
    run, taking turns at least ``chunk`` simulated seconds apart so that both see the same
    machine; also how far each ends from the capture run's final ``qpos``.

    The bare turns run between the runner's blocks of samples (or from its ``on_sample``
    hook, on the reference path), are timed apart and taken out of the closed loop's times;
    the closed loop comes back to a colder cache after each, so if anything its share is
    overstated. CPU time is the process's (``time.process_time``), which a host's other
    load does not count, where wall time counts every preemption."""
    plant = _plant(setup, compiled_physics)
    bare = BareReplay(setup, applied, plant)
    dt = setup.scenario.control_dt
    per_chunk = max(1, round(chunk / dt))

    def take_turns(t: float) -> None:
        k = round(t / dt)  # periods the closed loop has run
        if k >= bare.done + per_chunk:
            bare.to(k)

    if compiled_physics:
        # The runner takes the samples in blocks (plant.samples, one per block of
        # references): the bare turns run between blocks, from a wrapper of that method.
        blocks = plant.samples

        def samples_with_turns(times):
            for block in blocks(times):
                yield block
                take_turns(float(block.t[-1]))

        setattr(plant, "samples", samples_with_turns)  # noqa: B010 (a method replaced)
        wall, cpu = time.perf_counter(), time.process_time()
        result = simulate(setup, plant=plant, progress=False)
    else:  # the hook keeps the runner on its snapshot-per-sample loop
        wall, cpu = time.perf_counter(), time.process_time()
        result = simulate(setup, plant=plant, progress=False, on_sample=lambda s: take_turns(s.t))
    cpu = time.process_time() - cpu - bare.cpu
    wall = time.perf_counter() - wall - bare.wall
    bare.to(len(applied.ctrl))  # the last turn, after the closed loop's clocks stopped
    if result.diverged is not None:
        raise RuntimeError(f"the benchmark's run diverged: {result.diverged}")
    qpos = plant.data.qpos
    return {
        "wall": wall,
        "cpu": cpu,
        "bare_wall": bare.wall,
        "bare_cpu": bare.cpu,
        "bare_stepping": bare.stepping,
        "kernels_compiled_ahead": bool(plant.kernels_compiled_ahead),
        "closed_loop_qpos_max_diff": float(np.max(np.abs(qpos - applied.qpos))),
        "replay_qpos_max_diff": bare.qpos_max_diff(qpos),
    }


class _Halves(MujocoPlant):
    """The plant on its step-by-step path, with a period's two halves (physics; reading the
    state, the law and the hold) callable apart, so that each can be timed."""

    def step_physics(self) -> None:
        self._step_physics()

    def end_period(self) -> None:
        self._close_period()


def shares(setup: Setup) -> dict:
    """Where the time goes, from a run stepped period by period through :class:`_Halves`
    with each half and each snapshot timed; the timers slow the loop, so its wall time is
    not the throughput."""
    assert isinstance(setup.plant, MujocoPlantCfg)
    cfg = dataclasses.replace(setup.plant, compiled_physics=False)
    plant = _Halves(cfg, setup.initial, build_controller(setup))
    times = record_times(setup)
    recorder = Recorder.for_run(setup, plant, len(times))
    physics = control = logging = 0.0
    periods = 0
    clock = time.perf_counter
    start = clock()
    for t in times:
        upto = round(t / setup.scenario.control_dt)
        while periods < upto:
            t0 = clock()
            plant.step_physics()
            t1 = clock()
            plant.end_period()
            t2 = clock()
            physics, control = physics + (t1 - t0), control + (t2 - t1)
            periods += 1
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
        "controller_us_per_period": 1e6 * control / max(periods, 1),
    }


def _median_range(values) -> tuple[float, list[float]]:
    v = np.asarray(values, dtype=float)
    return float(np.median(v)), [float(v.min()), float(v.max())]


def mujoco_row(setup: Setup, repeat: int, reference: bool) -> dict:
    """One row of the throughput table: ``repeat`` timed runs (:func:`interleaved`), and as
    many of the reference path unless not ``reference``, with the replay's checks."""
    applied = applied_controls(setup)
    split = shares(setup)
    sim = float(record_times(setup)[-1])
    runs = [interleaved(setup, applied) for _ in range(repeat)]
    walls = np.array([r["wall"] for r in runs])
    bares = np.array([r["bare_wall"] for r in runs])
    over_wall = walls / bares - 1
    over_cpu = np.array([r["cpu"] / r["bare_cpu"] - 1 for r in runs])
    overhead, overhead_range = _median_range(over_wall)
    overhead_cpu, overhead_cpu_range = _median_range(over_cpu)
    row = {
        "robots": setup.initial.size,
        "edges": len(setup.graph.edges),
        "sim_s": sim,
        "periods": len(applied.ctrl),
        "wall_s": float(np.median(walls)),
        "throughput": sim / np.median(walls),
        **split,
        "bare_throughput": sim / np.median(bares),
        "bare_stepping": runs[0]["bare_stepping"],
        "kernels_compiled_ahead": runs[0]["kernels_compiled_ahead"],
        "ratio_to_bare": float(np.median(bares / walls)),
        "overhead": overhead,
        "overhead_range": overhead_range,
        "overhead_cpu": overhead_cpu,
        "overhead_cpu_range": overhead_cpu_range,
        "cpu_s": float(np.median([r["cpu"] for r in runs])),
        "bare_cpu_s": float(np.median([r["bare_cpu"] for r in runs])),
    }
    checked = list(runs)
    if reference:
        ref = [interleaved(setup, applied, compiled_physics=False) for _ in range(repeat)]
        checked += ref
        ref_walls = np.array([r["wall"] for r in ref])
        row["reference_throughput"] = sim / np.median(ref_walls)
        row["reference_overhead"], row["reference_overhead_range"] = _median_range(
            ref_walls / np.array([r["bare_wall"] for r in ref]) - 1
        )
        row["reference_overhead_cpu"], row["reference_overhead_cpu_range"] = _median_range(
            [r["cpu"] / r["bare_cpu"] - 1 for r in ref]
        )
    row["replay_qpos_max_diff"] = max(r["replay_qpos_max_diff"] for r in checked)
    row["closed_loop_qpos_max_diff"] = max(r["closed_loop_qpos_max_diff"] for r in checked)
    notes = []
    if row["closed_loop_qpos_max_diff"] != 0:
        notes.append("a timed closed loop did not end where the capture run ended")
    if row["replay_qpos_max_diff"] != 0:
        notes.append("the bare replay did not end where the closed loop ended")
    if notes:  # the numbers are kept, but the row says they compare different physics
        row["replay_note"] = "; ".join(notes)
    row["repeat"] = repeat
    return row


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


def ideal_plant(repeat: int, scipy_repeat: int, quick: bool) -> list[dict]:
    """The ideal plant, compiled integrator against the scipy reference, on paper_fig3 and
    paper_fig3_delays. Per scenario: ``repeat`` compiled runs and ``scipy_repeat`` scipy
    runs, alternating (compiled, scipy, compiled, ...), so both see the same machine. The
    speedup is the median over scipy runs of scipy's CPU time over the compiled run just
    before it (its range beside), and also the ratio of the medians. The delay ratio
    compares the compiled runs with and without delays (the same scenario otherwise)."""
    duration = 0.5 if quick else None
    for name in IDEAL_SCENARIOS:  # compile (or load) the kernels before timing anything
        _ideal_run(name, "compiled", 0.2)  # longer than the longest delay (0.1 s)
    rows = []
    for name in IDEAL_SCENARIOS:
        compiled, scipy, pairs = [], [], []
        for i in range(max(repeat, scipy_repeat)):
            compiled.append(_ideal_run(name, "compiled", duration))
            if i < scipy_repeat:
                scipy.append(_ideal_run(name, "scipy", duration))
                pairs.append(scipy[-1]["cpu_s"] / compiled[-1]["cpu_s"])
        cpu, cpu_range = _median_range([r["cpu_s"] for r in compiled])
        scipy_cpu, scipy_cpu_range = _median_range([r["cpu_s"] for r in scipy])
        speedup, speedup_range = _median_range(pairs)
        last, ref = compiled[-1], scipy[-1]
        rows.append(
            {
                "scenario": name,
                "sim_s": last["sim_s"],
                "compiled_wall_s": float(np.median([r["wall_s"] for r in compiled])),
                "compiled_cpu_s": cpu,
                "compiled_cpu_range_s": cpu_range,
                "scipy_wall_s": float(np.median([r["wall_s"] for r in scipy])),
                "scipy_cpu_s": scipy_cpu,
                "scipy_cpu_range_s": scipy_cpu_range,
                "speedup_cpu": speedup,
                "speedup_cpu_range": speedup_range,
                "speedup_cpu_of_medians": scipy_cpu / cpu,
                "compiled_rhs_evaluations": last["rhs_evaluations"],
                "scipy_rhs_evaluations": ref["rhs_evaluations"],
                "compiled_formation_error_final": last["formation_error_final"],
                "scipy_formation_error_final": ref["formation_error_final"],
                "formation_error_final_rel_diff": abs(
                    last["formation_error_final"] / ref["formation_error_final"] - 1
                ),
                "centroid_error_final_rel_diff": abs(
                    last["centroid_error_final"] / ref["centroid_error_final"] - 1
                ),
                "repeat": len(compiled),
                "scipy_repeat": len(scipy),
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
    delayed["delay_ratio_cpu"], delayed["delay_ratio_cpu_range"] = _median_range(pairs)
    delayed["delay_ratio_cpu_of_medians"] = delayed["compiled_cpu_s"] / plain["compiled_cpu_s"]
    delayed["delay_ratio_cpu_scipy"] = delayed["scipy_cpu_s"] / plain["scipy_cpu_s"]
    return rows


def ideal_table(rows: list[dict]) -> list[str]:
    lines = [
        "| scenario | simulated [s] | compiled CPU [s] | scipy CPU [s], median (range) | "
        "speedup, median (range) | RHS evaluations, compiled / scipy | "
        "final formation error, relative difference | "
        "compiled CPU over the run without delays (back-to-back pairs: median, range) |",
        "|" + "---|" * 8,
    ]
    for r in rows:
        ratio = "-"
        if "delay_ratio_cpu" in r:
            low, high = r["delay_ratio_cpu_range"]
            ratio = f"{r['delay_ratio_cpu']:.2f}x ({low:.2f}-{high:.2f}x)"
        s_low, s_high = r["scipy_cpu_range_s"]
        x_low, x_high = r["speedup_cpu_range"]
        lines.append(
            f"| {r['scenario']} | {r['sim_s']:g} | {r['compiled_cpu_s']:.2f} | "
            f"{r['scipy_cpu_s']:.2f} ({s_low:.2f}-{s_high:.2f}) | "
            f"{r['speedup_cpu']:.1f}x ({x_low:.1f}-{x_high:.1f}x) | "
            f"{r['compiled_rhs_evaluations']} / {r['scipy_rhs_evaluations']} | "
            f"{r['formation_error_final_rel_diff']:.1e} | {ratio} |"
        )
    return lines


def _percent(value: float, low_high: list[float] | None = None) -> str:
    text = f"{100 * value:.1f} %"
    if low_high is not None:
        text += f" ({100 * low_high[0]:.1f} to {100 * low_high[1]:.1f})"
    return text


def mujoco_table(rows: list[dict]) -> list[str]:
    lines = [
        "| robots | edges | closed loop [sim s / s] | bare mj_step [sim s / s] | "
        "overhead, wall: median (range) | overhead, CPU: median (range) | "
        "overhead, reference path: wall, CPU | replay qpos max diff | physics | controller | "
        "logging | other | controller per period [us] |",
        "|" + "---|" * 13,
    ]
    for r in rows:
        reference = "-"
        if "reference_overhead" in r:
            reference = (
                f"{_percent(r['reference_overhead'])}, {_percent(r['reference_overhead_cpu'])}"
            )
        replay = f"{r['replay_qpos_max_diff']:g}"
        if "replay_note" in r:
            replay += f" ({r['replay_note']})"
        lines.append(
            f"| {r['robots']} | {r['edges']} | {r['throughput']:.2f} | "
            f"{r['bare_throughput']:.2f} | {_percent(r['overhead'], r['overhead_range'])} | "
            f"{_percent(r['overhead_cpu'], r['overhead_cpu_range'])} | {reference} | {replay} | "
            f"{_percent(r['physics_share'])} | {_percent(r['controller_share'])} | "
            f"{_percent(r['logging_share'])} | {_percent(r['other_share'])} | "
            f"{r['controller_us_per_period']:.1f} |"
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
    parser.add_argument(
        "--scipy-repeat",
        type=int,
        default=3,
        help="scipy runs per ideal-plant scenario (between compiled runs)",
    )
    args = parser.parse_args()
    cases = [(n, k) for n in args.robots for k in ((1, 10) if n == 100 else (1,))]
    if args.no_mujoco:
        cases = []
    rows = []
    if cases:  # compile (or load) the numba kernels of every timed path before timing
        warm = build(load_scenario(mujoco_scenario(5, 0.1)))
        mujoco_row(warm, 1, not args.no_reference)
    for n, neighbours in cases:
        duration = (2.0 if n <= 20 else 1.0 if n <= 100 else 0.4) * (0.2 if args.quick else 10.0)
        setup = build(load_scenario(mujoco_scenario(n, duration, neighbours)))
        row = mujoco_row(setup, args.repeat, not args.no_reference)
        rows.append(row)
        print(
            f"{n:>5} robots {row['edges']:>5} edges: {row['throughput']:8.2f} sim s/s, "
            f"bare {row['bare_throughput']:8.2f}, overhead wall {_percent(row['overhead'])}, "
            f"CPU {_percent(row['overhead_cpu'])}"
            + (
                f" (reference path {_percent(row['reference_overhead'])})"
                if "reference_overhead" in row
                else ""
            )
            + f", replay qpos max diff {row['replay_qpos_max_diff']:g}"
            + (f" ({row['replay_note']})" if "replay_note" in row else ""),
            flush=True,
        )
    ideal = None
    if not args.no_ideal:
        ideal = ideal_plant(max(1, min(args.repeat, 5)), max(1, args.scipy_repeat), args.quick)
    lines = mujoco_table(rows)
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

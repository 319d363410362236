"""The loop's kernels compiled ahead of time (coopmj.aot): the same runs as numba's JIT,
their exported types are the plant's arguments, wrong arguments are refused, and a run of
the main job never imports numba.

These need the compiled module, which the install builds (``pip install -e .``: the build
hook ``hatch_build.py``); from a bare source checkout, ``python -m coopmj.aot.build``."""

from __future__ import annotations

import copy
import dataclasses
import importlib
import inspect
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from coopmj.aot import exports, load
from coopmj.plants.base import SimulationDiverged
from coopmj.scenario import build, load_scenario
from coopmj.sim.loop import build_controller, make_plant
from coopmj.sim.runner import simulate

from .conftest import eventful_network

ROOT = Path(__file__).resolve().parent.parent


def _aot_or_fail():
    module, reason, _ = load._compiled_module()
    assert module is not None, (
        f"the compiled kernels are not usable ({reason}): install the package "
        "(pip install -e .) or run `python -m coopmj.aot.build`"
    )


def _run(mj, kernels: str, monkeypatch, blocks: bool = True):
    monkeypatch.setenv(load.ENV, kernels)
    setup = build(load_scenario(mj))
    if not blocks:  # period by period: mj_step from Python, then control_period
        setup = dataclasses.replace(
            setup, plant=dataclasses.replace(setup.plant, compiled_physics=False)
        )
    plant = make_plant(setup, build_controller(setup))
    assert plant.compiled_physics == blocks
    assert plant.kernels_compiled_ahead == (kernels == "aot")
    return plant, simulate(setup, plant=plant, progress=False)


def _assert_same_run(a, b, plants):
    series = zip(a.timeseries.arrays().items(), b.timeseries.arrays().values(), strict=True)
    for (name, x), y in series:
        np.testing.assert_array_equal(x, y, err_msg=name)
    np.testing.assert_array_equal(plants[0].data.qpos, plants[1].data.qpos)
    np.testing.assert_array_equal(plants[0].data.qvel, plants[1].data.qvel)
    timing = {"wall_time_s", "real_time_factor"}
    assert {k: v for k, v in a.metrics.items() if k not in timing} == {
        k: v for k, v in b.metrics.items() if k not in timing
    }


@pytest.mark.parametrize(
    "variant",
    [
        "saturating",
        "speed_limited_with_events",
        "projected_kinematic",
        "period_by_period",
        "robust_with_creep",
        "noisy_with_delays",
        "network_with_faults",
    ],
)
def test_compiled_kernels_give_the_jits_run_bit_for_bit(mj, monkeypatch, variant):
    """Every recorded series, the engine's final state and every metric but the wall time
    are the same with the kernels compiled at install and with numba's JIT: at the torque
    limit, with a motor speed limit and a push and a payload change (blocks cut at events),
    with the projection of (19) and the kinematic law, period by period (mj_step
    from Python, then the compiled control_period), with the robust options and the
    creep estimate (integrated in the loop's state buffer), with sensor noise and
    constant delays over long enough for the delay history to make room, and with a
    network model with loss, jitter, link failures and faults (delivered in the loop)."""
    _aot_or_fail()
    blocks = variant != "period_by_period"
    if variant in ("saturating", "period_by_period"):
        mj["robots"]["torque_limit"] = 0.1
    elif variant == "speed_limited_with_events":
        mj["robots"]["no_load_speed"] = 12.0
        mj["disturbances"] = [{"robot": 1, "at": 1.0, "duration": 0.3, "force": [6.0, 0.0]}]
        mj["payload"] = [{"robot": 2, "at": 2.0, "mass": 0.5, "inertia": 0.005}]
    elif variant == "robust_with_creep":
        mj["robots"]["torque_limit"] = 0.1
        mj["controller"].update(
            estimate_bounds={"mass": [0.5, 20.0], "inertia": [0.005, 0.5]},
            adapt_when_saturated="directional",
            command_limits={"speed": 3.0, "rate": 1.5},
            creep_adaptation={"gain": 1.0, "limit": 0.003},
        )
    elif variant == "noisy_with_delays":
        mj["duration"] = 11.0  # past the history's 1024 samples
        mj["graph"]["delays"] = [0.1, 0.15, 0.2, 0.3]
        mj["sensing"] = {
            "noise": {"position": 0.01, "heading": 0.005, "velocity": 0.02, "yaw_rate": 0.01}
        }
    elif variant == "network_with_faults":
        eventful_network(mj)
    else:
        mj["controller"]["estimate_bounds"] = {"mass": [0.5, 20.0], "inertia": [0.005, 0.5]}
        mj["controller"]["dynamics"] = "kinematic"
    (pa, a), (pb, b) = (_run(mj, k, monkeypatch, blocks) for k in ("aot", "jit"))
    assert a.diverged is None and b.diverged is None
    _assert_same_run(a, b, (pa, pb))
    if variant in ("saturating", "period_by_period", "robust_with_creep"):
        assert 0 < a.metrics["torque_saturation_fraction"] < 1
    if variant == "robust_with_creep":
        assert np.abs(a.timeseries.creep_estimate).max() > 0
    if variant == "network_with_faults":
        assert a.metrics["robots_active_final"] < 4
        assert np.isnan(a.timeseries.message_age).any()
    if variant == "noisy_with_delays":
        history = pa.controller.history
        assert pa.periods > len(history.buffers()[0]) > len(history)


def test_compiled_kernels_stop_where_the_jit_stops(mj, monkeypatch):
    """A physics step 25 times too long from t = 0.5 s: both stop at the same period with
    the same message and the same record."""
    _aot_or_fail()
    from coopmj.plants.mujoco_plant import mujoco_warnings

    results = []
    for kernels in ("aot", "jit"):
        monkeypatch.setenv(load.ENV, kernels)
        setup = build(load_scenario(mj))
        plant = make_plant(setup, build_controller(setup))
        plant.advance(0.5)
        plant.model.opt.timestep = 0.05
        got = []
        with mujoco_warnings(), pytest.raises(SimulationDiverged) as stop:
            for block in plant.samples(np.arange(101) * 0.02):
                got.extend(zip(block.t, block.pose, strict=True))
        results.append((str(stop.value), plant.periods, got))
    (msg_a, k_a, got_a), (msg_b, k_b, got_b) = results
    assert msg_a == msg_b and "mjWARN_BADQACC" in msg_a and k_a == k_b
    assert len(got_a) == len(got_b) > 26
    for x, y in zip(got_a, got_b, strict=True):
        assert x[0] == y[0]
        np.testing.assert_array_equal(x[1], y[1])


def _recording_kernels(calls: dict):
    """loop_kernels() over the JIT, recording numba.typeof of every call's arguments."""
    import numba

    real = load.loop_kernels

    def kernels():
        jit = real()

        def recorded(kernel):
            function = kernel.function

            def call(*args):
                calls.setdefault(kernel.name, set()).add(tuple(numba.typeof(a) for a in args))
                return function(*args)

            return load.Kernel(kernel.name, call)

        return jit._replace(
            control_period=recorded(jit.control_period), run_periods=recorded(jit.run_periods)
        )

    return kernels


def test_exported_types_are_the_types_of_the_plants_arguments(mj, monkeypatch):
    """Every call the plant makes, on either path (whole blocks; period by period), with a
    torque and speed limit and bounds, without and with sensor noise and delays, and with
    a network model, passes exactly the types the kernels' annotations state (records
    included): the compiled module's signatures are the ones numba's JIT compiles."""
    from coopmj.aot.build import numba_type
    from coopmj.plants import mujoco_plant

    calls: dict = {}
    monkeypatch.setenv(load.ENV, "jit")
    monkeypatch.setattr(mujoco_plant, "loop_kernels", _recording_kernels(calls))
    mj["robots"]["no_load_speed"] = 12.0
    mj["controller"]["estimate_bounds"] = {"mass": [0.5, 20.0], "inertia": [0.005, 0.5]}
    mj["duration"] = 0.5
    noisy = copy.deepcopy(mj)
    noisy["graph"]["delays"] = [0.1, 0.15, 0.2, 0.3]
    noisy["sensing"] = {"noise": {"position": 0.01, "velocity": 0.02}}
    networked = eventful_network(copy.deepcopy(mj))
    networked["faults"] = [{"robot": 3, "at": 0.2, "kind": "remove"}]
    for data in (mj, noisy, networked):
        setup = build(load_scenario(data))
        simulate(setup, plant=make_plant(setup, build_controller(setup)), progress=False)
        stepped = make_plant(setup, build_controller(setup))
        simulate(setup, plant=stepped, progress=False, on_sample=lambda snap: None)
    assert set(calls) == set(exports.EXPORTS)
    for name, export in exports.EXPORTS.items():
        kernel = getattr(importlib.import_module(export.module), export.function)
        signature = exports.signature(kernel.py_func)
        assert [a for a, _ in signature["args"]] == list(
            inspect.signature(kernel.py_func).parameters
        )
        want = tuple(numba_type(spec) for _, spec in signature["args"])
        assert calls[name] == {want}, name


def test_a_compiled_kernel_refuses_arguments_of_another_type(mj, monkeypatch):
    """Compiled code would read a wrong array as the exported one: the loader refuses it
    first, naming the argument (a record's field by its path) and what it must be."""
    _aot_or_fail()
    monkeypatch.setenv(load.ENV, "aot")
    setup = build(load_scenario(mj))
    plant = make_plant(setup, build_controller(setup))
    loop, law, history, net = plant._period_args
    control_period = load.loop_kernels().control_period
    with pytest.raises(
        TypeError, match="'law.weights' must be float64 1-d, aligned, C-contiguous, not float32"
    ):
        control_period.bind(
            (loop, law._replace(weights=law.weights.astype(np.float32)), history, net)
        )
    with pytest.raises(TypeError, match="'law.bounds' must be float64 2-d"):
        control_period.bind((loop, law._replace(bounds=np.zeros((2, 4))[:, ::2]), history, net))
    misaligned = np.zeros(9 * len(law.weights) + 1, dtype=np.uint8)[1:].view(np.float64)
    with pytest.raises(TypeError, match="'law.weights' must be .* aligned False"):
        control_period.bind((loop, law._replace(weights=misaligned), history, net))
    readonly = loop.state.copy()
    readonly.flags.writeable = False
    with pytest.raises(TypeError, match="'loop.state' must be .* writeable False"):
        control_period.bind((loop._replace(state=readonly), law, history, net))
    with pytest.raises(TypeError, match="'law.at_limit' must be int64, not str"):
        control_period.bind((loop, law._replace(at_limit="1"), history, net))
    with pytest.raises(TypeError, match="'law' must be a Law, not tuple"):
        control_period.bind((loop, tuple(law), history, net))
    with pytest.raises(TypeError, match="'history.values' must be complex128 3-d"):
        control_period.bind((loop, law, history._replace(values=np.zeros((0, 2))), net))
    call = control_period.bind((loop, law, history, net))
    contact = plant.data.contact
    with pytest.raises(TypeError, match="'ncon' must be int64, not float"):
        call(0.0, contact.geom, contact.pos, np.zeros(8), 0, np.zeros((0, 5)))
    with pytest.raises(TypeError, match="'noise' must be float64 2-d"):
        call(0, contact.geom, contact.pos, np.zeros(8), 0, np.zeros(5))
    with pytest.raises(TypeError, match="control_period takes 6 arguments besides the bound"):
        call(0, 1)


def test_the_compiled_module_is_keyed_on_the_kernels_folder(monkeypatch):
    """The exported kernels live in the kernels' folder, whose digest (with this package's
    table and compiler) the record carries: an edit of any kernel file makes runs pass the
    compiled module over."""
    from coopmj import kernels

    for export in exports.EXPORTS.values():
        module = importlib.import_module(export.module)
        assert Path(str(module.__file__)).resolve().parent == kernels.FOLDER
    recorded = exports.sources_sha256()
    monkeypatch.setattr(exports, "DIGEST", "0" * 64)  # as after an edit of a kernel file
    assert exports.sources_sha256() != recorded


def test_a_compiled_block_releases_the_gil(monkeypatch):
    """As the JIT's nogil=True kernels do: another Python thread (the viewer's server, a
    sweep's watchdog) keeps running while a block of periods runs in compiled code."""
    _aot_or_fail()
    import threading
    import time

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from throughput import mujoco_scenario

    monkeypatch.setenv(load.ENV, "aot")
    setup = build(load_scenario(mujoco_scenario(100, 1.0)))
    plant = make_plant(setup, build_controller(setup))
    count, stop = [0], threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1

    def rate(during):
        c0, t0 = count[0], time.perf_counter()
        during()
        return (count[0] - c0) / (time.perf_counter() - t0)

    thread = threading.Thread(target=spin)
    thread.start()
    try:
        alone = rate(lambda: time.sleep(0.3))
        running = rate(lambda: plant.advance(0.5))  # blocks of 50 periods, 0.2 s or more each
    finally:
        stop.set()
        thread.join()
    # Held, the thread would run only between blocks (a few per cent of the time).
    assert running > 0.3 * alone, (running, alone)


def test_a_record_of_another_build_or_a_failed_one_is_passed_over(tmp_path, monkeypatch):
    """A record that names another Python's module, or says compiling failed at install,
    makes runs take the JIT with a warning that says why."""
    import json
    import shutil

    _aot_or_fail()
    folder = Path(load.__file__).parent
    copy = tmp_path / "coopmj"
    shutil.copytree(folder.parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
    record = json.loads((copy / "aot" / "_loop.json").read_text())
    probe = (
        "import warnings; warnings.simplefilter('always'); "
        "from coopmj.aot import load; print(load._compiled_module()[1])"
    )
    for change, reason in (
        ({"module": "_loop.cpython-399-x86_64-linux-gnu.so"}, "not of this Python's"),
        ({"failed": "CompileError: no compiler"}, "compiling it at install failed"),
    ):
        (copy / "aot" / "_loop.json").write_text(json.dumps({**record, **change}))
        done = subprocess.run(
            [sys.executable, "-c", probe],
            env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"},
            capture_output=True,
            text=True,
            check=True,
        )
        assert reason in done.stdout and "RuntimeWarning" in done.stderr, done
        assert "python -m coopmj.aot.build" in done.stderr


@pytest.mark.parametrize(
    "scenario, extra",
    [("mujoco_circle", []), ("mujoco_delays", ["sensing.noise={position: 0.01}"])],
    ids=["main_job", "noisy_delays"],
)
def test_a_main_job_run_never_imports_numba(tmp_path, scenario, extra):
    """With the compiled module, ``coopmj run`` of the main job, or of the delayed one
    with sensor noise, imports neither numba nor llvmlite (their import and set-up cost a
    process about 0.9 s)."""
    _aot_or_fail()
    sets = "".join(f", '--set', {s!r}" for s in ["duration=0.5", *extra])
    code = (
        "import sys; from coopmj.cli import main; "
        f"main(['run', {str(ROOT / 'scenarios' / f'{scenario}.yaml')!r}, '--no-figures', "
        f"'--quiet', '--out', {str(tmp_path / 'run')!r}{sets}]); "
        "print(sorted(m for m in ('numba', 'llvmlite', 'scipy') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip().splitlines()[-1] == "[]", done.stdout


def test_the_kernels_choice_is_checked(monkeypatch):
    monkeypatch.setenv(load.ENV, "fast")
    with pytest.raises(ValueError, match="COOPMJ_KERNELS='fast': expected auto, jit or aot"):
        load.loop_kernels()

"""The network model (docs/network.md): message delivery, loss, links, faults, and how runs
with it relate to the paper's communication."""

from __future__ import annotations

import copy
import re

import numpy as np
import pytest

from coopmj.control.network import Network, NetworkSpec
from coopmj.control.network_events import Fault, GilbertElliott, RandomFailures
from coopmj.scenario import build, load_scenario
from coopmj.sim.loop import build_controller, make_plant
from coopmj.sim.runner import simulate

from .oracle import OracleController, received

DT = 0.01


def _spec(**kw) -> NetworkSpec:
    """Three robots on a line 0 - 1 - 2 (links (0, 1), (1, 2))."""
    links = np.array([[0, 1], [1, 2]])
    base = dict(
        size=3,
        links=links,
        weights=np.array([1.0, 2.0]),
        base=np.ones(2, dtype=bool),
        delays=np.zeros((2, 2)),
        control_dt=DT,
    )
    base.update(kw)
    return NetworkSpec(**base)


def _broadcast(k: int) -> np.ndarray:
    """Robot j sends (k + 0.1 j) at instant k: each value names its instant and sender."""
    return (k + 0.1 * np.arange(3))[:, None] * np.ones((3, 2)) + 0j


def _held(net: Network, held: np.ndarray, receiver: int, sender: int) -> complex:
    rows = slice(net.indptr[receiver], net.indptr[receiver + 1])
    channels = net.entry_channel[rows]
    (k,) = np.flatnonzero(net.sender[channels] == sender)
    return held[rows][k, 0]


def test_zero_delay_delivers_the_current_broadcast_with_the_graphs_weights():
    net = Network(_spec())
    held, weights, degree = net.exchange(0.0, _broadcast(0))
    assert _held(net, held, 1, 0) == pytest.approx(0.0)
    assert _held(net, held, 1, 2) == pytest.approx(0.2)
    np.testing.assert_allclose(degree, [1.0, 3.0, 2.0])
    assert sorted(weights) == [1.0, 1.0, 2.0, 2.0]
    np.testing.assert_array_equal(net.message_age, np.zeros((2, 2)))


def test_a_delayed_link_contributes_nothing_until_its_first_message():
    delays = np.array([[0.03, 0.0], [0.0, 0.0]])  # 1 -> 0 takes 3 periods
    net = Network(_spec(delays=delays))
    for k in range(3):
        held, weights, degree = net.exchange(k * DT, _broadcast(k))
        assert degree[0] == 0.0  # robot 0 holds nothing of robot 1 yet
        assert np.isnan(net.message_age[0, 0])
    held, weights, degree = net.exchange(3 * DT, _broadcast(3))
    assert degree[0] == 1.0
    assert _held(net, held, 0, 1) == pytest.approx(0.1)  # sent at instant 0
    assert net.message_age[0, 0] == pytest.approx(0.03)


def test_jitter_reorders_messages_and_the_newest_by_send_time_wins():
    net = Network(_spec(jitter=0.2, seed=3))
    newest, changes = -1, 0
    for k in range(300):
        held, _, _ = net.exchange(k * DT, _broadcast(k))
        age = net.message_age[0, 0]
        if np.isnan(age):
            continue
        sent = round(_held(net, held, 0, 1).real - 0.1)  # the instant robot 1 sent it
        assert age == pytest.approx((k - sent) * DT)
        assert 0 <= age <= 0.2 + DT
        assert sent >= newest  # never replaced by an older message
        changes += sent > newest
        newest = sent
    # Robot 0 received more messages from robot 1 than it took: some came in late.
    from_1 = net.messages_received[0]
    assert from_1 == 300 - int(np.sum(net._mailbox.slot_live[:, 0]))  # every one sent arrived
    assert changes < from_1


def test_iid_loss_drops_the_asked_fraction():
    net = Network(_spec(loss=0.3, seed=1))
    for k in range(2000):
        net.exchange(k * DT, _broadcast(k))
    m = net.metrics()
    assert m["network_messages_sent"] == 2000 * 4
    assert m["network_message_loss_fraction"] == pytest.approx(0.3, abs=0.02)
    assert net.messages_received.sum() == pytest.approx(0.7 * 8000, rel=0.03)


def test_gilbert_elliott_losses_come_in_bursts_at_the_chains_rate():
    ge = GilbertElliott(p_good_to_bad=0.02, p_bad_to_good=0.2, loss_in_bad=1.0)
    net = Network(_spec(loss=ge, seed=2))
    ages = []
    for k in range(20000):
        net.exchange(k * DT, _broadcast(k))
        ages.append(net.message_age[0, 0])
    # Stationary bad fraction p_gb / (p_gb + p_bg) = 1/11 of messages lost.
    assert net.metrics()["network_message_loss_fraction"] == pytest.approx(1 / 11, abs=0.015)
    # Bursts: the mean run of lost messages is 1 / p_bg = 5, so ages reach many periods.
    assert max(ages) >= 10 * DT


def test_max_age_drops_a_silent_neighbour():
    net = Network(_spec(max_age=0.05, faults=(Fault(1, 10, "stop_broadcasting"),)))
    for k in range(30):
        _, _, degree = net.exchange(k * DT, _broadcast(k))
        if k < 10:
            assert degree[0] == 1.0
    assert degree[0] == 0.0 and degree[2] == 0.0  # both dropped robot 1
    assert degree[1] == 3.0  # robot 1 still hears its neighbours
    np.testing.assert_array_equal(net.robot_active, [1, 0, 1])
    assert net.message_age[0, 0] == pytest.approx(29 * DT - 9 * DT)


def test_without_max_age_receivers_hold_the_last_value():
    net = Network(_spec(faults=(Fault(1, 10, "stop_broadcasting"),)))
    for k in range(30):
        held, _, degree = net.exchange(k * DT, _broadcast(k))
    assert degree[0] == 1.0
    assert _held(net, held, 0, 1) == pytest.approx(9.1)  # sent at instant 9


def test_remove_takes_a_robots_links_down_and_halts_it():
    net = Network(_spec(faults=(Fault(2, 5, "remove"), Fault(0, 7, "stop_moving"))))
    for k in range(10):
        _, _, degree = net.exchange(k * DT, _broadcast(k))
    np.testing.assert_array_equal(net.link_active, [1, 0])
    np.testing.assert_array_equal(net.halted, [True, False, True])
    np.testing.assert_allclose(degree, [1.0, 1.0, 0.0])  # robot 0 still broadcasts


def test_schedule_switches_links_and_random_failures_keep_their_dwell():
    schedule = ((5, np.array([True, False])),)
    net = Network(_spec(schedule=schedule))
    for k in range(7):
        net.exchange(k * DT, _broadcast(k))
        assert net.link_active[1] == (1.0 if k < 5 else 0.0)
    net = Network(_spec(failures=RandomFailures(rate=5.0, dwell_periods=20), seed=4))
    up = []
    for k in range(5000):
        net.exchange(k * DT, _broadcast(k))
        up.append(net.link_active.copy())
    up = np.array(up)
    for link in range(2):
        falls = np.flatnonzero(np.diff(up[:, link]) < 0) + 1
        rises = np.flatnonzero(np.diff(up[:, link]) > 0) + 1
        assert len(falls) > 10
        n = min(len(falls), len(rises))
        np.testing.assert_array_equal(rises[:n] - falls[:n], 20)
    # Uptime 1 / (1 + rate dwell) for a failure rate per up time.
    assert up.mean() == pytest.approx(1 / (1 + 5.0 * 0.2), abs=0.05)


def test_a_network_steps_forward_only():
    net = Network(_spec())
    net.exchange(0.0, _broadcast(0))
    with pytest.raises(ValueError, match="period 0 after period 0"):
        net.exchange(0.0, _broadcast(0))


def _run(mj, duration=2.0, **graph):
    mj["duration"] = duration
    mj["graph"].update(graph)
    setup = build(load_scenario(mj))
    return setup, simulate(setup, progress=False)


def test_a_perfect_network_reproduces_the_plain_law(mj):
    """Zero delays per link (which turns the network model on), no jitter, loss or
    switching: the same run as the paper's communication, to rounding (measured: bit for
    bit, the sums run in the same order)."""
    _, plain = _run(mj)
    setup, net = _run(mj, delays=[[0, 1, 0.0]])
    assert setup.network is not None and setup.links is not None
    a, b = plain.timeseries, net.timeseries
    np.testing.assert_allclose(b.pose, a.pose, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.torque, a.torque, rtol=0, atol=1e-8)
    np.testing.assert_allclose(b.estimates, a.estimates, rtol=0, atol=1e-9)
    assert b.link_active is not None and np.all(b.link_active == 1)
    assert b.robot_active is not None and np.all(b.robot_active == 1)
    assert a.link_active is None


def test_delivery_at_whole_periods_is_what_theorem_2s_history_hands_out():
    """Per-sender delays of whole control periods: what each receiver holds is exactly the
    history's s_i(t - delta_i) (:class:`.delay.MessageHistory`, the ideal plant's and the
    delayed MuJoCo path's), value and carried derivative, once the first message is in."""
    from coopmj.control.delay import MessageHistory

    per_sender = np.array([0.02, 0.05, 0.03])
    links = np.array([[0, 1], [1, 2]])
    spec = _spec(delays=np.column_stack([per_sender[links[:, 1]], per_sender[links[:, 0]]]))
    net, history = Network(spec), MessageHistory(per_sender, 1e-30)
    rng = np.random.default_rng(0)
    for k in range(40):
        s = rng.normal(size=(3, 2)) + 1j * 1e-30 * rng.normal(size=(3, 2))
        held, weights, _ = net.exchange(k * DT, s)
        expected = received(history, k * DT, s)
        history.push(k * DT, s)
        for row in range(3):
            for e in range(net.indptr[row], net.indptr[row + 1]):
                sender = net.sender[net.entry_channel[e]]
                if k * DT < per_sender[sender] - 1e-12:
                    assert weights[e] == 0.0  # nothing arrived yet
                    continue
                assert held[e, 0].real == pytest.approx(expected[sender, 0].real, abs=1e-12)
                assert held[e, 1].imag == pytest.approx(expected[sender, 1].imag, rel=1e-9)


def test_per_link_delays_match_theorem_2s_per_sender_delays_in_a_run(mj):
    """Whole runs, the network model against Theorem 2's path: equal per-link delays against
    the same scalar delay, and per-sender delays with the network turned on by another key.
    They differ only in the first delay (the history hands out the first broadcast, a link
    contributes nothing before its first message), a start-up difference that peaks and
    then decays. Measured over 3 s: at most 2.3 and 2.8 mm of pose (1.2 and 1.9 mm at the
    end), 0.27 and 0.77 mm of formation error."""
    links = [[0, 1], [1, 2], [2, 3], [0, 3]]
    for theorem2, network in (
        ({"delays": 0.03}, {"delays": [[i, j, 0.03] for i, j in links]}),
        (
            {"delays": [0.02, 0.05, 0.03, 0.04]},
            {"delays": [0.02, 0.05, 0.03, 0.04], "max_age": 100.0},
        ),
    ):
        _, a = _run(copy.deepcopy(mj), duration=3.0, **theorem2)
        setup, b = _run(copy.deepcopy(mj), duration=3.0, **network)
        assert setup.network is not None and a.metrics["diverged"] is None
        pose = np.abs(b.timeseries.pose - a.timeseries.pose).max(axis=(1, 2))
        assert pose.max() < 5e-3
        last_second = a.timeseries.time >= 2.0
        assert pose[last_second].max() < pose.max()  # the peak is behind: decaying
        form = np.abs(b.timeseries.formation_error - a.timeseries.formation_error)
        assert form.max() < 2e-3


def _lossy(mj):
    mj["graph"].update(
        packet_loss={"p_good_to_bad": 0.05, "p_bad_to_good": 0.3, "loss_in_bad": 0.8},
        jitter=0.05,
        switching={"link_failure_rate": 0.5, "dwell": 0.3},
        delays=[[0, 1, 0.02]],
    )
    mj["faults"] = [{"robot": 2, "at": 1.0, "kind": "stop_broadcasting"}]
    mj["graph"]["max_age"] = 0.2
    return mj


def test_a_lossy_run_repeats_bit_for_bit(mj):
    setup = build(load_scenario(_lossy(mj)))
    a = simulate(setup, progress=False)
    b = simulate(build(load_scenario(_lossy(copy.deepcopy(mj)))), progress=False)
    for name, x in a.timeseries.arrays().items():
        np.testing.assert_array_equal(getattr(b.timeseries, name), x, err_msg=name)
    m = a.metrics
    assert 0 < m["network_message_loss_fraction"] < 0.5
    assert 0 < m["network_link_uptime_fraction"] < 1
    assert m["robots_active_final"] == 3
    from coopmj.cli.run import summary

    text = summary(m)
    assert re.search(r"messages lost +0\.\d+\n", text)
    assert re.search(r"robots active at the end +3\n", text)
    # Another seed draws other losses.
    mj2 = _lossy(copy.deepcopy(mj))
    mj2["seed"] = 1
    c = simulate(build(load_scenario(mj2)), progress=False)
    assert c.metrics["network_messages_sent"] != m["network_messages_sent"]


def test_compiled_and_numpy_laws_agree_on_the_network(mj):
    """The compiled kernel (per-entry received values, cols = arange) and the numpy path
    (neighbour_sum) give the same closed loop, losses and all."""
    setup = build(load_scenario(_lossy(mj)))
    runs = []
    for compiled in (True, False):
        ctrl = build_controller(setup)
        plant = make_plant(setup, ctrl if compiled else OracleController.of(ctrl))
        assert plant.fused == compiled  # the oracle's law runs on the step-by-step path
        runs.append(simulate(setup, plant=plant, progress=False).timeseries)
    a, b = runs
    np.testing.assert_allclose(a.pose, b.pose, rtol=0, atol=1e-8)
    np.testing.assert_allclose(a.torque, b.torque, rtol=0, atol=1e-7)
    np.testing.assert_array_equal(a.link_active, b.link_active)
    np.testing.assert_array_equal(a.messages_received, b.messages_received)


def test_the_network_is_recorded_as_the_contract_says(mj):
    setup = build(load_scenario(_lossy(mj)))
    ts = simulate(setup, progress=False).timeseries
    e, n, m = len(setup.links), len(ts.time), setup.size
    assert ts.links.shape == (e, 2) and ts.links.dtype == float
    np.testing.assert_array_equal(ts.links, setup.links)
    assert ts.link_active.shape == (n, e) and ts.message_age.shape == (n, e, 2)
    assert ts.messages_received.shape == (n, m) and ts.robot_active.shape == (n, m)
    assert np.all(np.diff(ts.messages_received, axis=0) >= 0)
    after = ts.time >= 1.0
    np.testing.assert_array_equal(ts.robot_active[after, 2], 0)
    np.testing.assert_array_equal(ts.robot_active[~after, 2], 1)
    # Robot 2's neighbours' ages of it grow from its fault on.
    k = np.flatnonzero(np.any(setup.links == 2, axis=1))
    end = np.where(setup.links[k, 0] == 2, 1, 0)  # the other end holds robot 2's messages
    assert np.all(ts.message_age[-1, k, end] > 0.9)


def test_errors_count_only_active_robots(mj):
    """A removed robot that parks off its slot changes neither formation nor centroid
    errors: they are those of the other robots (centroid against the reference plus the
    mean of their offsets)."""
    from coopmj.sim.recorder import _active_errors

    offsets = np.array([[1.0, 0], [0, 1.0], [-1.0, 0], [0, -1.0]])
    ref = np.array([[2.0, 3.0, 0.5]])
    pose = np.concatenate([offsets + ref[0, :2], np.full((4, 1), 0.5)], axis=1)[None].copy()
    pose[0, 3, :] = [50.0, -20.0, 3.0]  # robot 3 far away and turned
    active = np.array([[1, 1, 1, 0]])
    f, c, h = _active_errors(pose, offsets, ref, active)
    assert f[0] == pytest.approx(0.0) and c[0] == pytest.approx(0.0) and h[0] == 0.0
    f, c, h = _active_errors(pose, offsets, ref, np.ones((1, 4)))
    assert f[0] > 40 and c[0] > 10 and h[0] == pytest.approx(2.5)


def test_halted_robots_coast_or_park_and_stop_adapting(mj):
    """stop_moving zeroes the wheel torques from its instant on (the robot coasts: the MJCF
    robot has almost no rolling resistance), remove brakes the robot to rest; both freeze
    that robot's estimates while the others carry on."""
    mj["duration"] = 3.0
    mj["faults"] = [
        {"robot": 0, "at": 1.0, "kind": "stop_moving"},
        {"robot": 2, "at": 1.5, "kind": "remove"},
    ]
    setup = build(load_scenario(mj))
    ts = simulate(setup, progress=False).timeseries
    for robot, at in ((0, 1.0), (2, 1.5)):
        after = ts.time >= at - 1e-9
        frozen = ts.estimates[after, robot]
        np.testing.assert_array_equal(frozen, np.broadcast_to(frozen[0], frozen.shape))
        assert np.any(ts.torque[~after, robot] != 0.0)
    coast = ts.time >= 1.0 - 1e-9
    np.testing.assert_array_equal(ts.torque[coast, 0], 0.0)
    assert abs(ts.velocity[-1, 0, 0]) > 0.9 * abs(ts.velocity[coast][0, 0, 0])
    park = ts.time >= 1.5 - 1e-9
    assert np.all(np.abs(ts.torque[park, 2]) <= 0.5 + 1e-12)
    assert abs(ts.velocity[-1, 2, 0]) < 0.05 * abs(ts.velocity[park][0, 2, 0])
    assert np.any(ts.torque[-1, [1, 3]] != 0.0)
    remove = np.any(setup.links == 2, axis=1)
    np.testing.assert_array_equal(ts.link_active[ts.time >= 1.5][:, remove], 0)
    np.testing.assert_array_equal(ts.link_active[:, ~remove], 1)


def test_a_network_run_replays(mj, tmp_path):
    """A run directory with the network's (e, ...) series loads for replay (the viewer's
    size checks know the links' dimension)."""
    from coopmj.sim.output import write_run
    from coopmj.viz.replay import load_replay

    setup = build(load_scenario(_lossy(mj)))
    run = write_run(tmp_path / "run", setup, simulate(setup, progress=False))
    replayed, ts = load_replay(run)
    np.testing.assert_array_equal(ts.links, setup.links)
    assert replayed.links is not None and ts.message_age.shape[1:] == (len(setup.links), 2)


def test_the_network_sweep_spans_loss_delay_and_jitter_and_every_point_builds():
    """scenarios/sweeps/network.yaml: at least 60 points (issue 14) over packet loss x delay
    x jitter, each a scenario that builds, with a network model wherever loss or jitter is
    set, and the damping on robot 0 only (the sweep's comment says why)."""
    from coopmj.scenario import build, load_scenario
    from coopmj.sweep.spec import load_spec

    from .conftest import SCENARIOS

    spec = load_spec(SCENARIOS / "sweeps" / "network.yaml")
    assert len(spec.points) >= 60
    assert spec.axis_keys == ["graph.packet_loss", "graph.delays", "graph.jitter"]
    for point in spec.points:
        setup = build(load_scenario(point.scenario))
        g = point.scenario["graph"]
        assert (setup.network is not None) == bool(g["packet_loss"] or g["jitter"])
        assert list(setup.controller.mu_for(setup.size)) == [0.1, 0.0, 0.0, 0.0, 0.0]


def test_the_lyapunov_sums_count_only_active_robots(mj):
    """With a robot removed, V of Theorem 1 and that of Lemma 3 sum over the robots left:
    equal to the per-robot terms of the active robots, and (the removed robot parks while
    the reference moves on) smaller than the sum over all of them once it has fallen
    behind."""
    from coopmj.control.lyapunov import lyapunov_dynamic, lyapunov_kinematic
    from coopmj.scenario import build, load_scenario
    from coopmj.sim.runner import simulate

    mj["faults"] = [{"robot": 3, "at": 1.0, "kind": "remove"}]
    setup = build(load_scenario(mj))
    ts = simulate(setup, progress=False).timeseries
    a_tilde = ts.params_true - ts.estimates
    per_robot = lyapunov_dynamic(ts.z, ts.e_nu, a_tilde, ts.params_true, setup.controller.Gamma)
    assert np.allclose(ts.lyapunov, (per_robot * ts.robot_active).sum(-1))
    assert np.allclose(ts.lyapunov_kinematic, (lyapunov_kinematic(ts.z) * ts.robot_active).sum(-1))
    late = ts.time > 2.0
    assert np.all(per_robot[late].sum(-1) > ts.lyapunov[late])

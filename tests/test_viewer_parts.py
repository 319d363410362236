"""The viewer's pieces without a browser: pacing against a fake clock, camera geometry,
robot scale, trails refilled from a recording, the charts' series (whole-run curves with a
time cursor, the torque chart, legends), colours for many robots."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest

from coopmj.palette import palette
from coopmj.scenario import build, load_scenario
from coopmj.viz.camera import MIN_HEIGHT, above_floor, recentred
from coopmj.viz.overlays import Trails, robot_scale, scene_bounds
from coopmj.viz.pacing import Pacer

ROOT = Path(__file__).resolve().parents[1]


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_live_source_keeps_real_time_at_60_hz_ticks(small):
    """Speed 1 with 10 ms control periods and 60 Hz ticks: after 10 s of (fake) wall time
    the plant is within one period of 10 s. Stepping ``speed x tick`` from wherever the
    last tick ended ran two periods per tick: 12 s."""
    from coopmj.viz.viewer import LiveSource

    small["duration"] = 30.0
    src = LiveSource(build(load_scenario(small)))
    clock = FakeClock()
    pacer = Pacer(clock)
    pacer.anchor(0.0, 1.0)
    for _ in range(600):
        clock.now += 1 / 60
        src.advance_to(pacer.due(src.clock), np.inf, lambda: None)
        pacer.record(src.clock)
    assert 10.0 - 0.01 - 1e-9 <= src.time <= 10.0 + 1e-9
    assert pacer.rate() == pytest.approx(1.0, abs=0.01)


class SteppedSource:
    """Whole steps of ``dt``, never past the target, as LiveSource steps; ``cost`` fake
    wall seconds per step (a slow plant)."""

    def __init__(self, clock: FakeClock, dt: float, cost: float = 0.0):
        self.clock_, self.dt, self.cost, self.clock = clock, dt, cost, 0.0

    def advance_to(self, t: float, deadline: float) -> None:
        while self.clock + self.dt <= t + 1e-9 and self.clock_.now < deadline:
            self.clock += self.dt
            self.clock_.now += self.cost


def test_pacer_speed_changes_and_slow_plants():
    clock = FakeClock()
    pacer, src = Pacer(clock), SteppedSource(clock, 0.01)
    pacer.anchor(0.0, 1.0)

    def play(seconds: float) -> None:
        end = clock.now + seconds
        while clock.now < end - 1e-9:
            clock.now += 1 / 60
            src.advance_to(pacer.due(src.clock), clock.now + 0.03)
            pacer.record(src.clock)

    play(5.0)
    assert src.clock == pytest.approx(5.0, abs=0.011)
    pacer.anchor(src.clock, 3.0)  # the speed slider
    play(5.0)
    assert src.clock == pytest.approx(20.0, abs=0.011)
    assert pacer.rate() == pytest.approx(3.0, abs=0.02)
    # A plant that costs 4 ms of wall time per 10 ms step cannot do 3x: it runs as fast as
    # its 30 ms budget per tick allows, and the measured rate says so.
    src.cost = 0.004
    play(5.0)
    slow = pacer.rate()
    assert slow is not None and 1.0 < slow < 3.0
    # Fast again: no race to catch up the backlog, at most max_lag of it.
    src.cost, before = 0.0, src.clock
    play(1.0)
    assert src.clock - before <= 3.0 * (1.0 + pacer.max_lag) + 0.011


def test_pacer_rate_starts_over_on_a_jump():
    """A seek back is no negative speed: the anchor resets what the rate is measured on."""
    clock = FakeClock()
    pacer = Pacer(clock)
    pacer.anchor(0.0, 1.0)
    for k in range(1, 61):
        clock.now += 1 / 60
        pacer.record(k / 60)
    pacer.anchor(0.0)  # seek back to 0
    assert pacer.rate() is None
    for k in range(1, 31):
        clock.now += 1 / 60
        pacer.record(k / 60)
    assert pacer.rate() == pytest.approx(1.0)


def test_camera_is_lifted_above_the_floor():
    look = np.array([1.0, 2.0, 0.1])
    below = np.array([1.0, -2.0, -1.5])
    d = np.linalg.norm(below - look)
    p, a = above_floor(below, look)
    assert p[2] >= MIN_HEIGHT * d - 1e-12 and p[2] > 0
    assert np.linalg.norm(p - a) == pytest.approx(d)  # orbit distance kept
    assert np.allclose(a, look)
    assert np.allclose((p - a)[:2] / np.linalg.norm((p - a)[:2]), [0, -1])  # azimuth kept
    assert above_floor(np.array([1.0, -2.0, 1.0]), look) is None
    p, a = above_floor(np.array([0.0, -3.0, 1.0]), np.array([0.0, 0.0, -0.5]))  # panned under
    assert a[2] == 0.0 and p[2] == pytest.approx(1.5)


def test_recentring_keeps_direction_and_distance():
    p, a = recentred(np.array([5.0, 1.0, 3.0]), np.array([5.0, 4.0, 0.1]), np.zeros(2))
    assert np.allclose(a, [0.0, 0.0, 0.1]) and np.allclose(p, [0.0, -3.0, 3.0])


def test_robots_are_drawn_large_enough_on_the_papers_circle():
    """The paper's 40 m circle: 0.2 m robots are drawn with a diameter of at least 2 % of
    the scene's width, yet no two robots in their slots would touch; the main job's
    robots are drawn life size."""
    from coopmj.viz.mjviser import robot_extent
    from coopmj.viz.overlays import PoseScene

    fig3 = build(load_scenario(ROOT / "scenarios/paper_fig3.yaml"))
    view = PoseScene(fig3)
    radius, _height = robot_extent(view.model, view.index)
    assert 0.1 < radius < 0.3
    s = robot_scale(fig3, radius)
    half = scene_bounds(fig3)[1]
    assert 2 * s * radius >= 0.02 * 2 * half - 1e-9
    offsets = fig3.offsets
    gaps = np.linalg.norm(offsets[:, None] - offsets[None], axis=2)
    assert 2 * s * radius < np.min(gaps[gaps > 0])
    main = build(load_scenario(ROOT / "scenarios/mujoco_circle.yaml"))
    assert robot_scale(main, radius) == 1.0


def test_scaled_robots_stand_on_the_floor():
    """Scaled about the chassis's vertical axis at floor level: the wheels' lowest points
    stay on the floor, the chassis stays where the robot is."""
    import viser

    from coopmj.viz.mjviser import RobotMeshes
    from coopmj.viz.overlays import PoseScene

    fig3 = build(load_scenario(ROOT / "scenarios/paper_fig3.yaml"))
    view = PoseScene(fig3)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        lows = {}
        for s in (1.0, 3.0):
            meshes = RobotMeshes(server, view.model, view.index, palette(5), f"/r{s:g}", s)
            meshes.update(view.data)
            low = np.inf
            for handle, _bodies in meshes._parts:
                q = np.asarray(handle.batched_wxyzs)[0]
                from viser import transforms as tf

                rot = tf.SO3(q).as_matrix()
                pts = np.asarray(handle.vertices) @ rot.T + np.asarray(handle.batched_positions)[0]
                low = min(low, float(pts[:, 2].min()))
            lows[s] = low
        assert lows[3.0] == pytest.approx(lows[1.0], abs=0.02)
    finally:
        server.stop()


def test_trails_refill_from_a_recording():
    trails = Trails(2, seconds=5.0, length=60)
    times = np.arange(0.0, 20.0, 0.02)
    xy = np.stack([np.column_stack([times, times * 0 + j]) for j in range(2)], axis=1)
    k = int(np.searchsorted(times, 12.0))
    trails.fill(times[: k + 1], xy[: k + 1])
    pts = trails.points()
    assert pts.shape[1] >= 50
    assert pts[0, -1, 0] == pytest.approx(12.0) and pts[0, 0, 0] == pytest.approx(7.0, abs=0.1)
    assert np.all(np.diff(pts[0, :, 0]) > 0)


def test_palette_gives_every_robot_its_own_colour():
    for m in (4, 10, 12, 40):
        colours = palette(m)
        assert colours.shape == (m, 3)
        assert len({tuple(c) for c in colours}) == m
    assert np.array_equal(palette(4), palette(10)[:4])


@pytest.fixture
def recording(small):
    from coopmj.sim.runner import simulate

    small["duration"] = 2.0
    small["robots"]["count"] = 8
    setup = build(load_scenario(small))
    return setup, simulate(setup).timeseries


def test_replay_charts_hold_the_whole_run_and_a_cursor(recording):
    import viser

    from coopmj.viz.plots import Plots

    setup, series = recording
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        plots = Plots(server.gui, setup, palette(setup.size), series)
        for t in (0.0, 0.7, 2.0):
            for data in plots.series(t):
                x, *curves, cursor = data
                assert x[0] == 0.0 and x[-1] == pytest.approx(2.0)  # the whole run
                at = np.flatnonzero(np.isfinite(cursor))
                assert len(at) == 2 and np.all(x[at] == t) and cursor[at[1]] > cursor[at[0]]
                assert all(np.all(np.isnan(c[at])) for c in curves)
                assert np.all(np.diff(x) >= 0)
        titles = [h._impl.props.title for h in plots._handles]
        assert titles[3].startswith("wheel torque")
    finally:
        server.stop()


def test_charts_have_legends_for_any_count_and_a_torque_chart(mj):
    import viser

    from coopmj.viz.plots import Plots

    mj["robots"]["count"] = 12
    setup = build(load_scenario(mj))
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        plots = Plots(server.gui, setup, palette(12), None)
        legends = [h._impl.props.legend for h in plots._handles]
        assert all(legend and legend["show"] for legend in legends)
        series = [h._impl.props.series for h in plots._handles]
        assert [len(s) for s in series] == [3, 25, 25, 1 + 12 + 1]  # x, ..., torque limit
        assert series[3][-1]["label"] == "limit"
        plots.history.add(
            0.0, (1.0, 1.0), np.ones((12, 2)), np.ones((12, 2)), np.full((12, 2), -0.7)
        )
        torque = plots.series(0.0)[3]
        assert np.all(torque[1] == 0.7) and np.all(torque[-1] == 0.5)
    finally:
        server.stop()


def test_loop_keeps_real_time_at_speed_1(small):
    """The loop on a light scenario, real clock, no browser: over 3 s, simulated time
    advances at most 10 % faster than wall time (it ran 20 % fast), and is not stalled
    (the lower bound is loose: a loaded 2-core host slows the plant, and
    benchmarks/viewer_pacing.py gives the number)."""
    import viser

    from coopmj.viz.viewer import LiveSource, Viewer, ViewerCommand

    small["duration"] = 60.0
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    viewer = Viewer(server, LiveSource(build(load_scenario(small))), "small")
    stop = threading.Event()
    loop = threading.Thread(target=viewer.run, args=(stop,), daemon=True)
    try:
        loop.start()
        viewer.commands.put((ViewerCommand.TOGGLE, None))
        time.sleep(1.0)
        w0, s0 = time.perf_counter(), viewer.src.time
        time.sleep(3.0)
        w1, s1 = time.perf_counter(), viewer.src.time
    finally:
        stop.set()
        loop.join(timeout=10)
        server.stop()
    ratio = (s1 - s0) / (w1 - w0)
    assert 0.2 < ratio < 1.1, ratio


# -- the network (issue 14): a made-up record on a real run, tests/network_series.py


def test_held_age_is_the_stalest_message_over_the_links_up():
    from coopmj.sim.network_state import held_age

    links = np.array([[0, 1], [1, 2]])
    age = np.array([[0.1, 0.2], [0.3, 0.4]])  # [link, end]: 0 at robot i, 1 at robot j
    assert np.allclose(held_age(links, np.array([1, 1]), age, 3), [0.1, 0.3, 0.4])
    down = held_age(links, np.array([1, 0]), age, 3)  # (1, 2) down: 1 holds 0.2 of 0
    assert np.allclose(down[:2], [0.1, 0.2]) and np.isnan(down[2])
    age[0, 0] = np.nan  # robot 0 has nothing of 1 yet
    assert np.isnan(held_age(links, np.array([1, 1]), age, 3)[0])


def test_links_up_are_drawn_and_the_others_parked_under_the_floor():
    from coopmj.viz.overlays import HIDDEN_Z, cross_segments, link_segments

    xy = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    seg = link_segments(np.array([[0, 1], [1, 2]]), np.array([True, False]), xy, 0.15)
    assert np.allclose(seg[0], [[0, 0, 0.15], [1, 0, 0.15]])
    assert np.all(seg[1, :, 2] == HIDDEN_Z) and np.allclose(seg[1, 0], seg[1, 1])
    x = cross_segments(xy, np.array([False, True, False]), 0.5, 0.3).reshape(3, 2, 2, 3)
    assert np.all(x[[0, 2], ..., 2] == HIDDEN_Z) and np.all(x[1, ..., 2] == 0.3)
    assert np.allclose(x[1].reshape(4, 3)[:, :2].mean(axis=0), xy[1])  # centred on robot 1
    assert np.allclose(np.linalg.norm(x[1, :, 1] - x[1, :, 0], axis=1), np.sqrt(2))


def test_live_network_state_reads_the_contract():
    from types import SimpleNamespace

    from coopmj.sim.network_state import live

    links = np.array([[0.0, 1.0], [1.0, 2.0]])
    extras = {
        "link_active": np.array([1.0, 0.0]),
        "message_age": np.array([[0.1, 0.2], [0.3, 0.4]]),
        "messages_received": np.array([3.0, 5.0, 2.0]),
        "robot_active": np.array([1.0, 1.0, 0.0]),
    }
    state = live(SimpleNamespace(links=links, size=3), extras)
    assert state is not None
    assert state.active_links.tolist() == [[0, 1]] and state.dropped.tolist() == [2]
    assert np.allclose(state.held_age()[:2], [0.1, 0.2])
    assert live(SimpleNamespace(links=None, size=3), extras) is None  # no network model
    assert live(SimpleNamespace(links=links, size=3), {}) is None  # a plant without it


@pytest.fixture
def network_run(small, tmp_path):
    """A run directory of the small scenario whose series carries the made-up network."""
    from coopmj.sim.output import write_run
    from coopmj.sim.runner import simulate

    from .network_series import with_network

    small["duration"] = 2.0
    setup = build(load_scenario(small))
    result = simulate(setup, progress=False)
    run = write_run(tmp_path / "run", setup, result)
    with_network(result.timeseries).save(run / "timeseries.npz")
    return run


def _drawn(points: np.ndarray) -> int:
    from coopmj.viz.overlays import HIDDEN_Z

    return int(np.sum(np.any(np.asarray(points)[..., 2] != HIDDEN_Z, axis=-1)))


def test_replay_draws_the_links_up_and_crosses_out_dropped_robots(network_run):
    import viser

    from coopmj.sim.network_state import held_age
    from coopmj.viz.replay import load_replay
    from coopmj.viz.viewer import ReplaySource, Viewer

    from .network_series import DROPPED, drop_index

    setup, ts = load_replay(network_run)
    assert ts.links is not None and ts.link_active is not None  # kept through the npz
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        viewer = Viewer(server, ReplaySource(setup, ts), "net")
        scene = viewer.scene
        k_drop = drop_index(ts)
        ups = set()
        for k in range(0, len(ts), 7):
            viewer.src.seek(float(ts.time[k]))
            frame = viewer.src.frame()
            viewer._push_scene(frame, labels=True)
            up = int(ts.link_active[k].sum())
            ups.add(up)
            assert _drawn(scene._edges.points) == up, k
            out = k >= k_drop
            assert _drawn(scene._crosses.points) == (2 if out else 0), k
            assert scene._labels[DROPPED].text.endswith("(dropped out)") == out
            assert f"| links up | {up} of 5 |" in viewer.readout(frame)
        assert len(ups) >= 3
        charts = viewer.plots.series(1.0)
        assert len(charts) == 5
        x, *ages, cursor = charts[4]
        keep = np.isfinite(cursor) == False  # noqa: E712 - the curve's own samples
        idx = np.searchsorted(ts.time, x[keep])
        want = held_age(ts.links, ts.link_active, ts.message_age, 4)[idx]
        assert np.allclose(np.column_stack(ages)[keep], want, equal_nan=True)
        assert np.isnan(want[-1, DROPPED]) and np.isfinite(want[-1, 0])
    finally:
        server.stop()


def test_replay_without_a_network_draws_the_graph(recording):
    import viser

    from coopmj.viz.viewer import ReplaySource, Viewer

    setup, ts = recording
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        viewer = Viewer(server, ReplaySource(setup, ts), "plain")
        viewer.src.seek(1.0)
        frame = viewer.src.frame()
        assert frame.network is None
        viewer._push_scene(frame, labels=True)
        assert _drawn(viewer.scene._edges.points) == len(setup.graph.edges)
        assert _drawn(viewer.scene._crosses.points) == 0
        assert len(viewer.plots.series(1.0)) == 4 and "links up" not in viewer.readout(frame)
    finally:
        server.stop()


def test_replay_refuses_more_links_than_pairs_of_robots(network_run):
    from coopmj.viz.replay import ReplayError, load_replay

    path = network_run / "timeseries.npz"
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["links"] = np.zeros((7, 2))  # four robots make six pairs
    np.savez(path, **arrays)
    with pytest.raises(
        ReplayError, match=r"links has shape \(7, 2\): larger than a run .*, at most 6 links\)"
    ):
        load_replay(network_run)


def test_live_viewer_reads_the_network_from_the_snapshots(small):
    """The live path of the contract on a stand-in: a setup with ``links`` and a plant
    whose snapshots carry the network's extras (the network model itself is not used)."""
    import dataclasses

    import viser

    from coopmj.scenario.build import Setup
    from coopmj.viz.viewer import LiveSource, Viewer

    from .network_series import LINKS

    @dataclasses.dataclass(frozen=True)
    class NetSetup(Setup):
        links: np.ndarray | None = None

    base = build(load_scenario(small))
    setup = NetSetup(**{f.name: getattr(base, f.name) for f in dataclasses.fields(base)},
                     links=LINKS.astype(float))  # fmt: skip

    def extras(t: float) -> dict[str, np.ndarray]:
        robots = np.array([1.0, 1.0, 1.0, 0.0 if t > 1.0 else 1.0])
        up = np.array([1.0, 0.0 if t > 0.5 else 1.0, 1.0, 1.0, 1.0])
        up *= robots[LINKS[:, 0]] * robots[LINKS[:, 1]]
        age = 0.05 + 0.01 * np.arange(10.0).reshape(5, 2)
        return {"link_active": up, "message_age": age,
                "messages_received": np.full(4, 10 * t), "robot_active": robots}  # fmt: skip

    source = LiveSource(setup)
    snapshot = source.plant.snapshot

    def with_network():
        snap = snapshot()
        snap.extras.update(extras(snap.t))
        return snap

    source.plant.snapshot = with_network  # type: ignore[method-assign]
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        viewer = Viewer(server, source, "live")
        assert len(viewer.plots._handles) == 5  # and the message ages
        source.advance_to(1.5, np.inf, viewer._sample)
        frame = source.frame()
        viewer._push_scene(frame, labels=True)
        viewer._push_plots(frame)
        assert _drawn(viewer.scene._edges.points) == 2  # (0, 1) and the chord (0, 2)
        assert _drawn(viewer.scene._crosses.points) == 2  # robot 3's x
        x, *ages = viewer.plots.series(frame.t)[4]
        # age[k, side] = 0.05 + 0.01 (2 k + side); robot 3 held 0.10 of 2, 0.12 of 0
        assert np.isnan(ages[3][-1]) and ages[3][0] == pytest.approx(0.12)
        assert ages[0][-1] == pytest.approx(0.13)  # 0 holds 0.05 of 1 and 0.13 of 2
        assert "| robots dropped out | 3 |" in viewer.readout(frame)
    finally:
        server.stop()


def test_live_viewer_draws_a_real_network_run(mj):
    """The live path end to end on the network model itself (MuJoCo): a chord that a
    schedule switches on at 0.5 s and robot 3 removed at 1 s. The scene draws exactly the
    links the plant reports up, crosses out robot 3, and the read-out names it."""
    import viser

    from coopmj.viz.viewer import LiveSource, Viewer

    mj["graph"]["switching"] = [
        {"at": 0.0, "edges": [[0, 1], [1, 2], [2, 3], [0, 3]]},
        {"at": 0.5, "edges": [[0, 1], [1, 2], [2, 3], [0, 3], [0, 2]]},
    ]
    mj["faults"] = [{"robot": 3, "at": 1.0, "kind": "remove"}]
    setup = build(load_scenario(mj))
    assert setup.links is not None and len(setup.links) == 5
    source = LiveSource(setup)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        viewer = Viewer(server, source, "live")
        assert len(viewer.plots._handles) == 5  # the message-age chart too
        source.advance_to(1.5, np.inf, viewer._sample)
        frame = source.frame()
        assert frame.network is not None
        up = frame.network.link_active
        # (0, 2) up since 0.5 s; robot 3's two links down since its removal
        assert up.sum() == 3 and not up[np.any(frame.network.links == 3, axis=1)].any()
        viewer._push_scene(frame, labels=True)
        assert _drawn(viewer.scene._edges.points) == 3
        assert _drawn(viewer.scene._crosses.points) == 2  # robot 3's x: two strokes
        assert "| robots dropped out | 3 |" in viewer.readout(frame)
    finally:
        server.stop()


def test_the_message_age_chart_marks_max_age(mj):
    """With graph.max_age the viewer's message-age chart carries it as a constant series,
    as the torque chart carries the torque limit."""
    import viser

    from coopmj.viz.viewer import LiveSource, Viewer

    mj["graph"]["max_age"] = 0.3
    mj["faults"] = [{"robot": 1, "at": 0.5, "kind": "stop_broadcasting"}]
    source = LiveSource(build(load_scenario(mj)))
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        viewer = Viewer(server, source, "live")
        source.advance_to(1.0, np.inf, viewer._sample)
        frame = source.frame()
        viewer._push_plots(frame)
        x, *ages = viewer.plots.series(frame.t)[4]
        assert len(ages) == 4 + 1 and np.all(ages[-1] == 0.3)
    finally:
        server.stop()

"""The figures of a run (coopmj/figures/): one colour per robot named outside the axes
(legend, or a colour bar past ten robots), the errors split by unit with the expect bounds,
the estimates as relative errors, the control effort with the torque limit and the
saturation/slip timeline, units on every axis; ``run --format`` and ``coopmj plot``."""

from __future__ import annotations

import copy
import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import LineCollection

from coopmj.cli import main
from coopmj.figures import effort, errors, estimates, paths
from coopmj.figures.inputs import FigureInputs
from coopmj.figures.style import LEGEND_MAX
from coopmj.figures.write import FIGURES, write_figures
from coopmj.scenario import build, load_scenario
from coopmj.sim.runner import simulate

from .conftest import SMALL

EXPECT = {"after": 0.4, "formation_error_below": 0.9, "heading_error_below": 0.25}


def _scenario(m: int = 4, duration: float = 0.6) -> dict:
    s = copy.deepcopy(SMALL)
    s["duration"] = duration
    s["robots"]["count"] = m
    s["expect"] = {**EXPECT, "after": min(EXPECT["after"], duration / 2)}
    return s


@pytest.fixture(scope="module")
def run4():
    setup = build(load_scenario(_scenario()))
    result = simulate(setup, progress=False)
    return result.timeseries, FigureInputs.of(setup, result.metrics)


@pytest.fixture(autouse=True)
def _close_figures():
    """Close what a test drew: the tests inspect figures from the drawing modules, which
    leave closing to their caller (figures.style.save); left open, they pile up."""
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def _labels(fig) -> list[str]:
    return [t.get_text() for leg in fig.legends for t in leg.get_texts()]


def test_one_legend_entry_per_robot_outside_the_axes(run4):
    ts, inputs = run4
    fig = paths.draw(ts, inputs)
    robots = [x for x in _labels(fig) if x.startswith("robot")]
    assert robots == [f"robot {j}" for j in range(4)]
    assert all("start" not in x for x in robots) and "start" in _labels(fig)
    # figure legends, not axes legends: outside every axes
    assert fig.legends and all(ax.get_legend() is None for ax in fig.axes)
    lines = [line for line in fig.axes[0].get_lines() if len(line.get_xdata()) == len(ts)]
    colours = {tuple(np.round(line.get_color(), 3)) for line in lines[1:5]}  # the 4 paths
    assert len(colours) == 4  # a colour each


def test_a_colour_bar_past_ten_robots():
    m = LEGEND_MAX + 2
    setup = build(load_scenario(_scenario(m, duration=0.1)))
    result = simulate(setup, progress=False)
    fig = estimates.draw(result.timeseries, FigureInputs.of(setup, result.metrics))
    assert not any(x.startswith("robot ") for x in _labels(fig))
    bars = [ax for ax in fig.axes if ax.get_ylabel() == "robot index"]
    assert len(bars) == 1
    assert [int(float(t.get_text())) for t in bars[0].get_yticklabels()] == list(range(m))


def test_graph_edges_are_neutral_and_start_markers_drawn(run4):
    ts, inputs = run4
    fig = paths.draw(ts, inputs)
    world = fig.axes[0]
    edge_lines = [line for line in world.get_lines() if len(line.get_xdata()) == 2]
    assert len(edge_lines) == paths.SNAPSHOTS * len(inputs.edges)
    assert {line.get_color() for line in edge_lines} == {"0.55"}
    starts = world.collections[-2].get_offsets()  # the start markers, then the end ones
    np.testing.assert_allclose(starts, ts.pose[0, :, :2])


def test_the_transient_panel_is_the_offset_from_the_slot(run4):
    ts, inputs = run4
    ax = paths.draw(ts, inputs).axes[1]
    line = ax.get_lines()[0]
    want = ts.pose[:, 0, :2] - ts.reference[:, :2] - inputs.offsets[0]
    np.testing.assert_allclose(np.column_stack([line.get_xdata(), line.get_ydata()]), want)
    assert ax.get_xlabel().endswith("[m]") and ax.get_ylabel().endswith("[m]")


def test_errors_split_by_unit_with_the_expect_bounds(run4):
    ts, inputs = run4
    assert inputs.after == 0.3
    fig = errors.draw(ts, inputs)
    metres, radians = fig.axes[:2]
    assert "[m]" in metres.get_ylabel() and "[rad]" in radians.get_ylabel()
    for ax, bound in ((metres, 0.9), (radians, 0.25)):
        segments = [seg for c in ax.collections if isinstance(c, LineCollection)
                    for seg in c.get_segments()]  # fmt: skip
        assert any(
            np.allclose(seg[:, 1], bound) and np.isclose(seg[0, 0], inputs.after)
            for seg in segments
        )
        after = [line for line in ax.get_lines() if list(line.get_xdata()) == [inputs.after] * 2]
        assert len(after) == 1
    # the metre axis draws the formation and centroid errors, the radian one the heading
    np.testing.assert_allclose(metres.get_lines()[0].get_ydata(), ts.formation_error)
    np.testing.assert_allclose(radians.get_lines()[0].get_ydata(), ts.heading_error)


def test_estimates_are_relative_errors_against_the_effective_values(run4):
    ts, inputs = run4
    fig = estimates.draw(ts, inputs)
    mass, inertia = fig.axes[0], fig.axes[2]
    want = 100 * (ts.estimates - ts.params_true) / ts.params_true
    np.testing.assert_allclose(mass.get_lines()[1].get_ydata(), want[:, 1, 0])
    np.testing.assert_allclose(inertia.get_lines()[3].get_ydata(), want[:, 3, 1])
    assert "[%]" in mass.get_ylabel()


def test_intervals_of_flags():
    t = np.arange(6) * 0.5
    got = effort.intervals(t, np.array([0, 1, 1, 0, 0, 1], bool))
    assert got == [(0.5, 1.0), (2.5, 0.5)]
    assert effort.intervals(t, np.zeros(6, bool)) == []


def test_effort_draws_the_limit_and_the_saturation_timeline(run4):
    ts, inputs = run4
    sat = np.zeros(ts.torque.shape)
    sat[3:7, 2, 1] = 1  # robot 2's left wheel, samples 3-6
    slip = np.zeros(ts.torque.shape)
    slip[10:12, 0, 0] = 0.5
    ts = dataclasses.replace(
        ts, saturated=sat, wheel_slip=slip, floor_contact=np.zeros(sat.shape[:2])
    )
    inputs = dataclasses.replace(inputs, torque_limit=0.5, slip_threshold=0.02)
    fig = effort.draw(ts, inputs)
    right, left, timeline = fig.axes[:3]
    for ax in (right, left):
        levels = sorted(
            line.get_ydata()[0] for line in ax.get_lines() if len(line.get_ydata()) == 2
        )
        assert levels == [-0.5, 0.5] and ax.get_ylabel().endswith("[N m]")
    spans = list(timeline.collections)
    assert len(spans) == 2  # one span of robot 2 (saturated), one of robot 0 (slip)
    ys = sorted(c.get_paths()[0].vertices[:, 1].min() for c in spans)
    assert ys == pytest.approx([-0.4, 2.0])  # slip in robot 0's lower half, saturation row 2
    x0 = min(c.get_paths()[0].vertices[:, 0].min() for c in spans)
    assert x0 == pytest.approx(ts.time[3])


def test_effort_on_the_ideal_plant_has_no_timeline(run4):
    ts, inputs = run4
    assert ts.saturated is None
    assert len(effort.draw(ts, inputs).axes) == 2  # the two wheels' torques


_UNIT = re.compile(r"\[.+\]")


def test_every_axis_has_a_label_with_a_unit(run4, tmp_path):
    ts, inputs = run4
    from coopmj.figures import convergence, lyapunov

    for module in (paths, errors, estimates, convergence, effort, lyapunov):
        fig = module.draw(ts, inputs)
        for ax in fig.axes:
            if ax.get_ylabel() == "robot index":  # the colour bar: an index, no unit
                continue
            assert _UNIT.search(ax.get_ylabel()), (module.__name__, ax.get_ylabel())
            bottom = ax.get_subplotspec().is_last_row()
            if bottom:
                assert _UNIT.search(ax.get_xlabel()), (module.__name__, ax.get_xlabel())


def _files(path: Path, fmt: str) -> set[str]:
    return {p.name for p in path.iterdir() if p.suffix == f".{fmt}"}


def test_run_format_and_plot_redraw_the_same_figures(tmp_path, capsys):
    import yaml

    scenario = tmp_path / "s.yaml"
    scenario.write_text(yaml.safe_dump(_scenario(duration=0.4)))
    run = tmp_path / "run"
    assert main(["run", str(scenario), "--out", str(run), "--quiet", "--format", "svg"]) == 0
    want = {f"{stem}.svg" for stem in FIGURES}
    assert _files(run, "svg") == want and not _files(run, "png")
    assert main(["plot", str(run), "--format", "pdf"]) == 0
    assert _files(run, "pdf") == {f"{stem}.pdf" for stem in FIGURES}
    assert all((run / f"{stem}.pdf").read_bytes().startswith(b"%PDF") for stem in FIGURES)
    assert main(["plot", str(run), "--out", str(tmp_path / "again"), "--format", "svg"]) == 0
    assert _files(tmp_path / "again", "svg") == want
    assert not [p for p in (tmp_path / "again").iterdir() if p.name.startswith(".")]
    # drawn from the run directory alone: the same figures as the run drew
    redrawn = (tmp_path / "again" / "errors.svg").read_text()
    assert redrawn == (run / "errors.svg").read_text()


@pytest.fixture
def run_dir(tmp_path):
    setup = build(load_scenario(_scenario(duration=0.2)))
    from coopmj.sim.output import write_run

    return write_run(tmp_path / "run", setup, simulate(setup, progress=False))


@pytest.mark.parametrize(
    "damage, args, message",
    [
        (None, ["--format", "jpg"], "--format must be one of png, pdf, svg, not 'jpg'"),
        ("rm metrics.json", [], "not a run directory (no metrics.json)"),
        ("rm timeseries.npz", [], "not a run directory (no timeseries.npz)"),
        ("metrics.json", [], "metrics.json: not JSON"),
        ("timeseries.npz", [], "timeseries.npz: not a zip file"),
        ("scenario.yaml", [], "scenario.yaml:"),
        (None, ["--out", "FILE"], "exists and is not a directory"),
    ],
)
def test_plot_refuses_in_one_line(run_dir, tmp_path, capsys, damage, args, message):
    if damage is not None and damage.startswith("rm "):
        (run_dir / damage[3:]).unlink()
    elif damage is not None:
        (run_dir / damage).write_text("robots: [\n")
    (tmp_path / "FILE").write_text("")
    args = [str(tmp_path / "FILE") if a == "FILE" else a for a in args]
    capsys.readouterr()
    assert main(["plot", str(run_dir), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not _files(run_dir, "png")


def test_plot_refuses_a_missing_directory(tmp_path, capsys):
    assert main(["plot", str(tmp_path / "none")]) == 2
    assert "none: no such directory" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args, message",
    [
        (["--format", "tiff"], "--format must be one of png, pdf, svg, not 'tiff'"),
        (["--fps", "12"], "--fps sets the video's frames: give --video FILE too"),
    ],
)
def test_run_refuses_bad_figure_and_video_options_before_running(tmp_path, capsys, args, message):
    import yaml

    scenario = tmp_path / "s.yaml"
    scenario.write_text(yaml.safe_dump(_scenario()))
    assert main(["run", str(scenario), "--out", str(tmp_path / "r"), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "r").exists()


def test_write_figures_refuses_an_unknown_format(run4, tmp_path):
    ts, inputs = run4
    with pytest.raises(ValueError, match="format must be one of"):
        write_figures(ts, inputs, tmp_path, "jpg")


# -- the network (issue 14): a made-up record on a real run, tests/network_series.py


@pytest.fixture(scope="module")
def net4(run4):
    from .network_series import with_network

    ts, inputs = run4
    return with_network(ts), inputs


def _edge_segments(fig) -> list:
    return [line for line in fig.axes[0].get_lines() if len(line.get_xdata()) == 2]


def test_paths_draw_only_the_links_up_at_each_snapshot(net4):
    ts, inputs = net4
    fig = paths.draw(ts, inputs)
    ks = [min(len(ts) - 1, int(round(f * (len(ts) - 1)))) for f in np.linspace(0, 1, 6)]
    up = [int(ts.link_active[k].sum()) for k in ks]
    assert len(set(up)) > 1  # the record does change between the snapshots
    assert len(_edge_segments(fig)) == sum(up) < paths.SNAPSHOTS * len(ts.links)
    drawn = {(tuple(line.get_xdata()), tuple(line.get_ydata())) for line in _edge_segments(fig)}
    for k in ks:  # each segment joins the two ends of a link up then
        for i, j in ts.links[ts.link_active[k] > 0.5].astype(int):
            xy = ts.pose[k, [i, j], :2]
            assert (tuple(xy[:, 0]), tuple(xy[:, 1])) in drawn
    assert "paths; links up then" in fig.axes[0].get_title()


def test_paths_mark_where_a_robot_dropped_out(net4, run4):
    from .network_series import DROPPED, drop_index

    ts, inputs = net4
    fig = paths.draw(ts, inputs)
    marks = [c for c in fig.axes[0].collections if c.get_paths() and len(c.get_offsets()) == 1]
    assert len(marks) == 1
    k = drop_index(ts)
    assert np.allclose(marks[0].get_offsets()[0], ts.pose[k, DROPPED, :2])
    assert "dropped out" in _labels(fig)
    plain = paths.draw(*run4)  # no network: the graph's edges at every snapshot, no mark
    assert "dropped out" not in _labels(plain)
    assert len(_edge_segments(plain)) == paths.SNAPSHOTS * len(run4[1].edges)


def test_network_figure_shows_uptime_ages_rates_and_the_dropout(net4):
    from coopmj.figures import network
    from coopmj.palette import palette

    from .network_series import DROPPED, drop_index

    ts, inputs = net4
    fig = network.draw(ts, inputs)
    up, age, rate = fig.axes[:3]
    y = up.get_lines()[0].get_ydata()
    assert np.allclose(y, ts.link_active.mean(axis=1))
    assert y.min() < 1.0 and y.max() > y.min()
    t_drop = ts.time[drop_index(ts)]
    colour = tuple(palette(4)[DROPPED] / 255.0)
    for ax in (up, age, rate):
        vlines = [line for line in ax.get_lines() if np.ptp(line.get_xdata()) == 0]
        assert len(vlines) == 1 and vlines[0].get_xdata()[0] == t_drop
        assert np.allclose(vlines[0].get_color()[:3], colour)
    ages = [line.get_ydata() for line in age.get_lines()[:4]]
    gone = ages[DROPPED][drop_index(ts) :]  # no link up: nothing held
    assert np.all(np.isnan(gone)) and np.isfinite(ages[0][-1])
    for ax in fig.axes[:3]:
        assert _UNIT.search(ax.get_ylabel())


def test_the_network_figure_is_written_for_a_network_run_only(net4, run4, tmp_path):
    (tmp_path / "net").mkdir()
    (tmp_path / "plain").mkdir()
    names = write_figures(*net4, tmp_path / "net")
    assert names[-1] == "network.png" and (tmp_path / "net" / "network.png").is_file()
    assert "network.png" not in write_figures(*run4, tmp_path / "plain")
    from coopmj.figures import network

    with pytest.raises(ValueError, match="network model"):
        network.draw(*run4)


def test_plot_draws_the_network_figure_of_a_network_run(run_dir, capsys):
    from coopmj.sim.timeseries import Timeseries

    from .network_series import with_network

    assert main(["plot", str(run_dir)]) == 0
    assert "network.png" not in _files(run_dir, "png")
    with_network(Timeseries.load(run_dir / "timeseries.npz")).save(run_dir / "timeseries.npz")
    assert main(["plot", str(run_dir)]) == 0
    assert _files(run_dir, "png") == {f"{stem}.png" for stem in (*FIGURES, "network")}
    assert "network.png" in capsys.readouterr().out


def test_the_paths_centroid_is_the_one_the_centroid_error_measures(mj):
    """The centroid drawn in paths is that of eq. (24), as the centroid error measures it:
    with a robot removed (it parks while the others drive on), the active robots' mean less
    the mean of their offsets, at the recorded centroid error from the reference."""
    from coopmj.scenario import build, load_scenario
    from coopmj.sim.runner import simulate

    mj["faults"] = [{"robot": 3, "at": 1.0, "kind": "remove"}]
    setup = build(load_scenario(mj))
    ts = simulate(setup, progress=False).timeseries
    fig = paths.draw(ts, FigureInputs.of(setup, {}))
    black = [ln for ln in fig.axes[0].get_lines() if isinstance(ln.get_color(), str)]
    (line,) = [ln for ln in black if ln.get_color() == "k"]  # the centroid alone is black
    centre = np.column_stack([line.get_xdata(), line.get_ydata()])
    distance = np.linalg.norm(centre - ts.reference[:, :2], axis=1)
    assert np.allclose(distance, ts.centroid_error, atol=1e-12)
    all_robots = np.linalg.norm(ts.pose[:, :, :2].mean(axis=1) - ts.reference[:, :2], axis=1)
    assert np.max(all_robots - ts.centroid_error) > 0.1  # the parked robot would show


def test_the_network_figure_marks_max_age(net4):
    """With graph.max_age the message-age panel draws it as a line: older held messages
    are no longer used (their ages still grow in the record)."""
    import dataclasses

    from coopmj.figures import network

    ts, inputs = net4
    lines = lambda fig: [ln for ln in fig.axes[1].get_lines() if set(ln.get_ydata()) == {0.25}]  # noqa: E731
    import matplotlib.pyplot as plt

    plain = network.draw(ts, inputs)
    fig = network.draw(ts, dataclasses.replace(inputs, max_age=0.25))
    try:
        assert not lines(plain)
        assert len(lines(fig)) == 1
        assert any("max_age 0.25 s" in t.get_text() for t in fig.axes[1].texts)
    finally:
        plt.close(plain)
        plt.close(fig)


# -- drawn in two processes (figures/write.py)


@pytest.mark.parametrize("fmt", ["png", "svg"])
def test_two_processes_write_the_same_files_as_one(run4, tmp_path, fmt):
    ts, inputs = run4
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    one = write_figures(ts, inputs, tmp_path / "one", fmt, workers=1)
    two = write_figures(ts, inputs, tmp_path / "two", fmt, workers=2)
    assert one == two == [f"{stem}.{fmt}" for stem in FIGURES]
    for name in one:
        assert (tmp_path / "two" / name).read_bytes() == (tmp_path / "one" / name).read_bytes(), (
            name
        )


def test_a_figure_failing_in_the_worker_process_is_an_error_here(run4, tmp_path, monkeypatch):
    """The child draws every other figure (errors is the second): its failure raises in
    the caller, naming the child's figures, and leaves no process behind."""
    import os

    from coopmj.figures import write

    ts, inputs = run4
    children, real_fork = [], os.fork

    def fork():
        pid = real_fork()
        children.append(pid)
        return pid

    def broken(*_):
        raise ValueError("no data")

    monkeypatch.setattr(write.os, "fork", fork)
    monkeypatch.setattr(errors, "draw", broken)
    with pytest.raises(RuntimeError, match="errors, estimate_error, lyapunov"):
        write_figures(ts, inputs, tmp_path, "png", workers=2)
    assert len(children) == 1
    with pytest.raises(ChildProcessError):
        os.waitpid(children[0], os.WNOHANG)  # reaped: not even a zombie left


def test_figures_are_shared_only_by_a_single_threaded_process(monkeypatch, run4, tmp_path):
    """Forking copies one thread and whatever locks the others held: with another Python
    thread alive, or a single core, the figures are drawn here, even when two workers are
    asked for."""
    import threading

    from coopmj.figures import write

    monkeypatch.setattr(write.os, "sched_getaffinity", lambda _: {0, 1})
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    assert write.auto_workers() == 2
    monkeypatch.setattr(threading, "active_count", lambda: 2)
    assert write.auto_workers() == 1
    forks = []
    monkeypatch.setattr(write.os, "fork", lambda: forks.append(1))
    ts, inputs = run4
    write_figures(ts, inputs, tmp_path, "png", workers=2)  # another thread: drawn here
    assert not forks and len(list(tmp_path.glob("*.png"))) == len(FIGURES)
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    monkeypatch.setattr(write.os, "sched_getaffinity", lambda _: {0})
    assert write.auto_workers() == 1


def test_a_run_with_a_progress_bar_leaves_no_thread_behind(tmp_path):
    """The run's bar (shown) starts no monitor thread, so the CLI's figures can be shared."""
    import threading

    before = set(threading.enumerate())
    setup = build(load_scenario(_scenario(duration=0.2)))
    simulate(setup, progress=True)
    assert set(threading.enumerate()) <= before, threading.enumerate()

"""Browser viewer (viser): a scenario simulated live, or a run directory played back.

One loop, in the main thread, owns the simulation (the plant and its ``MjData``). viser
runs GUI callbacks on its own thread pool; they only put commands on a queue that the
loop drains each tick, so no callback ever touches the simulation. The loop advances
simulated time by speed x wall time within a per-tick budget (a slow plant runs slower
than real time instead of piling up work), sends scene updates at ~30 Hz and plots and
read-outs at ~4 Hz. It never waits on a client: viser replays the current scene and GUI to
a client that connects, and drops superseded updates for a slow one.

The 3D scene is :class:`coopmj.viz.mjviser.FormationScene`; this module holds the
sources (live plant, recorded run), the GUI panel and plots, and the loop.
"""

from __future__ import annotations

import enum
import itertools
import queue
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ..plants.base import Snapshot
from ..scenario.build import Setup
from ..sim.recorder import sample_errors
from ..sim.timeseries import Timeseries
from .mjviser import FormationScene
from .overlays import PoseScene, display_scene, palette

__all__ = ["Frame", "LiveSource", "ReplaySource", "Source", "Viewer", "ViewerCommand", "serve"]

SCENE_HZ = 30.0
PLOT_HZ = 4.0
TICK_S = 1 / 60
BUDGET_S = 0.03  # simulation time per tick: keeps the GUI responsive with slow plants
PLOT_POINTS = 1000  # history points per series; older ones are thinned
EPS = 1e-12  # log-scale plots cannot show zero


@dataclass(frozen=True)
class Frame:
    """What the viewer shows of one instant."""

    t: float
    pose: np.ndarray  # (m, 3)
    a_hat: np.ndarray  # (m, 2) estimates (m_hat, I_hat)
    params_true: np.ndarray  # (m, 2) effective (m, I)
    errors: tuple[float, float, float]  # formation, centroid, heading spread (eq. 23)


class Source(Protocol):
    """What the viewer shows and drives: a live plant or a recorded run.

    The viewer's loop is the only caller, from its one thread; GUI callbacks never touch a
    source (they queue a :class:`ViewerCommand`)."""

    setup: Setup
    live: bool  # True: simulated on demand; False: a recording that can seek
    duration: float  # simulated seconds the source spans
    step_dt: float  # what "Step" advances: a control period, or a recorded sample
    diverged: str | None  # why the simulation stopped early, if it did
    view: PoseScene  # the MuJoCo model and data the 3D scene is drawn from

    @property
    def time(self) -> float:
        """Simulated time of the state shown now."""
        ...

    def reset(self) -> None:
        """Back to t = 0."""
        ...

    def advance(self, dt: float, deadline: float, on_step: Callable[[], None]) -> None:
        """Up to ``dt`` simulated seconds, stopping at ``deadline`` (``time.perf_counter``
        seconds); ``on_step()`` after each step."""
        ...

    def frame(self) -> Frame:
        """The current instant."""
        ...

    def pose_view(self, frame: Frame) -> None:
        """Put ``frame``'s poses into :attr:`view`."""
        ...

    def seek(self, t: float) -> None:
        """Jump to simulated time ``t`` (recordings only: ``live`` is False)."""
        ...


class ViewerCommand(enum.Enum):
    """What a GUI callback asks of the loop; queued with a value (or None)."""

    TOGGLE = "toggle"  # play / pause; at the end, start over
    RESET = "reset"
    STEP = "step"  # pause and advance one step
    SPEED = "speed"  # value: simulated seconds per wall second
    FOLLOW = "follow"  # value: follow the formation's centroid or not
    SEEK = "seek"  # value: simulated time (replay)
    CLIENTS = "clients"  # a browser connected or left


class LiveSource:
    """The scenario's plant, advanced on the loop's demand; reset makes a fresh one."""

    live = True

    def __init__(self, setup: Setup):
        self.setup = setup
        self.duration = setup.scenario.duration
        self.step_dt = setup.scenario.control_dt
        self.reset()

    def reset(self) -> None:
        from ..sim.loop import build_controller, drive, make_plant

        self.plant = make_plant(self.setup, build_controller(self.setup))
        # One control period per step of the shared drive loop, for as long as the viewer asks.
        periods = (k * self.step_dt for k in itertools.count(1))
        self._steps = drive(self.plant, periods)
        self._snapshot: Snapshot | None = None
        self.diverged: str | None = None
        self.view, self._sync = display_scene(self.setup, self.plant)

    @property
    def time(self) -> float:
        return self.plant.time

    def advance(self, dt: float, deadline: float, on_step) -> None:
        """Up to ``dt`` simulated seconds, one control period at a time, until ``deadline``
        (perf_counter); ``on_step()`` after each period."""
        from ..plants.base import SimulationDiverged

        target = min(self.duration, self.plant.time + dt)
        try:
            while self.plant.time < target - 1e-9 and time.perf_counter() < deadline:
                self._snapshot = next(self._steps)
                on_step()
        except SimulationDiverged as exc:
            self.diverged = str(exc)

    def frame(self) -> Frame:
        snap = self._snapshot if self._snapshot is not None else self.plant.snapshot()
        e = sample_errors(snap, self.setup.offsets, self.setup.trajectory)
        return Frame(
            snap.t,
            snap.pose,
            snap.a_hat,
            snap.params_true,
            (e["formation_error"], e["centroid_error"], e["heading_error"]),
        )

    def pose_view(self, frame: Frame) -> None:
        self._sync(frame.pose)

    def seek(self, t: float) -> None:
        raise NotImplementedError("a live simulation cannot seek: it has no recorded past")


class ReplaySource:
    """A run's ``timeseries.npz`` looked up by time (the sample at or before it)."""

    live = False

    def __init__(self, setup: Setup, timeseries: Timeseries):
        self.setup, self.timeseries = setup, timeseries
        self.times = timeseries.time
        self.duration = float(self.times[-1])
        self.step_dt = float(np.median(np.diff(self.times))) if len(self.times) > 1 else 1.0
        self.view = PoseScene(setup)
        self.diverged: str | None = None  # a recording plays to its end
        self.index = 0
        self.clock = 0.0  # playback time; samples are looked up from it

    @property
    def time(self) -> float:
        return float(self.times[self.index])

    def reset(self) -> None:
        self.seek(0.0)

    def seek(self, t: float) -> None:
        self.clock = float(np.clip(t, 0.0, self.duration))
        k = int(np.searchsorted(self.times, self.clock + 1e-9, side="right")) - 1
        self.index = min(max(k, 0), len(self.times) - 1)

    def advance(self, dt: float, deadline: float, on_step) -> None:
        # The clock, not the sample time, accumulates: steps shorter than a sample add up.
        self.seek(self.clock + dt)
        on_step()

    def frame(self) -> Frame:
        a, k = self.timeseries, self.index
        return Frame(
            float(a.time[k]),
            a.pose[k],
            a.estimates[k],
            a.params_true[k],
            (float(a.formation_error[k]), float(a.centroid_error[k]), float(a.heading_error[k])),
        )

    def pose_view(self, frame: Frame) -> None:
        self.view.set_poses(frame.pose)


class _History:
    """Plot series sampled at least ``spacing`` simulated seconds apart, thinned by half
    when full so a long run keeps its whole span in PLOT_POINTS points."""

    def __init__(self, spacing: float):
        self.spacing0 = spacing
        self.clear()

    def clear(self) -> None:
        self.rows: list[np.ndarray] = []
        self.spacing, self._last = self.spacing0, -np.inf

    def due(self, t: float) -> bool:
        return t < self._last or t - self._last >= self.spacing - 1e-12

    def add(self, frame: Frame) -> None:
        if frame.t < self._last:
            self.clear()
        if not self.due(frame.t):
            return
        self.rows.append(
            np.concatenate(
                [
                    [frame.t, *frame.errors[:2]],
                    frame.a_hat[:, 0],
                    frame.params_true[:, 0],
                    frame.a_hat[:, 1],
                    frame.params_true[:, 1],
                ]
            )
        )
        self._last = frame.t
        if len(self.rows) > PLOT_POINTS:
            self.rows, self.spacing = self.rows[::2], 2 * self.spacing

    def columns(self) -> np.ndarray:
        return np.array(self.rows, dtype=np.float64).T


class Viewer:
    """The viser scene and GUI of one source, and the loop that drives them."""

    def __init__(self, server, source: Source, name: str):
        self.server, self.src, self.setup = server, source, source.setup
        self.commands: queue.Queue[tuple[ViewerCommand, Any]] = queue.Queue()
        # Each handler takes the queued value; True: the displayed state changed.
        self._handlers: dict[ViewerCommand, Callable[[Any], bool]] = {
            ViewerCommand.TOGGLE: self._on_toggle,
            ViewerCommand.RESET: self._on_reset,
            ViewerCommand.STEP: self._on_step,
            ViewerCommand.SPEED: self._on_speed,
            ViewerCommand.FOLLOW: self._on_follow,
            ViewerCommand.SEEK: self._on_seek,
            ViewerCommand.CLIENTS: self._on_clients,
        }
        # Paused until the first browser connects, so nobody misses the start.
        self.playing, self.speed, self.follow = False, 1.0, True
        self.status = "waiting for a browser"
        self._autoplay = True
        self._shown: float | None = None  # time of the frame last sent
        self._centre = self.setup.pose0[:, :2].mean(axis=0)
        self._colours = palette(self.setup.size)
        spacing = max(self.setup.scenario.control_dt, self.src.duration / PLOT_POINTS)
        self._history = _History(spacing)
        self._rate = (time.perf_counter(), self.src.time, 1.0)  # for the real-time factor
        self._clients = 0
        self.scene = FormationScene(server, self.setup, self.src.view, self._colours)
        self._build_gui(name)
        self._set_initial_camera()

    def _set_initial_camera(self) -> None:
        """The view of new clients (and of "Reset View"): the formation from the south.
        Following, the formation's centroid sits at the origin of the view."""
        reach = float(np.max(np.linalg.norm(self.setup.offsets, axis=1), initial=0.0))
        d = max(2.5, 3.0 * (reach + 0.5))
        c = np.zeros(2) if self.follow else self._centre
        self.server.initial_camera.position = (c[0], c[1] - d, 0.7 * d)
        self.server.initial_camera.look_at = (c[0], c[1], 0.1)

    def _push_scene(self, frame: Frame, labels: bool) -> None:
        self.src.pose_view(frame)
        self._centre = self.scene.update(
            frame.t, frame.pose, self.src.view.data, follow=self.follow, labels=labels
        )

    def _set_follow(self, follow: bool) -> None:
        """Switch following on or off without a jump: the view's origin moves by the
        centroid, and so does every client's camera."""
        if follow == self.follow:
            return
        self.follow = follow
        shift = np.array([*self._centre, 0.0]) * (-1 if follow else 1)
        for client in self.server.get_clients().values():
            try:
                cam = client.camera
                cam.position = np.asarray(cam.position) + shift  # look_at moves along
            except Exception:  # pragma: no cover - a client that left meanwhile
                pass
        self._set_initial_camera()

    # ---------------------------------------------------------------- GUI
    def _build_gui(self, name: str) -> None:
        gui, q, s = self.server.gui, self.commands, self.setup.scenario
        kind = "live" if self.src.live else "replay"
        gui.add_markdown(
            f"### {name}\n{kind}: {s.plant} plant, {self.setup.size} robots, "
            f"{self.src.duration:g} s"
        )
        with gui.add_folder("Simulation"):
            self._play = gui.add_button("Play", hint="play / pause (at the end: start over)")
            reset = gui.add_button("Reset", hint="back to t = 0")
            step = gui.add_button(
                "Step",
                hint="pause and advance one control period"
                if self.src.live
                else "pause and show the next sample",
            )
            speed = gui.add_slider("Speed", min=0.1, max=10.0, step=0.1, initial_value=1.0)
            follow = gui.add_checkbox("Follow formation", initial_value=True)
            self._time = gui.add_number("Time [s]", initial_value=0.0, step=0.01, disabled=True)
            self._seek = None
            if not self.src.live:
                self._seek = seek = gui.add_slider(
                    "Seek [s]",
                    min=0.0,
                    max=max(self.src.duration, 1e-3),
                    step=self.src.step_dt,
                    initial_value=0.0,
                )

                @seek.on_update
                def _(event) -> None:
                    if event.client is not None:  # the loop's own updates come with None
                        q.put((ViewerCommand.SEEK, float(seek.value)))

        self._readout = gui.add_markdown("")
        self._plots = self._build_plots(gui)

        self._play.on_click(lambda _: q.put((ViewerCommand.TOGGLE, None)))
        reset.on_click(lambda _: q.put((ViewerCommand.RESET, None)))
        step.on_click(lambda _: q.put((ViewerCommand.STEP, None)))
        speed.on_update(lambda _: q.put((ViewerCommand.SPEED, float(speed.value))))
        follow.on_update(lambda _: q.put((ViewerCommand.FOLLOW, bool(follow.value))))
        self.server.on_client_connect(lambda _: q.put((ViewerCommand.CLIENTS, None)))
        self.server.on_client_disconnect(lambda _: q.put((ViewerCommand.CLIENTS, None)))

    def _build_plots(self, gui) -> list:
        m = self.setup.size
        colours = [f"rgb({r},{g},{b})" for r, g, b in self._colours]
        x: dict[str, Any] = {"label": "t [s]"}
        legend = {"show": m <= 6}

        def est(symbol: str) -> tuple[dict[str, Any], ...]:
            series: list[dict[str, Any]] = [x]
            for j in range(m):
                series.append({"label": f"{symbol}\u0302{j}", "stroke": colours[j], "width": 2})
            for j in range(m):
                series.append(
                    {"label": f"{symbol}{j} true", "stroke": colours[j], "width": 1, "dash": (6, 4)}
                )
            return tuple(series)

        empty = np.zeros(1)
        plots = [
            gui.add_uplot(
                data=(empty, empty + 1, empty + 1),
                series=(
                    x,
                    {"label": "formation [m]", "stroke": "rgb(214,39,40)", "width": 2},
                    {"label": "centroid [m]", "stroke": "rgb(31,119,180)", "width": 2},
                ),
                scales={"x": {"time": False, "auto": True}, "y": {"distr": 3, "log": 10}},
                title="errors (log)",
                aspect=1.5,
            )
        ]
        for symbol, title in (
            ("m", "mass estimate vs true [kg]"),
            ("I", "inertia estimate vs true [kg m^2]"),
        ):
            plots.append(
                gui.add_uplot(
                    data=(empty,) + (empty,) * (2 * m),
                    series=est(symbol),
                    scales={"x": {"time": False, "auto": True}, "y": {"auto": True}},
                    title=title,
                    aspect=1.5,
                    legend=legend,
                )
            )
        return plots

    def _push_plots(self, frame: Frame) -> None:
        cols = self._plot_columns(frame).astype(np.float32)  # half the bytes per update
        m = self.setup.size
        t = cols[0]
        errs = np.maximum(np.nan_to_num(cols[1:3], nan=EPS), EPS)
        mass, inertia = cols[3 : 3 + 2 * m], cols[3 + 2 * m : 3 + 4 * m]
        f, c, h = frame.errors
        now = time.perf_counter()
        t0, s0, rate = self._rate
        if now - t0 >= 1.0:
            rate = (frame.t - s0) / (now - t0)
            self._rate = (now, frame.t, rate)
        if not self.follow:  # moves only the target of new clients and "Reset View"
            self._set_initial_camera()
        with self.server.atomic():
            self._plots[0].data = (t, errs[0], errs[1])
            self._plots[1].data = (t, *mass)
            self._plots[2].data = (t, *inertia)
            self._time.value = round(frame.t, 2)
            if self._seek is not None:
                self._seek.value = float(np.clip(frame.t, 0.0, self._seek.max))
            self._readout.content = (
                f"**{self.status}** at t = {frame.t:.2f} s, {rate:.2f}x real time\n\n"
                f"| error | now |\n|---|---|\n| formation | {f:.3g} m |\n"
                f"| centroid | {c:.3g} m |\n| heading spread (eq. 23) | {h:.3g} rad |"
            )

    def _plot_columns(self, frame: Frame) -> np.ndarray:
        if self.src.live:
            self._history.add(frame)
            cols = self._history.columns()
            if cols.shape[1] < 2:  # uPlot wants two points to draw a line
                cols = np.repeat(cols, 2, axis=1)
            return cols
        replay = self.src
        assert isinstance(replay, ReplaySource)  # the only source that is not live
        a, k = replay.timeseries, replay.index
        n = len(a)
        idx = np.unique(np.linspace(0, n - 1, min(n, PLOT_POINTS)).astype(int))
        idx = np.append(idx[idx < k], k) if k > 0 else np.array([0, 0])
        return np.vstack(
            [
                a.time[idx],
                a.formation_error[idx],
                a.centroid_error[idx],
                a.estimates[idx, :, 0].T,
                a.params_true[idx, :, 0].T,
                a.estimates[idx, :, 1].T,
                a.params_true[idx, :, 1].T,
            ]
        )

    # ---------------------------------------------------------------- loop
    def _drain(self) -> bool:
        """Apply queued commands; True if the displayed state changed while paused."""
        changed = False
        while True:
            try:
                cmd, value = self.commands.get_nowait()
            except queue.Empty:
                return changed
            changed |= self._handlers[cmd](value)

    def _on_toggle(self, _value: None) -> bool:
        if not self.playing and (self._at_end() or self.src.diverged):
            self._reset()
        self._autoplay = False
        self._set_playing(not self.playing)
        return True

    def _on_reset(self, _value: None) -> bool:
        self._reset()
        return True

    def _on_step(self, _value: None) -> bool:
        self._set_playing(False)
        if not self._at_end() and not self.src.diverged:
            self.src.advance(self.src.step_dt, np.inf, self._sample)
            self._stop_at_end()
        return True

    def _on_speed(self, value: float) -> bool:
        self.speed = value
        return False

    def _on_follow(self, value: bool) -> bool:
        self._set_follow(value)
        return False

    def _on_seek(self, value: float) -> bool:
        if self.src.live:
            return False
        self.src.seek(value)
        return True

    def _on_clients(self, _value: None) -> bool:
        n = len(self.server.get_clients())
        if n != self._clients:
            self._clients = n
            _say(f"coopmj view: {n} client{'s' if n != 1 else ''} connected")
        if n and self._autoplay:
            self._autoplay = False
            self._set_playing(True)
            return True
        return False

    def _reset(self) -> None:
        self.src.reset()
        self.scene.trails.clear()
        self._history.clear()
        self._rate = (time.perf_counter(), 0.0, 1.0)

    def _set_playing(self, playing: bool) -> None:
        self.playing = playing
        self._play.label = "Pause" if playing else "Play"
        self.status = "running" if playing else "paused"

    def _at_end(self) -> bool:
        return self.src.time >= self.src.duration - 1e-9

    def _stop_at_end(self) -> bool:
        """Pause when the run is over (its duration, or divergence); True if it is."""
        if not (self.src.diverged or self._at_end()):
            return False
        self._set_playing(False)
        self.status = (
            f"diverged: {self.src.diverged}"
            if self.src.diverged
            else "finished (Reset or Play to start over)"
        )
        return True

    def _sample(self) -> None:
        if self.src.live and self._history.due(self.src.time):
            self._history.add(self.src.frame())

    def run(self, stop: threading.Event, max_seconds: float | None = None) -> None:
        """Loop until ``stop`` is set (or ``max_seconds`` of wall time have passed)."""
        start = last = time.perf_counter()
        next_scene = next_plot = next_label = 0.0
        while not stop.is_set():
            now = time.perf_counter()
            if max_seconds is not None and now - start >= max_seconds:
                break
            changed = self._drain()
            if self.playing:
                self.src.advance(self.speed * min(now - last, 0.25), now + BUDGET_S, self._sample)
                if self._stop_at_end():
                    changed = True  # show the final state and status now
            last = now
            if changed or (now >= next_scene and self.src.time != self._shown):
                frame = self.src.frame()
                self._shown = frame.t
                few = self.setup.size <= 20  # labels are one node each: thin out many
                self._push_scene(frame, labels=few or changed or now >= next_label)
                next_scene = now + 1 / SCENE_HZ
                if now >= next_label:
                    next_label = now + 0.1
                if changed or now >= next_plot:
                    self._push_plots(frame)
                    next_plot = now + 1 / PLOT_HZ
            time.sleep(max(0.0, TICK_S - (time.perf_counter() - now)))


_print_lock = threading.Lock()


def _say(line: str) -> None:
    with _print_lock:  # one write per line: lines from two threads must not interleave
        sys.stdout.write(line + "\n")
        sys.stdout.flush()


def serve(
    setup: Setup,
    *,
    name: str,
    replay: Timeseries | None = None,
    host: str = "127.0.0.1",
    port: int = 8080,
    max_seconds: float | None = None,
) -> int:
    """Serve the browser viewer until Ctrl-C (KeyboardInterrupt propagates, after a clean
    stop), SIGTERM or ``max_seconds``; returns 0.

    Parameters
    ----------
    setup
        A built scenario: simulated live, or the one a replay was recorded from.
    name
        Title shown in the GUI.
    replay
        A run's time series (:func:`coopmj.viz.replay.load_replay`) to play back instead
        of simulating.
    host, port
        Address to bind (this machine only by default) and port (the next free one if
        taken, 0: any free port).
    max_seconds
        Stop after this much wall time (for scripts and tests).
    """
    import viser

    source = LiveSource(setup) if replay is None else ReplaySource(setup, replay)
    server = viser.ViserServer(host=host, port=port, label=f"coopmj: {name}", verbose=False)
    stop = threading.Event()
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set()) if main else None
    try:
        viewer = Viewer(server, source, name)
        everywhere = host in ("", "0.0.0.0", "::")
        url = f"http://{'127.0.0.1' if everywhere else host}:{server.get_port()}/"
        _say(
            f"coopmj view: {name} at {url}{' (all interfaces)' if everywhere else ''} "
            f"(Ctrl-C to stop)"
        )
        viewer.run(stop, max_seconds)
    finally:
        server.stop()
        if main:
            signal.signal(signal.SIGTERM, previous)
    return 0

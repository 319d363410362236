"""Browser viewer (viser): a scenario simulated live, or a run directory played back.

One loop, in the main thread, owns the simulation (the plant and its ``MjData``). viser
runs GUI callbacks on its own thread pool; they only put commands on a queue that the
loop drains each tick, so no callback ever touches the simulation. The loop advances the
source to the simulated time a wall-clock schedule says is due (:class:`Pacer`: speed x
wall time since playing started, in whole steps, never past it) within a per-tick budget
(a slow plant runs slower than real time instead of piling up work), sends scene updates
at ~30 Hz and plots and read-outs at ~4 Hz. It never waits on a client: viser replays the
current scene and GUI to a client that connects, and drops superseded updates for a slow
one. The one callback that acts itself is the camera's: it keeps each client's camera
above the floor, touching nothing but that camera.

The 3D scene is :class:`coopmj.viz.mjviser.FormationScene` and the charts
:class:`coopmj.viz.plots.Plots`; this module holds the sources (live plant, recorded
run), the GUI panel, and the loop.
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

from ..palette import palette
from ..plants.base import Snapshot
from ..scenario.build import Setup
from ..sim.network_state import NetworkState, live, recorded
from ..sim.recorder import sample_errors
from ..sim.timeseries import Timeseries
from .camera import above_floor, initial_view, recentred
from .mjviser import FormationScene
from .overlays import PoseScene, display_scene
from .pacing import Pacer
from .plots import Plots

__all__ = ["Frame", "LiveSource", "ReplaySource", "Source", "Viewer", "ViewerCommand", "serve"]

SCENE_HZ = 30.0
PLOT_HZ = 4.0
TICK_S = 1 / 60
BUDGET_S = 0.03  # simulation time per tick: keeps the GUI responsive with slow plants


@dataclass(frozen=True)
class Frame:
    """What the viewer shows of one instant."""

    t: float
    pose: np.ndarray  # (m, 3)
    a_hat: np.ndarray  # (m, 2) estimates (m_hat, I_hat)
    params_true: np.ndarray  # (m, 2) effective (m, I)
    errors: tuple[float, float, float]  # formation, centroid, heading spread (eq. 23)
    tau: np.ndarray  # (m, 2) wheel torques applied from t on [N m]
    network: NetworkState | None = None  # links up, robots out; None: no network model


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

    @property
    def clock(self) -> float:
        """Where the schedule stands: the simulated time reached (live), the playback time
        (a recording, whose samples are looked up from it)."""
        ...

    def reset(self) -> None:
        """Back to t = 0."""
        ...

    def advance_to(self, t: float, deadline: float, on_step: Callable[[], None]) -> None:
        """Forward to simulated time ``t`` at most (in whole steps: never past it),
        stopping at ``deadline`` (``time.perf_counter`` seconds); ``on_step()`` after each
        step."""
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

    def recent(self, seconds: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Recorded (times (k,), positions (k, m, 2)) of the last ``seconds`` up to now, to
        draw trails from; None for a live source (its trails grow as it runs)."""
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

    @property
    def clock(self) -> float:
        return self.plant.time

    def advance_to(self, t: float, deadline: float, on_step) -> None:
        """Forward to ``t`` (at most the duration), one control period at a time while a
        whole period fits, until ``deadline`` (perf_counter); ``on_step()`` after each."""
        from ..plants.base import SimulationDiverged

        target = min(self.duration, t) + 1e-9
        try:
            while self.plant.time + self.step_dt <= target and time.perf_counter() < deadline:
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
            snap.tau,
            live(self.setup, snap.extras),
        )

    def pose_view(self, frame: Frame) -> None:
        self._sync(frame.pose)

    def seek(self, t: float) -> None:
        raise NotImplementedError("a live simulation cannot seek: it has no recorded past")

    def recent(self, seconds: float) -> None:
        return None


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

    def advance_to(self, t: float, deadline: float, on_step) -> None:
        # The clock, not the sample time, is the schedule's: the sample shown is the one
        # at or before it.
        self.seek(t)
        on_step()

    def recent(self, seconds: float) -> tuple[np.ndarray, np.ndarray]:
        k = self.index
        lo = int(np.searchsorted(self.times, self.times[k] - seconds - 1e-9, side="left"))
        return self.times[lo : k + 1], self.timeseries.pose[lo : k + 1, :, :2]

    def frame(self) -> Frame:
        a, k = self.timeseries, self.index
        return Frame(
            float(a.time[k]),
            a.pose[k],
            a.estimates[k],
            a.params_true[k],
            (float(a.formation_error[k]), float(a.centroid_error[k]), float(a.heading_error[k])),
            a.torque[k],
            recorded(a, k),
        )

    def pose_view(self, frame: Frame) -> None:
        self.view.set_poses(frame.pose)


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
        self._autoplay = True
        self.pacer = Pacer()
        self._shown: float | None = None  # time of the frame last sent
        self._next_plot = self._next_label = 0.0  # wall times the next ones are due
        self._centre = self.setup.pose0[:, :2].mean(axis=0)  # the formation's, world
        # World point at the view's origin: None follows the centroid. Following stops
        # with the origin where it is, so that nothing on screen moves.
        self._origin: np.ndarray | None = None
        self._reach = float(np.max(np.linalg.norm(self.setup.offsets, axis=1), initial=0.0))
        self._colours = palette(self.setup.size)
        self._clients = 0
        recording = getattr(self.src, "timeseries", None)
        # The network's links: the recording's (a replay), else the setup's (None: no model).
        links = getattr(self.setup, "links", None) if recording is None else recording.links
        self.scene = FormationScene(server, self.setup, self.src.view, self._colours, links)
        self._build_gui(name)
        self._set_initial_camera()

    @property
    def status(self) -> str:
        """What the loop is doing, from its state (never left over from an earlier one)."""
        if self.src.diverged:
            return f"diverged: {self.src.diverged}"
        if self._at_end():
            return "finished (Reset or Play to start over)"
        if self.playing:
            return "running"
        return "waiting for a browser" if self._autoplay else "paused"

    def _view_centre(self) -> np.ndarray:
        """The formation's centroid in the view's coordinates."""
        return np.zeros(2) if self._origin is None else self._centre - self._origin

    def _set_initial_camera(self) -> None:
        """The view of new clients (and of "Reset View"): the formation from the south."""
        position, look_at = initial_view(self._view_centre(), self._reach)
        self.server.initial_camera.position = tuple(position)
        self.server.initial_camera.look_at = tuple(look_at)

    def _push_scene(self, frame: Frame, labels: bool) -> None:
        self.src.pose_view(frame)
        self._centre = self.scene.update(
            frame.t,
            frame.pose,
            self.src.view.data,
            origin=self._origin,
            labels=labels,
            recent=self.src.recent(self.scene.trails.seconds),
            network=frame.network,
        )

    def _set_follow(self, follow: bool) -> bool:
        """Follow the formation, or stop. Stopping leaves the view's origin where it is:
        nothing moves. Starting again re-centres: the formation's centroid comes back to
        the origin, and every client's camera turns to look at it (same direction and
        distance). True if anything changed."""
        if follow == self.follow:
            return False
        self.follow = follow
        if follow:
            self._origin = None
            for client in self.server.get_clients().values():
                try:
                    cam = client.camera
                    position, _ = recentred(cam.position, cam.look_at, np.zeros(2))
                    cam.position = position  # the look-at moves along
                except Exception:  # pragma: no cover - a client that left meanwhile
                    pass
        else:
            self._origin = self._centre.copy()
        self._set_initial_camera()
        return True

    def _keep_above_floor(self, cam) -> None:
        """A client's camera moved (camera callback, on viser's thread pool): put it back
        above the floor if the user orbited or panned it below."""
        try:
            lifted = above_floor(cam.position, cam.look_at)
            if lifted is not None:
                with cam.client.atomic():
                    cam.position = lifted[0]  # moves the look-at along; then set it
                    cam.look_at = lifted[1]
        except Exception:  # pragma: no cover - a client that left meanwhile
            pass

    def _on_connect(self, client) -> None:
        client.camera.on_update(self._keep_above_floor)
        self.commands.put((ViewerCommand.CLIENTS, None))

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
        recording = None if self.src.live else getattr(self.src, "timeseries", None)
        network = recording is not None and recording.links is not None
        if self.src.live:  # live: the setup says whether the plant reports a network
            network = getattr(self.setup, "links", None) is not None
        self.plots = Plots(gui, self.setup, self._colours, recording, network=network)

        self._play.on_click(lambda _: q.put((ViewerCommand.TOGGLE, None)))
        reset.on_click(lambda _: q.put((ViewerCommand.RESET, None)))
        step.on_click(lambda _: q.put((ViewerCommand.STEP, None)))
        speed.on_update(lambda _: q.put((ViewerCommand.SPEED, float(speed.value))))
        follow.on_update(lambda _: q.put((ViewerCommand.FOLLOW, bool(follow.value))))
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(lambda _: q.put((ViewerCommand.CLIENTS, None)))

    def readout(self, frame: Frame) -> str:
        """The status line and the errors now, as markdown."""
        f, c, h = frame.errors
        text = f"**{self.status}** at t = {frame.t:.2f} s"
        rate = self.pacer.rate() if self.playing else None
        if rate is not None:
            text += f", {rate:.2f}x real time"
        text += (
            f"\n\n| error | now |\n|---|---|\n| formation | {f:.3g} m |\n"
            f"| centroid | {c:.3g} m |\n| heading spread (eq. 23) | {h:.3g} rad |"
        )
        limit = self.setup.scenario.robots.torque_limit
        if limit is not None:
            at_limit = int(np.sum(np.abs(frame.tau) >= limit * (1 - 1e-9)))
            text += f"\n| wheels at the torque limit | {at_limit} of {frame.tau.size} |"
        net = frame.network
        if net is not None:
            text += f"\n| links up | {int(net.link_active.sum())} of {len(net.links)} |"
            out = ", ".join(map(str, net.dropped)) or "none"
            text += f"\n| robots dropped out | {out} |"
        return text

    def _push_plots(self, frame: Frame) -> None:
        if self._origin is not None:  # moves only the target of new clients and "Reset View"
            self._set_initial_camera()
        if self.src.live:  # the instant shown is on the charts too (t = 0 after a reset)
            self.plots.history.add(
                frame.t, frame.errors, frame.a_hat, frame.params_true, frame.tau, _ages(frame)
            )
        with self.server.atomic():
            self.plots.push(frame.t)
            self._time.value = round(frame.t, 2)
            if self._seek is not None:
                self._seek.value = float(np.clip(frame.t, 0.0, self._seek.max))
            self._readout.content = self.readout(frame)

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
        self._autoplay = False
        if not self._at_end() and not self.src.diverged:
            self.src.advance_to(self.src.clock + self.src.step_dt, np.inf, self._sample)
            self._stop_at_end()
        return True

    def _on_speed(self, value: float) -> bool:
        self.speed = value
        self.pacer.anchor(self.src.clock, value)  # the new speed from here on
        return False

    def _on_follow(self, value: bool) -> bool:
        return self._set_follow(value)

    def _on_seek(self, value: float) -> bool:
        if self.src.live:
            return False
        self.src.seek(value)
        self.pacer.anchor(self.src.clock)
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
        self.plots.history.clear()
        self.pacer.anchor(self.src.clock)

    def _set_playing(self, playing: bool) -> None:
        if playing and not self.playing:
            self.pacer.anchor(self.src.clock, self.speed)  # due times count from now
        self.playing = playing
        self._play.label = "Pause" if playing else "Play"

    def _at_end(self) -> bool:
        return self.src.time >= self.src.duration - 1e-9

    def _stop_at_end(self) -> bool:
        """Pause when the run is over (its duration, or divergence); True if it is."""
        if not (self.src.diverged or self._at_end()):
            return False
        self._set_playing(False)
        return True

    def _sample(self) -> None:
        if self.src.live and self.plots.history.due(self.src.time):
            f = self.src.frame()
            self.plots.history.add(f.t, f.errors, f.a_hat, f.params_true, f.tau, _ages(f))

    def tick(self, now: float, last_scene: float) -> bool:
        """One pass of the loop at wall time ``now``: commands, simulation up to the time
        due, and the scene when it is ``last_scene`` 1/SCENE_HZ old or the state changed;
        True if the scene was sent."""
        changed = self._drain()
        if self.playing:
            self.src.advance_to(self.pacer.due(self.src.clock), now + BUDGET_S, self._sample)
            self.pacer.record(self.src.clock)
            if self._stop_at_end():
                changed = True  # show the final state and status now
        if not (changed or (now >= last_scene + 1 / SCENE_HZ and self.src.time != self._shown)):
            return False
        frame = self.src.frame()
        self._shown = frame.t
        few = self.setup.size <= 20  # labels are one node each: thin out many
        self._push_scene(frame, labels=few or changed or now >= self._next_label)
        if now >= self._next_label:
            self._next_label = now + 0.1
        if changed or now >= self._next_plot:
            self._push_plots(frame)
            self._next_plot = now + 1 / PLOT_HZ
        return True

    def run(self, stop: threading.Event, max_seconds: float | None = None) -> None:
        """Loop until ``stop`` is set (or ``max_seconds`` of wall time have passed)."""
        start = time.perf_counter()
        last_scene = -np.inf
        while not stop.is_set():
            now = time.perf_counter()
            if max_seconds is not None and now - start >= max_seconds:
                break
            if self.tick(now, last_scene):
                last_scene = now
            time.sleep(max(0.0, TICK_S - (time.perf_counter() - now)))


def _ages(frame: Frame) -> np.ndarray | None:
    """(m,) the stalest message each robot holds over its links up (the message-age chart),
    or None without a network model."""
    return None if frame.network is None else frame.network.held_age()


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

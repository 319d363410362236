"""``coopmj view`` in a real browser (headless Debian chromium driven by Playwright), and
its command line: refusals, a clean stop on Ctrl-C.

The viewer runs as a subprocess (``--port 0``: the OS picks a free port, the printed URL
tells which). Checks: the page connects, the WebGL canvas shows a scene that moves, the
uPlot charts receive data, Pause stops simulated time and Play resumes it, a second client
can join and leave while the simulation keeps stepping, and a run directory replays with
a time slider. The viewer also runs in this process (:func:`served`) where a test needs
the server's side too (a client's camera, the trails): "Follow formation" toggles
without a jump and re-centres, the camera cannot orbit under the floor, the status reads
right after Reset and a seek, a replay's charts span the whole run with a cursor and its
trails survive a seek, legends show for many robots.

Chromium renders WebGL on the CPU (SwiftShader) on these machines, so timeouts are
generous. ``COOPMJ_VIEWER_SCREENSHOT=docs/viewer.png`` also saves a screenshot of the
shipped MuJoCo scenario for the README (see test_screenshot).
"""

from __future__ import annotations

import contextlib
import os
import queue
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

CHROMIUM = "/usr/bin/chromium"

ROOT = Path(__file__).resolve().parents[1]
CHROME_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
VIEWPORT = {"width": 960, "height": 600}  # small: SwiftShader draws every pixel on the CPU
TIMEOUT_MS = 60_000

# The three.js canvas is the largest one outside uPlot's charts; viser keeps its drawing
# buffer, so it can be read back: count distinct colours of a 160x100 copy, and hash it.
JS_CANVAS = """() => {
  const cs = [...document.querySelectorAll('canvas')].filter(c => !c.closest('.u-wrap'));
  cs.sort((a, b) => b.width * b.height - a.width * a.height);
  const src = cs[0];
  if (!src || src.width === 0) return {n: 0, hash: 0};
  const t = document.createElement('canvas'); t.width = 160; t.height = 100;
  const ctx = t.getContext('2d');
  ctx.drawImage(src, 0, 0, 160, 100);
  const d = ctx.getImageData(0, 0, 160, 100).data;
  const set = new Set(); let hash = 0;
  for (let i = 0; i < d.length; i += 4) {
    const v = (d[i] << 16) | (d[i + 1] << 8) | d[i + 2]; set.add(v);
    hash = (hash * 31 + v) | 0;
  }
  return {n: set.size, hash};
}"""
# viser's end-to-end hook (internal to viser 1.1): every uPlot chart and its data.
JS_UPLOTS = """() => Object.values((window.__viserTestpoints || {}).uplots || {}).map(e => ({
  n: e.chart.data[0].length, series: e.chart.data.length,
  xlast: e.chart.data[0][e.chart.data[0].length - 1],
  title: e.chart.root.querySelector('.u-title')?.innerText}))"""


class Viewer:
    """``coopmj view ...`` in a subprocess; its stdout lines are collected by a thread."""

    def __init__(self, *args: str, cwd: Path):
        self.lines: list[str] = []
        self._q: queue.Queue = queue.Queue()
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "coopmj.cli",
                "view",
                *args,
                "--port",
                "0",
                "--max-seconds",
                "900",
            ],
            cwd=cwd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        threading.Thread(target=self._read, daemon=True).start()
        self.url = re.search(r"at (http://\S+)", self.wait_line(r"coopmj view: .* at http"))[1]

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())
            self._q.put(line.rstrip())

    def wait_line(self, pattern: str, timeout: float = 60.0) -> str:
        """The first line (already seen or coming) that matches ``pattern``."""
        for line in list(self.lines):
            if re.search(pattern, line):
                return line
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self._q.get(timeout=0.2)
            except queue.Empty:
                if self.proc.poll() is not None:
                    raise RuntimeError(
                        f"viewer exited ({self.proc.returncode}): " + "\n".join(self.lines[-10:])
                    ) from None
                continue
            if re.search(pattern, line):
                return line
        raise TimeoutError(f"no line matching {pattern!r}; last: {self.lines[-5:]}")

    def close(self) -> int:
        if self.proc.poll() is None:
            self.proc.terminate()  # SIGTERM: the viewer stops its server and exits 0
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        return self.proc.wait()


@pytest.fixture(scope="module")
def browser():
    """Headless chromium; the test is skipped only when chromium or playwright is missing."""
    # CI sets COOPMJ_REQUIRE_BROWSER=1: there a missing browser is a failure, not a skip.
    missing = pytest.fail if os.environ.get("COOPMJ_REQUIRE_BROWSER") else pytest.skip
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing("playwright is not installed (pip install playwright)")
    if not os.path.exists(CHROMIUM):
        missing(f"chromium not found at {CHROMIUM} (apt-get install chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROME_ARGS, headless=True)
        yield b
        b.close()


def _small_mujoco(duration: float) -> dict:
    from .conftest import SMALL

    s = yaml.safe_load(yaml.safe_dump(SMALL))
    s.update(plant="mujoco", control_dt=0.01, physics_dt=0.002, duration=duration)
    s["robots"]["torque_limit"] = 0.5
    s["controller"].update(mu=0.1, K=[10.0, 1.0])
    s["graph"]["weight"] = 0.1
    return s


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """The viewer simulating a small MuJoCo scenario, long enough not to end during the tests."""
    tmp = tmp_path_factory.mktemp("live")
    path = tmp / "live.yaml"
    path.write_text(yaml.safe_dump(_small_mujoco(duration=900.0)))
    viewer = Viewer(str(path), cwd=tmp)
    yield viewer
    assert viewer.close() == 0, "\n".join(viewer.lines[-10:])
    assert not any("Traceback" in line for line in viewer.lines), "\n".join(viewer.lines)


def _open(browser, url: str):
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    page.set_default_timeout(TIMEOUT_MS)
    # A fixed pixel ratio: viser lowers the canvas's resolution when frames are slow (960 x
    # 600 became 840 x 525 under SwiftShader here), which moves every grid line a little in
    # the pixel comparisons below although the view stands still.
    page.goto(f"{url}?fixedDpr=1", wait_until="domcontentloaded")
    page.wait_for_function(f"({JS_CANVAS})().n > 50", timeout=TIMEOUT_MS, polling=250)
    return context, page


def _settle(page, max_s: float = 60.0) -> None:
    """SwiftShader stalls the page once, for seconds, while it compiles the first frame's
    shaders; any action then just waits. Wait until two round trips in a row are quick."""
    fast, end = 0, time.monotonic() + max_s
    while fast < 2 and time.monotonic() < end:
        start = time.monotonic()
        page.evaluate("1")
        fast = fast + 1 if time.monotonic() - start < 0.25 else 0
        time.sleep(0.3)


def _sim_time(page) -> float:
    return float(page.get_by_label("Time [s]").input_value())


def _wait_time(page, predicate, timeout: float = 60.0) -> float:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        t = _sim_time(page)
        if predicate(t):
            return t
        time.sleep(0.25)
    raise TimeoutError(f"simulated time stayed at {_sim_time(page)}")


def _uplots(page, count: int = 4) -> list[dict]:
    page.wait_for_function(
        f"Object.keys((window.__viserTestpoints||{{}}).uplots||{{}}).length == {count}",
        timeout=TIMEOUT_MS,
    )
    return page.evaluate(JS_UPLOTS)


@pytest.mark.browser
def test_live_page_shows_moving_scene_and_plots(live, browser):
    context, page = _open(browser, live.url)
    live.wait_line(r"1 client connected")
    first = page.evaluate(JS_CANVAS)
    plots = _uplots(page)
    series = {p["title"]: p["series"] for p in plots}
    # x, then formation and centroid error; x, then each robot's estimate and true value.
    assert series == {
        "errors (log)": 3,
        "mass estimate vs true [kg]": 1 + 2 * 4,
        "inertia estimate vs true [kg m^2]": 1 + 2 * 4,
        "wheel torque, larger of each robot's two [N m]": 1 + 4 + 1,  # and the limit
    }
    t0 = _wait_time(page, lambda t: t > 0)
    time.sleep(2.0)
    assert page.evaluate(JS_CANVAS)["hash"] != first["hash"], "the scene must move"
    assert _wait_time(page, lambda t: t > t0 + 0.5) > t0
    later = _uplots(page)
    assert all(p["n"] >= 2 for p in later)
    assert max(p["xlast"] for p in later) > max(p["xlast"] for p in plots), "plots must grow"
    context.close()


@pytest.mark.browser
def test_live_pause_stops_time_and_play_resumes(live, browser):
    context, page = _open(browser, live.url)
    _settle(page)
    page.get_by_role("button", name="Pause", exact=True).click()
    page.get_by_role("button", name="Play", exact=True).wait_for(timeout=TIMEOUT_MS)
    time.sleep(1.0)  # updates already on their way
    paused = _sim_time(page)
    time.sleep(2.0)
    assert _sim_time(page) == paused, "paused: simulated time must stand still"
    page.get_by_role("button", name="Play", exact=True).click()
    page.get_by_role("button", name="Pause", exact=True).wait_for(timeout=TIMEOUT_MS)
    assert _wait_time(page, lambda t: t > paused + 0.5) > paused
    context.close()


@pytest.mark.browser
def test_second_client_joins_and_leaves_while_stepping(live, browser):
    ctx1, page1 = _open(browser, live.url)
    live.wait_line(r"1 client connected")
    n_before = sum("2 clients connected" in line for line in live.lines)
    ctx2, page2 = _open(browser, live.url)
    end = time.monotonic() + 60
    while sum("2 clients connected" in line for line in live.lines) == n_before:
        assert time.monotonic() < end, live.lines[-5:]
        time.sleep(0.2)
    t1 = _sim_time(page1)
    t2 = _wait_time(page2, lambda t: t > t1 + 0.5)  # the newcomer sees time go on
    ctx2.close()
    live.wait_line(r"1 client connected")
    assert _wait_time(page1, lambda t: t > t2) > t2  # the loop kept stepping throughout
    ctx1.close()


@pytest.mark.browser
def test_replay_plays_back_with_a_time_slider(browser, tmp_path, small):
    small["duration"] = 2.0
    scenario = tmp_path / "small.yaml"
    scenario.write_text(yaml.safe_dump(small))
    run = subprocess.run(
        [sys.executable, "-m", "coopmj.cli", "run", str(scenario), "--out", "run", "--quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    viewer = Viewer("--replay", "run", cwd=tmp_path)
    try:
        context, page = _open(browser, viewer.url)
        assert all(p["n"] >= 2 for p in _uplots(page))
        # Plays from the first client on and pauses at the end of the recording.
        _wait_time(page, lambda t: t >= 2.0)
        page.get_by_role("button", name="Play", exact=True).wait_for(timeout=TIMEOUT_MS)
        _settle(page)
        # get_by_label() does not reach viser's sliders: go through the labelled row.
        row = page.locator(".mantine-Flex-root", has=page.get_by_text("Seek [s]", exact=True))
        slider = row.get_by_role("slider").first
        slider.focus()
        page.keyboard.press("Home")
        _wait_time(page, lambda t: t == 0.0)
        page.get_by_role("button", name="Play", exact=True).click()
        assert _wait_time(page, lambda t: 0.0 < t) > 0.0
        context.close()
    finally:
        assert viewer.close() == 0


@pytest.mark.browser
def test_screenshot(browser, tmp_path):
    """A full-page screenshot after 20 s of the main job shows a drawn scene (many colours).
    COOPMJ_VIEWER_SCREENSHOT=docs/viewer.png writes it where the README takes it from."""
    out = Path(os.environ.get("COOPMJ_VIEWER_SCREENSHOT", tmp_path / "viewer.png")).resolve()
    viewer = Viewer(str(ROOT / "scenarios/mujoco_circle.yaml"), cwd=ROOT)
    try:
        context = browser.new_context(viewport={"width": 1280, "height": 960})
        page = context.new_page()
        page.set_default_timeout(TIMEOUT_MS)
        page.goto(viewer.url)
        _wait_time(page, lambda t: t >= 20.0, timeout=120)
        for button in page.locator(".mantine-Notification-root button").all():
            button.click()  # the "software WebGL" notice
        time.sleep(2.0)
        out.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(out))
        context.close()
    finally:
        viewer.close()
    import imageio.v3 as iio

    pixels = iio.imread(out)[..., :3].reshape(-1, 3)
    assert len(np.unique(pixels[::7], axis=0)) > 200, "the screenshot is (nearly) blank"


# ------------------------------------------------------------------ in this process
# Each chart: its legend (shown, entries) and where its "now" series (a replay's time
# cursor) has values.
JS_CHARTS = """() => Object.values((window.__viserTestpoints || {}).uplots || {}).map(e => {
  const c = e.chart, legend = c.root.querySelector('.u-legend');
  const k = c.series.findIndex(s => s.label === 'now');
  const x = c.data[0];
  return {title: c.root.querySelector('.u-title')?.innerText, xlast: x[x.length - 1],
    series: c.series.length, labels: c.series.map(s => s.label),
    last: c.data.map(d => d[d.length - 1]),
    legend: legend ? legend.offsetHeight : 0,
    entries: legend ? legend.querySelectorAll('.u-series').length : 0,
    cursor: k < 0 ? null : [...x].filter((_, i) => Number.isFinite(c.data[k][i]))};
})"""
# A 160x100 copy of the 3D canvas kept as the reference, then the fraction of its pixels
# that changed by more than 40 in some channel.
JS_KEEP = JS_CANVAS.replace("return {n: set.size, hash};", "window.__ref = d; return 0;")
JS_CHANGED = JS_CANVAS.replace(
    "return {n: set.size, hash};",
    "let k = 0; const r = window.__ref;"
    "for (let i = 0; i < d.length; i += 4) {"
    "  if (Math.abs(d[i] - r[i]) > 40 || Math.abs(d[i+1] - r[i+1]) > 40 ||"
    "      Math.abs(d[i+2] - r[i+2]) > 40) k++; }"
    "return k / (d.length / 4);",
)


@contextlib.contextmanager
def served(setup, replay=None):
    """The viewer of ``setup`` (live, or replaying ``replay``) looping in a thread of this
    process; yields (viewer, url)."""
    import viser

    from coopmj.viz.viewer import LiveSource, ReplaySource
    from coopmj.viz.viewer import Viewer as Loop

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    source = LiveSource(setup) if replay is None else ReplaySource(setup, replay)
    viewer = Loop(server, source, setup.scenario.name)
    stop = threading.Event()
    loop = threading.Thread(target=viewer.run, args=(stop,), daemon=True)
    loop.start()
    try:
        yield viewer, f"http://127.0.0.1:{server.get_port()}/"
    finally:
        stop.set()
        loop.join(timeout=20)
        server.stop()


def _until(predicate, timeout: float = 60.0, what: str = ""):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise TimeoutError(what or "condition not met")


def _camera(viewer):
    """The camera of the viewer's one client, once the client has reported it."""
    clients = _until(lambda: list(viewer.server.get_clients().values()), what="no client")
    cam = clients[0].camera
    _until(lambda: cam._state.update_timestamp != 0.0, what="no camera state")
    return cam


def _command(viewer, command, value=None) -> None:
    viewer.commands.put((command, value))


def _pause(viewer) -> None:
    from coopmj.viz.viewer import ViewerCommand

    _until(lambda: not viewer._autoplay, what="never started")
    if viewer.playing:
        _command(viewer, ViewerCommand.TOGGLE)
    _until(lambda: not viewer.playing)
    time.sleep(1.0)  # updates already on their way


def _keep_still_view(page, timeout: float = 30.0) -> None:
    """Keep a copy of the 3D view once it stands still (a slow client is still drawing
    the last updates for a while after a pause)."""
    end = time.monotonic() + timeout
    page.evaluate(JS_KEEP)
    while time.monotonic() < end:
        time.sleep(0.5)
        if page.evaluate(JS_CHANGED) == 0:
            return
        page.evaluate(JS_KEEP)
    raise TimeoutError("the view kept changing")


def _readout(page) -> str:
    return page.locator("p", has_text=re.compile(r" at t = ")).first.inner_text()


@pytest.fixture(scope="module")
def eight():
    """Eight MuJoCo robots with a torque limit, simulated live in this process."""
    from coopmj.scenario import build, load_scenario

    s = _small_mujoco(duration=600.0)
    s["robots"]["count"] = 8
    s["formation"]["radius"] = 1.5
    with served(build(load_scenario(s))) as out:
        yield out


@pytest.mark.browser
def test_follow_toggles_without_a_jump_and_recentres(eight, browser):
    """Unticking "Follow formation" moves nothing on screen (it moved the camera by the
    formation's centroid, and, paused, left the scene behind); ticking it again brings the
    formation back into the middle of the view, wherever the camera had been panned."""
    from coopmj.viz.viewer import ViewerCommand

    viewer, url = eight
    context, page = _open(browser, url)
    _settle(page)
    cam = _camera(viewer)
    _pause(viewer)
    p0, a0 = cam.position.copy(), cam.look_at.copy()
    assert np.linalg.norm(viewer._centre) > 1.0  # a jump by the centroid would show
    _keep_still_view(page)
    page.get_by_label("Follow formation").uncheck()
    _until(lambda: not viewer.follow)
    time.sleep(2.0)
    assert np.allclose(cam.position, p0, atol=1e-3) and np.allclose(cam.look_at, a0, atol=1e-3)
    changed = page.evaluate(JS_CHANGED)
    assert changed < 0.01, f"{changed:.1%} of the view changed"
    # The formation drives on; the user pans away; ticking again re-centres.
    _command(viewer, ViewerCommand.TOGGLE)
    time.sleep(2.0)
    _pause(viewer)
    cam.position = cam.position + np.array([3.0, 2.0, 0.0])  # the look-at moves along
    time.sleep(0.5)
    distance = np.linalg.norm(cam.position - cam.look_at)
    page.get_by_label("Follow formation").check()
    _until(lambda: viewer.follow)
    time.sleep(1.0)
    assert np.allclose(cam.look_at[:2], 0.0, atol=0.05), cam.look_at
    assert np.linalg.norm(cam.position - cam.look_at) == pytest.approx(distance, rel=1e-3)
    assert viewer._origin is None
    context.close()


@pytest.mark.browser
def test_camera_cannot_orbit_under_the_floor(eight, browser):
    """Dragging the view far upwards orbits the camera down to the floor, not below it."""
    viewer, url = eight
    context, page = _open(browser, url)
    _settle(page)
    cam = _camera(viewer)
    canvas = page.locator("canvas").first
    box = canvas.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    for _ in range(3):
        page.mouse.move(x, y)
        page.mouse.down()
        for k in range(1, 21):
            page.mouse.move(x, y - k * 20)
        page.mouse.up()
        time.sleep(0.5)
    heights = []
    for _ in range(10):
        time.sleep(0.2)
        heights.append(float(cam.position[2]))
    assert min(heights) > 0.0, heights
    context.close()


@pytest.mark.browser
def test_legends_for_eight_robots_and_the_torque_chart(eight, browser):
    viewer, url = eight
    context, page = _open(browser, url)
    _until(lambda: viewer.src.time > 0.5)
    charts = _until(lambda: (c := page.evaluate(JS_CHARTS)) and len(c) == 4 and c)
    for chart in charts:  # an entry for every series but x (no values to show beside it)
        assert chart["legend"] > 0 and chart["entries"] >= chart["series"] - 1, chart
    torque = next(c for c in charts if c["title"].startswith("wheel torque"))
    assert torque["series"] == 1 + 8 + 1 and torque["labels"][-1] == "limit"
    assert torque["last"][-1] == pytest.approx(0.5)
    assert all(0.0 <= v <= 0.5 + 1e-6 for v in torque["last"][1:-1])
    page.get_by_text("wheels at the torque limit").wait_for()  # the read-out's row
    context.close()


@pytest.mark.browser
def test_status_after_reset(browser, small):
    """A finished run, then Reset: "paused at t = 0.00 s", not "finished"."""
    from coopmj.scenario import build, load_scenario

    small["duration"] = 1.0
    with served(build(load_scenario(small))) as (viewer, url):
        context, page = _open(browser, url)
        _until(lambda: viewer.status.startswith("finished"))
        _until(lambda: _readout(page).startswith("finished"))
        page.get_by_role("button", name="Reset", exact=True).click()
        _until(lambda: _readout(page).startswith("paused at t = 0.00 s"), 30, _readout(page))
        context.close()


@pytest.mark.browser
def test_replay_whole_run_charts_cursor_trails_and_status(browser, tmp_path, small):
    """A replay's charts span the whole run from the start, with a cursor at the time
    shown; a seek keeps the trails and the status right (no "finished" after a seek back,
    no negative speed)."""
    from coopmj.scenario import build, load_scenario
    from coopmj.sim.runner import simulate
    from coopmj.viz.viewer import ViewerCommand

    small["duration"] = 20.0
    setup = build(load_scenario(small))
    series = simulate(setup).timeseries
    with served(setup, series) as (viewer, url):
        context, page = _open(browser, url)
        _pause(viewer)
        _command(viewer, ViewerCommand.SEEK, 1.0)
        _until(lambda: abs(viewer.src.time - 1.0) < 0.05)
        t = viewer.src.time

        def cursors_at(t: float):
            charts = page.evaluate(JS_CHARTS)
            at = [c["cursor"] == pytest.approx([t, t], abs=1e-4) for c in charts]
            return len(charts) == 4 and all(at) and charts

        for chart in _until(lambda: cursors_at(t), 30, "no cursor at 1 s"):
            assert chart["xlast"] == pytest.approx(20.0), chart["title"]  # the whole run
        _settle(page)
        row = page.locator(".mantine-Flex-root", has=page.get_by_text("Seek [s]", exact=True))
        slider = row.get_by_role("slider").first
        slider.focus()
        # Seek to the end: the trails are drawn from the recording.
        page.keyboard.press("End")
        _until(lambda: viewer.status.startswith("finished"))
        time.sleep(1.0)
        segments = np.asarray(viewer.scene._trail.points)
        drawn = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1) > 1e-6
        assert drawn.sum() >= 10 * setup.size, drawn.sum()
        # Back to the start: paused there, no longer finished.
        page.keyboard.press("Home")
        _until(lambda: _readout(page).startswith("paused at t = 0.00 s"), 30, _readout(page))
        _until(lambda: cursors_at(0.0), 30, "no cursor at 0 s")
        # Play, and seek back while playing: the rate never reads negative. The server's own
        # time is sampled in a thread, so that the seek back is seen however slowly the page
        # is read (on a loaded host one read of the page took 0.5 s, and a 2 s read window
        # saw only times above 1 s). The run is long enough not to end while it is read.
        page.get_by_role("button", name="Play", exact=True).click()
        _until(lambda: viewer.src.time > 1.5)
        went_back = threading.Event()

        def watch() -> None:
            last = viewer.src.time
            while not went_back.is_set():
                now = viewer.src.time
                if now < last - 0.5:
                    went_back.set()
                last = now
                time.sleep(0.005)

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        slider.focus()
        page.keyboard.press("Home")
        assert went_back.wait(30), "the seek back never reached the viewer"
        seen = []
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            seen.append(_readout(page))
            time.sleep(0.1)
        rates = [float(m[1]) for t in seen if (m := re.search(r"(-?[\d.]+)x real time", t))]
        assert rates and all(r >= 0 for r in rates), seen
        assert not any(t.startswith("finished") for t in seen), seen
        context.close()


@pytest.mark.parametrize(
    "args, message",
    [
        ([], "view needs a scenario FILE or --replay RUN_DIR"),
        (["scenarios/mujoco_circle.yaml", "--replay", "runs/x"], "one of them"),
        (["--replay", "no/such/run"], "no such directory"),
        (["--replay", "scenarios"], "not a run directory (no timeseries.npz, scenario.yaml)"),
        (["scenarios/mujoco_circle.yaml", "--port", "70000"], "--port must be in 0-65535"),
    ],
)
def test_view_refuses_bad_input(args, message):
    done = subprocess.run(
        [sys.executable, "-m", "coopmj.cli", "view", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and message in done.stderr, done.stderr


def test_view_stops_cleanly_on_ctrl_c(tmp_path):
    import signal

    viewer = Viewer(str(ROOT / "scenarios/mujoco_circle.yaml"), cwd=tmp_path)
    time.sleep(1.0)
    viewer.proc.send_signal(signal.SIGINT)
    assert viewer.proc.wait(timeout=30) == 130
    time.sleep(0.2)  # the reader thread drains the pipe
    assert not any("Traceback" in line for line in viewer.lines), "\n".join(viewer.lines)


def test_loop_applies_queued_commands(small):
    """What the buttons queue, applied by the loop (no browser: commands put directly)."""
    import threading

    import viser

    from coopmj.scenario import build, load_scenario
    from coopmj.viz.viewer import LiveSource, Viewer, ViewerCommand

    small["duration"] = 1.0
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    viewer = Viewer(server, LiveSource(build(load_scenario(small))), "small")
    stop = threading.Event()
    loop = threading.Thread(target=viewer.run, args=(stop,), daemon=True)

    def settle(predicate, timeout=30.0):
        end = time.monotonic() + timeout
        while not predicate():
            assert time.monotonic() < end, (viewer.src.time, viewer.status)
            time.sleep(0.05)

    try:
        loop.start()
        assert not viewer.playing  # waits for a browser before it starts
        viewer.commands.put((ViewerCommand.STEP, None))
        settle(lambda: viewer.src.time > 0)
        assert viewer.src.time == pytest.approx(small["control_dt"])
        viewer.commands.put((ViewerCommand.SPEED, 5.0))
        viewer.commands.put((ViewerCommand.TOGGLE, None))
        settle(lambda: viewer.status.startswith("finished"))  # paused at the duration
        assert not viewer.playing and viewer.src.time == pytest.approx(1.0)
        viewer.commands.put((ViewerCommand.RESET, None))
        settle(lambda: viewer.src.time == 0.0)
        viewer.commands.put((ViewerCommand.FOLLOW, False))
        settle(lambda: not viewer.follow)
    finally:
        stop.set()
        loop.join(timeout=10)
        server.stop()


@pytest.mark.browser
def test_replay_of_a_network_run_shows_the_message_age_chart_and_dropouts(browser, small):
    """A replay of a run with a (made-up) network record: the page has a fifth chart, the
    message ages, and after a seek past robot 3's dropout the read-out names it."""
    from coopmj.scenario import build, load_scenario
    from coopmj.sim.runner import simulate
    from coopmj.viz.viewer import ViewerCommand

    from .network_series import drop_index, with_network

    small["duration"] = 4.0
    setup = build(load_scenario(small))
    series = with_network(simulate(setup).timeseries)
    late = float(series.time[drop_index(series)]) + 0.2
    with served(setup, series) as (viewer, url):
        context, page = _open(browser, url)
        _pause(viewer)
        _command(viewer, ViewerCommand.SEEK, late)
        _until(lambda: abs(viewer.src.time - late) < 0.05)
        charts = _until(lambda: (c := page.evaluate(JS_CHARTS)) and len(c) == 5 and c)
        ages = next(c for c in charts if c["title"].startswith("message age"))
        assert ages["labels"][1:5] == [f"age{j}" for j in range(4)]
        row = page.locator("tr", has=page.get_by_text("robots dropped out", exact=True))
        row.get_by_text("3", exact=True).wait_for(timeout=TIMEOUT_MS)
        context.close()

"""``coopmj view`` in a real browser (headless Debian chromium driven by Playwright), and
its command line: refusals, a clean stop on Ctrl-C.

The viewer runs as a subprocess (``--port 0``: the OS picks a free port, the printed URL
tells which). Checks: the page connects, the WebGL canvas shows a scene that moves, the
uPlot charts receive data, Pause stops simulated time and Play resumes it, a second client
can join and leave while the simulation keeps stepping, and a run directory replays with
a time slider.

Chromium renders WebGL on the CPU (SwiftShader) on these machines, so timeouts are
generous. ``COOPMJ_VIEWER_SCREENSHOT=docs/viewer.png`` also saves a screenshot of the
shipped MuJoCo scenario for the README (see test_screenshot).
"""

from __future__ import annotations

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
    page.goto(url, wait_until="domcontentloaded")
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


def _uplots(page, count: int = 3) -> list[dict]:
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

"""Off-screen videos: ``render()``, ``coopmj render`` and ``coopmj run --video``, read back
with imageio; the GL backend choice and its refusals."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
import yaml

from coopmj.scenario import build, load_scenario

ROOT = Path(__file__).resolve().parents[1]


def _mujoco(small, duration=1.0):
    """The small scenario on the MuJoCo plant, with gains its robots' traction allows."""
    small.update(plant="mujoco", control_dt=0.01, physics_dt=0.002, duration=duration)
    small["robots"]["torque_limit"] = 0.5
    small["controller"].update(mu=0.1, K=[10.0, 1.0])
    small["graph"]["weight"] = 0.1
    return small


def _frames(path: Path) -> np.ndarray:
    return iio.imread(path, index=None)


def _changes(frames: np.ndarray) -> float:
    """Mean absolute difference between the first and the last frame (0-255)."""
    return float(np.abs(frames[-1].astype(float) - frames[0].astype(float)).mean())


def _cli(*args, cwd: Path, env=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "coopmj.cli", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )


@pytest.mark.gl
def test_render_mujoco_mp4(small, tmp_path):
    from coopmj.viz.render import render

    setup = build(load_scenario(_mujoco(small)))
    out = tmp_path / "video.mp4"
    result = render(setup, out, width=320, height=240, fps=20, progress=False)
    assert result.diverged is None and result.frames == 21  # t = 0, 0.05, ..., 1.0
    frames = _frames(out)
    assert frames.shape == (21, 240, 320, 3)
    assert frames[0].std() > 10  # a scene, not a blank image
    assert _changes(frames) > 1.0  # the robots (and the follow camera) moved


@pytest.mark.gl
def test_render_ideal_gif_top_camera(small, tmp_path):
    from coopmj.viz.render import render

    small["duration"] = 1.0
    setup = build(load_scenario(small))  # ideal plant: a display-only MuJoCo scene
    out = tmp_path / "video.gif"
    result = render(setup, out, width=160, height=120, fps=10, camera="top", progress=False)
    frames = _frames(out)
    # Every frame differs (the time label changes), so Pillow merges none.
    assert result.frames == 11 and frames.shape == (11, 120, 160, 3)
    assert _changes(frames) > 0.5


@pytest.mark.gl
def test_render_larger_than_model_framebuffer(small, tmp_path):
    """The arena's off-screen buffer is 1920x1080; bigger frames must still work."""
    from coopmj.viz.render import render

    setup = build(load_scenario(_mujoco(small, duration=0.1)))
    out = tmp_path / "big.mp4"
    render(setup, out, width=2048, height=1152, fps=10, progress=False)
    frames = _frames(out)
    assert frames.shape == (2, 1152, 2048, 3)


@pytest.mark.gl
def test_cli_render_default_name_and_run_video(small, tmp_path):
    scenario = tmp_path / "small.yaml"
    scenario.write_text(yaml.safe_dump(_mujoco(small, duration=0.5)))
    done = _cli(
        "render",
        scenario,
        "--camera",
        "top",
        "--width",
        "320",
        "--height",
        "240",
        "--fps",
        "10",
        "--quiet",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    video = tmp_path / "small.mp4"  # default: <scenario name>.mp4 in the working directory
    assert _frames(video).shape == (6, 240, 320, 3)

    run = _cli(
        "run", scenario, "--out", "runs/small", "--video", "runs/small.mp4", "--quiet", cwd=tmp_path
    )
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "runs/small/timeseries.npz").is_file()
    frames = _frames(tmp_path / "runs/small.mp4")
    assert frames.shape == (16, 480, 640, 3)  # 30 fps over 0.5 s, default size
    assert _changes(frames) > 1.0


@pytest.mark.parametrize(
    "args, message",
    [
        (["--camera", "side"], "--camera must be one of follow, top"),
        (["--width", "7"], "--width must be between 16 and 8192"),
        (["--out", "video.avi"], "the video type comes from the extension"),
        (["--fps", "0"], "--fps must be in"),
    ],
)
def test_cli_render_refuses_bad_options(tmp_path, args, message):
    done = _cli("render", ROOT / "scenarios/mujoco_circle.yaml", *args, cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and message in done.stderr, done.stderr
    assert not list(tmp_path.iterdir())


@pytest.mark.gl
def test_gl_falls_back_to_osmesa_without_egl(tmp_path):
    import os

    env = dict(os.environ, __EGL_VENDOR_LIBRARY_FILENAMES="/nonexistent.json")
    env.pop("MUJOCO_GL", None)
    done = subprocess.run(
        [sys.executable, "-c", "from coopmj.viz import gl; print(gl.select_backend())"],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.stdout.strip() == "osmesa", done.stderr


def test_gl_error_names_the_libraries(monkeypatch):
    from coopmj.viz import gl

    monkeypatch.setattr(gl, "_state", {})
    monkeypatch.setattr(gl, "_candidates", lambda: ["egl", "osmesa"])
    monkeypatch.setattr(gl, "probe", lambda name, timeout=60.0: f"cannot load lib{name}")
    with pytest.raises(gl.GLUnavailable) as err:
        gl.require_backend()
    text = str(err.value)
    assert "\n" not in text
    assert "libEGL" in text and "apt-get install libosmesa6" in text
    assert "cannot load libegl" in text


def test_run_video_without_gl_is_a_one_line_refusal(monkeypatch, small, tmp_path, capsys):
    from coopmj import cli
    from coopmj.viz import gl

    monkeypatch.setattr(gl, "_state", {"error": "no off-screen OpenGL backend works (test)"})
    scenario = tmp_path / "small.yaml"
    scenario.write_text(yaml.safe_dump(small))
    code = cli.main(
        [
            "run",
            str(scenario),
            "--out",
            str(tmp_path / "run"),
            "--video",
            str(tmp_path / "v.mp4"),
            "--quiet",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and err.strip() == "coopmj: error: no off-screen OpenGL backend works (test)"


def test_run_video_with_unknown_type_is_refused_before_running(small, tmp_path, capsys):
    from coopmj import cli

    scenario = tmp_path / "small.yaml"
    scenario.write_text(yaml.safe_dump(small))
    code = cli.main(
        [
            "run",
            str(scenario),
            "--out",
            str(tmp_path / "run"),
            "--video",
            str(tmp_path / "v.avi"),
            "--quiet",
        ]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and "the video type comes from the extension" in err and "\n" not in err
    assert not (tmp_path / "run").exists()


def _edge_colours(frame: np.ndarray) -> int:
    """Pixels whose colour is strictly between their two horizontal neighbours' in every
    channel where those differ by over 60: the blended edge pixels that antialiasing adds
    (an aliased edge jumps from one colour to the other)."""
    f = frame.astype(int)
    a, b, c = f[:, :-2], f[:, 1:-1], f[:, 2:]
    step = np.abs(c - a).max(axis=-1) > 60
    between = ((b > np.minimum(a, c) + 8) & (b < np.maximum(a, c) - 8)).any(axis=-1)
    return int((step & between).sum())


@pytest.mark.gl
def test_frames_are_antialiased(small):
    """Multisampled frames blend the edges of the robots, lines and floor tiles: many more
    intermediate edge pixels than the same frame drawn without multisampling."""
    from coopmj.viz.overlays import PoseScene
    from coopmj.viz.render import FrameRenderer

    setup = build(load_scenario(_mujoco(small)))
    counts = {}
    for samples in (0, 8):
        r = FrameRenderer(setup, PoseScene(setup), 320, 240, samples=samples)
        counts[samples] = _edge_colours(r.draw(0.0, setup.pose0))
        r.close()
    assert counts[8] > 2 * counts[0], counts


@pytest.mark.parametrize("size", [(160, 120), (640, 480), (1920, 1080)])
def test_the_clock_keeps_clear_of_the_edges(size):
    from coopmj.viz.render import LABEL_MARGIN, stamp_clock

    w, h = size
    grey = np.full((h, w, 3), 128, np.uint8)  # the outline is black, the text white
    frame = stamp_clock(grey.copy(), "t = 59.9 s")
    rows, cols = np.nonzero((frame != grey).any(axis=-1))
    assert rows.min() >= LABEL_MARGIN - 1 and cols.min() >= LABEL_MARGIN - 1
    assert rows.min() <= LABEL_MARGIN + 1 and cols.min() <= LABEL_MARGIN + 1  # not adrift
    assert rows.max() < h // 3 and cols.max() < w - LABEL_MARGIN  # a corner, whole
    assert (frame.max(axis=-1) == 255).any()  # white text


@pytest.mark.gl
def test_run_video_takes_the_render_options(small, tmp_path):
    scenario = tmp_path / "small.yaml"
    scenario.write_text(yaml.safe_dump(_mujoco(small, duration=0.5)))
    run = _cli(
        "run", scenario, "--out", "r", "--video", "v.gif", "--width", "160", "--height", "96",
        "--fps", "10", "--speed", "2", "--camera", "top", "--quiet", "--no-figures", cwd=tmp_path,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    # frames at t = 0, 0.2, 0.4 (10 fps of video, 2 simulated seconds per second)
    assert _frames(tmp_path / "v.gif").shape == (3, 96, 160, 3)


def test_run_video_options_are_checked_as_render_checks_them(small, tmp_path, capsys):
    from coopmj import cli

    scenario = tmp_path / "small.yaml"
    scenario.write_text(yaml.safe_dump(small))
    out = str(tmp_path / "run")
    code = cli.main(["run", str(scenario), "--out", out, "--video", "v.mp4", "--speed", "0"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err == "coopmj: error: --speed must be in (0, 1000], not 0"
    assert not (tmp_path / "run").exists()


@pytest.mark.gl
def test_frames_draw_the_links_up_and_cross_out_dropped_robots(small):
    """With a network state, a frame holds one line per link up (not per graph edge) and
    two strokes per robot that dropped out."""
    from coopmj.sim.network_state import NetworkState
    from coopmj.viz.overlays import PoseScene
    from coopmj.viz.render import FrameRenderer

    setup = build(load_scenario(small))  # the ring of four: four edges
    r = FrameRenderer(setup, PoseScene(setup), 160, 120)

    def geoms(network) -> int:
        r.draw(0.0, setup.pose0, network)
        return int(r._renderer.scene.ngeom)

    def state(up, active) -> NetworkState:
        return NetworkState(
            links=np.array([[0, 1], [1, 2], [2, 3], [0, 3], [0, 2]]),
            link_active=np.array(up, bool),
            message_age=np.zeros((5, 2)),
            messages_received=np.zeros(4),
            robot_active=np.array(active, bool),
        )

    try:
        plain = geoms(None)
        assert geoms(state([1, 1, 1, 1, 1], [1, 1, 1, 1])) == plain + 1  # the chord
        assert geoms(state([1, 0, 1, 1, 0], [1, 1, 1, 1])) == plain - 1
        assert geoms(state([1, 1, 0, 0, 0], [1, 1, 1, 0])) == plain - 2 + 2
    finally:
        r.close()

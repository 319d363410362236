"""Hostile input is refused fast and cleanly, and a run directory appears whole or not at all.

Each case is a file or a flag a careful user tried: malformed encodings, alias bombs,
duplicate keys, sizes that would allocate terabytes, names that escape ``runs/``, occupied
or unwritable ``--out``. Each must give exit status 2 and one line naming the key path or
file, and write nothing. Signals: Ctrl-C and SIGTERM end a run with 130 / 143 and one line,
keeping what was recorded as a complete run directory.
"""

from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from coopmj.cli import main
from coopmj.scenario import ScenarioError, load_scenario
from coopmj.sim import output

from .conftest import SMALL

BOMB = (
    "[&a [x,x,x,x,x,x,x,x,x], &b [*a,*a,*a,*a,*a,*a,*a,*a,*a], "
    "&c [*b,*b,*b,*b,*b,*b,*b,*b,*b], &d [*c,*c,*c,*c,*c,*c,*c,*c,*c], "
    "&e [*d,*d,*d,*d,*d,*d,*d,*d,*d], &f [*e,*e,*e,*e,*e,*e,*e,*e,*e], "
    "&g [*f,*f,*f,*f,*f,*f,*f,*f,*f], &h [*g,*g,*g,*g,*g,*g,*g,*g,*g], "
    "&i [*h,*h,*h,*h,*h,*h,*h,*h,*h]]"
)  # nine levels of nine: 9^9 = 387 million strings once expanded


def _text(**changes) -> str:
    data = copy.deepcopy(SMALL)
    for key, value in changes.items():
        node = data
        *sections, leaf = key.split("__")
        for part in sections:
            node = node.setdefault(part, {})
        node[leaf] = value
    return yaml.safe_dump(data, sort_keys=False)


def _mujoco(**changes) -> str:
    return _text(plant="mujoco", **changes)


# (id, file contents: str, bytes or a path to read, extra arguments, what the line must name)
FILE_CASES = [
    ("alias-bomb", f"name: {BOMB}\n" + _text().split("\n", 1)[1], [], "name["),
    ("latin-1", ("# caf\xe9\n" + _text()).encode("latin-1"), [], "UTF-8"),
    ("utf-16", _text().encode("utf-16"), [], "UTF-8"),
    ("deep-nesting", "name: " + "[" * 20000 + "]" * 20000 + "\n", [], "nest"),
    (
        "duplicate-key",
        _text().replace("duration: 2.0", "duration: 5.0\nduration: 60.0"),
        [],
        "duration: given twice",
    ),
    (
        "duplicate-nested-key",
        _text().replace("  count: 4", "  count: 4\n  count: 6"),
        [],
        "robots.count: given twice",
    ),
    ("duration-1e5", _text(duration=1.0e5), [], "record_dt"),
    (
        "mass-below-wheels",
        _mujoco(physics_dt=0.002, robots__mass={"nominal": 0.01, "spread": 0.0}),
        [],
        "robots.mass",
    ),
    ("record-dt-beyond-duration", _text(record_dt=1000.0), [], "record_dt"),
    (
        "coincident-slots",
        _text(formation={"shape": "custom", "offsets": [[0, 0], [0, 0], [1, 0], [2, 0]]}),
        [],
        "formation.offsets[1]",
    ),
    (
        "delay-beyond-duration",
        _text(graph={"topology": "ring", "delays": 100.0}),
        [],
        "graph.delays",
    ),
    ("figure8-rate-0", _text(trajectory={"type": "figure8", "rate": 0}), [], "trajectory.rate"),
    (
        "10000-robots-complete",
        _text(robots__count=10000, graph={"topology": "complete"}),
        [],
        "graph.topology",
    ),
    ("near-miss-key", _text().replace("duration:", "duraton:"), [], "did you mean 'duration'"),
    (
        "near-miss-section",
        _text().replace("controller:", "contoller:"),
        [],
        "did you mean 'controller'",
    ),
    ("big-file", _text() + "# " + "x" * (2 << 20) + "\n", [], "bytes"),
]

SET_CASES = [
    ("set-alias-bomb", [f"name={BOMB}"], "name["),
    (
        "set-duration-1e9-mujoco",
        ["plant=mujoco", "physics_dt=0.002", "duration=1.0e+9"],
        "physics_dt",
    ),
    (
        "set-physics-dt-1e-9",
        ["plant=mujoco", "physics_dt=1.0e-9", "control_dt=1.0e-9"],
        "physics_dt",
    ),
    ("set-name-escapes", ["name=../../../../x"], "name"),
    ("set-name-newline", ['name="a\\nb"'], "name"),
    ("set-name-300", ["name=" + "x" * 300], "name"),
    ("set-K-scalar", ["controller.K=5"], "a list of numbers"),
]


def _one_refusal(capsys, argv, named):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert named in err, err
    return err


@pytest.mark.parametrize("what,content,extra,named", FILE_CASES, ids=[c[0] for c in FILE_CASES])
def test_malformed_file_refused_in_one_line(tmp_path, capsys, what, content, extra, named):
    path = tmp_path / "bad.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    _one_refusal(capsys, ["validate", str(path), *extra], named)
    out = tmp_path / "run"
    _one_refusal(capsys, ["run", str(path), "--out", str(out), *extra], named)
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


@pytest.mark.parametrize("what,sets,named", SET_CASES, ids=[c[0] for c in SET_CASES])
def test_malformed_override_refused_in_one_line(tmp_path, capsys, what, sets, named):
    path = tmp_path / "ok.yaml"
    path.write_text(_text())
    argv = ["run", str(path)] + [a for s in sets for a in ("--set", s)]
    _one_refusal(capsys, argv, named)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.yaml"]  # no runs/ folder


def test_not_a_regular_file_is_refused_unread(capsys):
    _one_refusal(capsys, ["validate", "/dev/zero"], "not a regular file")


def test_yaml_1_2_numbers_are_numbers():
    text = _text(control_dt="@dt", controller={"K": "@K", "Gamma": [5.0, 0.5]})
    text = text.replace("'@dt'", "1e-2").replace("'@K'", "[1e6, 2e+1]")
    s = load_scenario(_parse(text))
    assert s.controller.K == [1e6, 20.0] and s.control_dt == 0.01


def _parse(text):
    from coopmj.scenario.yaml_io import parse_yaml

    return parse_yaml(text)


def test_yaml_1_1_words_are_strings_not_booleans():
    from coopmj.scenario.yaml_io import parse_yaml

    assert parse_yaml("a: yes\nb: on\nc: true\nd: 010\ne: 0x1f\nf: .inf\ng: ~") == {
        "a": "yes",
        "b": "on",
        "c": True,
        "d": 10,
        "e": 31,
        "f": float("inf"),
        "g": None,
    }
    with pytest.raises(ScenarioError, match="controller.adapt: got 'yes'; allowed: true or false"):
        load_scenario(_parse(_text().replace("controller:", "controller:\n  adapt: yes")))


def test_self_referring_alias_is_refused():
    with pytest.raises(ScenarioError, match="refers to itself"):
        _parse("name: &a [*a]\n")


def test_shortened_run_moves_its_expect_window(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(_text(duration=4.0, expect={"after": 3.0, "formation_error_below": 10.0}))
    assert (
        main(
            [
                "run",
                str(path),
                "--set",
                "duration=1",
                "--out",
                str(tmp_path / "r"),
                "--quiet",
                "--no-figures",
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert "expect.after scaled with duration (4 -> 1 s): 3 -> 0.75 s" in err
    metrics = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert metrics["expect"]["after"] == 0.75 and metrics["expect_passed"] is True


# --out: checked before simulating, refused with exit 2, and nothing half-written.


def _run(tmp_path, *args):
    path = tmp_path / "s.yaml"
    if not path.exists():
        path.write_text(_text(duration=0.5))
    return main(["run", str(path), "--quiet", *args])


def test_out_that_is_a_file_is_refused(tmp_path, capsys):
    (tmp_path / "f").write_text("keep")
    assert _run(tmp_path, "--out", str(tmp_path / "f")) == 2
    assert "exists and is not a directory" in capsys.readouterr().err
    assert (tmp_path / "f").read_text() == "keep"


def test_out_that_holds_files_needs_force(tmp_path, capsys):
    out = tmp_path / "r"
    out.mkdir()
    (out / "old.png").write_text("stale")
    assert _run(tmp_path, "--out", str(out)) == 2
    assert "not empty" in capsys.readouterr().err and (out / "old.png").exists()
    assert _run(tmp_path, "--out", str(out), "--force") == 0
    names = sorted(p.name for p in out.iterdir())
    assert "old.png" not in names and "metrics.json" in names  # replaced whole, no stale files
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no staging left


def test_unwritable_out_is_refused_before_simulating(tmp_path, capsys, monkeypatch):
    import coopmj.sim.runner as runner

    def never(*a, **k):
        raise AssertionError("simulated before checking --out")

    monkeypatch.setattr(runner, "simulate", never)
    assert _run(tmp_path, "--out", "/proc/coopmj-test/run") == 2
    assert "--out" in capsys.readouterr().err
    if os.geteuid() != 0:  # root writes anywhere: a read-only folder means nothing to it
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        assert _run(tmp_path, "--out", str(ro / "run")) == 2


def test_video_type_refusal_names_the_video_flag(tmp_path, capsys):
    assert _run(tmp_path, "--video", str(tmp_path / "v.avi"), "--out", str(tmp_path / "r")) == 2
    err = capsys.readouterr().err
    assert err.startswith("coopmj: error: --video ") and not (tmp_path / "r").exists()


def test_interrupt_while_writing_leaves_nothing(tmp_path, capsys, monkeypatch):
    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(output, "_write_files", interrupted)
    assert _run(tmp_path, "--out", str(tmp_path / "r")) == 130
    assert "nothing written" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


def test_summary_is_printed_before_the_files_are_written(tmp_path, capsys, monkeypatch):
    seen = []
    real = output._write_files

    def spy(out, *a, **k):
        seen.append(capsys.readouterr().out)
        real(out, *a, **k)

    monkeypatch.setattr(output, "_write_files", spy)
    path = tmp_path / "s.yaml"
    path.write_text(_text(duration=0.5))
    assert main(["run", str(path), "--out", str(tmp_path / "r"), "--no-figures"]) == 0
    assert "formation error, final" in seen[0]
    assert not list((tmp_path / "r").glob("*.png"))


# Signals, on the real command line.


@pytest.mark.parametrize("sig,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_run_exits_with_one_line_and_keeps_the_record(tmp_path, sig, status):
    path = tmp_path / "s.yaml"
    # Far longer than the test waits (the compiled ideal plant runs ~100x real time here).
    path.write_text(_text(duration=1.0e5, record_dt=1.0))
    out = tmp_path / "r"
    proc = subprocess.Popen(
        [sys.executable, "-m", "coopmj.cli", "run", str(path), "--out", str(out), "--no-figures"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    # Wait until the closed loop runs (the staging folder exists once --out is checked,
    # just before simulating), then give it a moment to record something.
    deadline = time.monotonic() + 120
    while not any(p.name.startswith(".r.partial-") for p in tmp_path.iterdir()):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.1)
    time.sleep(10.0)  # plant build and kernel cache load come first (seconds on a busy host)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == status, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert f"interrupted ({signal.Signals(sig).name}) at t = " in lines[0]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["interrupted"] is True and metrics["completed"] is False
    assert 0 < metrics["sim_time_s"] < 1.0e5
    with np.load(out / "timeseries.npz") as z:
        assert len(z["time"]) > 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r", "s.yaml"]


def test_mujoco_warnings_are_captured_not_logged(tmp_path, mj, capsys):
    """A run that MuJoCo warns about reports it in one line and leaves no MUJOCO_LOG.TXT."""
    mj.update(duration=0.5)
    mj["controller"].update(K=[1e6, 1e6])
    mj["robots"]["torque_limit"] = None  # large unlimited torques: the physics blows up
    path = tmp_path / "w.yaml"
    path.write_text(yaml.safe_dump(mj))
    status = main(["run", str(path), "--out", str(tmp_path / "r"), "--quiet", "--no-figures"])
    err = capsys.readouterr().err
    assert status == 1 and "run stopped" in err, err
    assert "coopmj: warning: MuJoCo: Nan, Inf or huge value" in err, err
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert (tmp_path / "r" / "metrics.json").exists()  # a run that fails midway keeps its record


def test_default_run_directories_do_not_collide(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(_text(duration=0.2))
    for _ in range(2):
        assert main(["run", str(path), "--quiet", "--no-figures"]) == 0
    runs = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert len(runs) == 2 and all(r.startswith("small-") for r in runs), runs


def test_write_run_api_refuses_an_occupied_directory(tmp_path):
    (tmp_path / "x").write_text("")
    with pytest.raises(output.OutputError, match="not empty"):
        output.RunDirectory(tmp_path)
    assert Path(tmp_path / "x").exists()


@pytest.mark.parametrize("key", ["\x1e", "a\u2028b", "x\ny", "\x85", "k" * 5000])
def test_unknown_key_with_line_breaks_or_huge_is_one_line(tmp_path, capsys, key):
    # str.splitlines (and terminals) break at more than \n: a key from the file is shown
    # escaped, and a huge one cut, so the refusal stays one line of bounded length.
    data = copy.deepcopy(SMALL)
    data["controller"] = {key: None}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data, allow_unicode=False))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "unknown key in controller" in err, err
    assert len(err) < 500

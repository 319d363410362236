"""The network model's keys and faults, malformed: refused before anything runs, one line
naming the key and what is allowed, exit 2 (the style of test_scenario_refusals)."""

import copy

import pytest
import yaml

from coopmj.cli import main

from .conftest import SMALL
from .test_scenario_refusals import _set

MUJOCO = copy.deepcopy(SMALL)
MUJOCO.update(plant="mujoco", physics_dt=0.002)

CASES = [
    # (description, key, value, the key path the message must name, plant)
    ("jitter on the ideal plant", "graph.jitter", 0.05, "graph.jitter", "ideal"),
    ("loss on the ideal plant", "graph.packet_loss", 0.1, "graph.packet_loss", "ideal"),
    (
        "faults on the ideal plant",
        "faults",
        [{"robot": 0, "at": 1.0, "kind": "remove"}],
        "faults",
        "ideal",
    ),
    ("per-link delays on the ideal plant", "graph.delays", [[0, 1, 0.1]], "graph.delays", "ideal"),
    ("negative jitter", "graph.jitter", -0.01, "graph.jitter", "mujoco"),
    ("loss of one", "graph.packet_loss", 1.0, "graph.packet_loss", "mujoco"),
    (
        "Gilbert-Elliott probability above one",
        "graph.packet_loss",
        {"p_good_to_bad": 1.5, "p_bad_to_good": 0.2, "loss_in_bad": 0.5},
        "graph.packet_loss",
        "mujoco",
    ),
    (
        "Gilbert-Elliott without its bad state's loss",
        "graph.packet_loss",
        {"p_good_to_bad": 0.1, "p_bad_to_good": 0.2},
        "graph.packet_loss",
        "mujoco",
    ),
    ("per-link delay on no link", "graph.delays", [[0, 2, 0.1]], "graph.delays[0]", "mujoco"),
    ("per-link delay of two numbers", "graph.delays", [[0, 1]], "graph.delays[0]", "mujoco"),
    ("negative per-link delay", "graph.delays", [[0, 1, -0.1]], "graph.delays[0]", "mujoco"),
    (
        "per-link delay robot out of range",
        "graph.delays",
        [[0, 9, 0.1]],
        "graph.delays[0]",
        "mujoco",
    ),
    (
        "switching times out of order",
        "graph.switching",
        [{"at": 1.0, "edges": [[0, 1]]}, {"at": 0.5, "edges": [[1, 2]]}],
        "graph.switching[1].at",
        "mujoco",
    ),
    (
        "switching after the end",
        "graph.switching",
        [{"at": 5.0, "edges": [[0, 1]]}],
        "graph.switching[0].at",
        "mujoco",
    ),
    (
        "switching edge of three numbers",
        "graph.switching",
        [{"at": 1.0, "edges": [[0, 1, 1.0]]}],
        "graph.switching[0].edges[0]",
        "mujoco",
    ),
    (
        "switching self-loop",
        "graph.switching",
        [{"at": 1.0, "edges": [[2, 2]]}],
        "graph.switching[0].edges[0]",
        "mujoco",
    ),
    (
        "link failures without dwell",
        "graph.switching",
        {"link_failure_rate": 0.1},
        "graph.switching",
        "mujoco",
    ),
    ("zero max_age", "graph.max_age", 0.0, "graph.max_age", "mujoco"),
    (
        "fault of an unknown kind",
        "faults",
        [{"robot": 0, "at": 1.0, "kind": "explode"}],
        "faults[0].kind",
        "mujoco",
    ),
    (
        "fault on no robot",
        "faults",
        [{"robot": 7, "at": 1.0, "kind": "remove"}],
        "faults[0].robot",
        "mujoco",
    ),
    (
        "fault after the end",
        "faults",
        [{"robot": 0, "at": 9.0, "kind": "remove"}],
        "faults[0].at",
        "mujoco",
    ),
    (
        "every robot fails",
        "faults",
        [{"robot": j, "at": 1.0, "kind": "stop_moving"} for j in range(4)],
        "faults",
        "mujoco",
    ),
]


@pytest.mark.parametrize("what,key,value,named,plant", CASES, ids=[c[0] for c in CASES])
def test_refused_with_key_named(tmp_path, capsys, what, key, value, named, plant):
    data = copy.deepcopy(MUJOCO if plant == "mujoco" else SMALL)
    _set(data, key, value)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert f": {named}" in err and "allowed" in err, err


def test_validate_says_how_connected_the_network_stays(tmp_path, capsys):
    """One line per graph of a schedule (connected, jointly connected, or a warning that no
    union is), and one for the robots that remain after faults; exit status 0."""
    data = copy.deepcopy(MUJOCO)
    data["graph"]["switching"] = [
        {"at": 0.5, "edges": [[0, 1], [2, 3]]},  # apart, joined by the next
        {"at": 1.0, "edges": [[1, 2], [2, 3], [3, 0]]},
        {"at": 1.5, "edges": [[0, 1]]},  # apart to the end
    ]
    data["faults"] = [{"robot": 1, "at": 1.6, "kind": "remove"}]
    path = tmp_path / "net.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["validate", str(path)]) == 0
    err = capsys.readouterr().err.splitlines()
    notes = [line for line in err if "graph" in line or "faults" in line]
    assert "the base graph (t = 0-0.5 s): connected" in notes[0]
    assert "graph.switching[0] (t = 0.5-1 s): not connected" in notes[1]
    assert "jointly connected: the union of the graphs over t = 0.5-1.5 s" in notes[1]
    assert "graph.switching[1] (t = 1-1.5 s): connected" in notes[2]
    assert (
        notes[3].startswith("coopmj: warning: graph.switching[2]")
        and "cannot be reached" in notes[3]
    )
    assert notes[4].startswith("coopmj: warning: faults: the 3 robots without a fault ([0, 2, 3])")

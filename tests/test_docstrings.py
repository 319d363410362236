"""The public entry points document every parameter in a numpydoc ``Parameters`` section."""

from __future__ import annotations

import inspect
import re

import pytest

from coopmj import api
from coopmj.control.controller import CooperativeController
from coopmj.plants.ideal import IdealPlant
from coopmj.plants.mujoco_plant import MujocoPlant
from coopmj.plants.scene import compose_scene
from coopmj.scenario import build, load_scenario
from coopmj.sim.loop import build_controller, drive, make_plant
from coopmj.sim.output import write_run
from coopmj.sim.runner import simulate
from coopmj.sweep.spec import load_spec

ENTRY_POINTS = [
    api.load,
    api.simulate,
    api.Run.save,
    load_scenario,
    build,
    build_controller,
    make_plant,
    drive,
    simulate,
    write_run,
    compose_scene,
    load_spec,
    CooperativeController,
    MujocoPlant,
    IdealPlant,
]


def _documented(doc: str) -> set[str]:
    """Names listed in a numpydoc Parameters section (``a``, or ``a, b`` on one line)."""
    section = re.search(r"Parameters\n\s*-+\n(.*?)(?:\n\s*\n\s*[A-Z]\w+\n\s*-+\n|\Z)", doc, re.S)
    assert section, "no Parameters section"
    names = set()
    for line in section.group(1).splitlines():
        if line.strip() and not line[0].isspace():  # a name line, not its description
            names.update(n.strip() for n in line.split(","))
    return names


@pytest.mark.parametrize("entry", ENTRY_POINTS, ids=lambda e: e.__qualname__)
def test_every_parameter_is_documented(entry):
    doc = inspect.getdoc(entry) or ""
    params = inspect.signature(entry).parameters
    missing = [p for p in params if p != "self" and p not in _documented(doc)]
    assert not missing, f"{entry.__qualname__}: undocumented parameters {missing}"

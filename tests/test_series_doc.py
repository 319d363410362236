"""``timeseries.json`` beside every ``timeseries.npz`` describes exactly the arrays the file
holds (name, shape, unit, meaning), and docs/timeseries.md is generated from the same
field declarations."""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from coopmj.scenario import build, load_scenario
from coopmj.sim.output import write_run
from coopmj.sim.runner import simulate
from coopmj.sim.series_doc import describe, markdown
from coopmj.sim.timeseries import Timeseries

ROOT = Path(__file__).resolve().parents[1]


def test_the_docs_page_is_the_generated_one():
    page = (ROOT / "docs/timeseries.md").read_text()
    assert page == markdown(), "regenerate: python -m coopmj.sim.series_doc > docs/timeseries.md"


def test_every_field_is_described_with_a_unit():
    described = describe()
    assert list(described) == [f.name for f in fields(Timeseries)]
    for name, d in described.items():
        assert d["unit"] and d["meaning"], name
        assert d["kind"] in ("recorded", "diagnostic", "network", "derived"), name
        if d["components"] is not None:
            assert len(d["components"]) == d["shape"][-1], name
        if isinstance(d["unit"], list):
            assert len(d["unit"]) == len(d["components"]), name


@pytest.mark.parametrize("plant", ["ideal", "mujoco"])
def test_a_run_directory_describes_every_array_of_its_npz(request, plant, tmp_path):
    scenario = request.getfixturevalue("mj" if plant == "mujoco" else "small")
    scenario["duration"] = 0.2
    setup = build(load_scenario(scenario))
    out = write_run(tmp_path / "run", setup, simulate(setup, progress=False))
    description = json.loads((out / "timeseries.json").read_text())
    with np.load(out / "timeseries.npz") as z:
        arrays = {k: z[k] for k in z.files}
    assert list(description["arrays"]) == list(arrays)  # the same names, the file's order
    n, m = len(arrays["time"]), setup.size
    assert description["dimensions"]["n"]["size"] == n
    assert description["dimensions"]["m"]["size"] == m
    diagnostics = {"wheel_slip", "saturated", "floor_contact"}
    assert (diagnostics <= set(arrays)) == (plant == "mujoco")
    for name, a in arrays.items():
        d = description["arrays"][name]
        symbolic = tuple({"n": n, "m": m}.get(s, s) for s in d["shape"])
        assert a.shape == symbolic == tuple(d["size"]), name
        assert d["dtype"] == str(a.dtype) == "float64", name  # as docs/timeseries.md says
        assert d["unit"] and d["meaning"], name

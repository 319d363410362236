"""Generated malformed scenarios (hypothesis): every one is accepted or refused cleanly.

"Cleanly" is what a user sees from ``coopmj validate``: exit status 0 or 2, and for 2 one
line that names a key path (or the file) and says what is allowed. Any other exception, a
traceback, or a multi-line message is a defect. The strategies mutate a valid scenario the
way hand edits go wrong: a value of the wrong type or size, out of range, non-finite, a key
misspelt, deleted or added, a section replaced by a scalar, and raw text that is not YAML
at all. About 700 examples; it runs within a minute on the CI machine.
"""

from __future__ import annotations

import copy
import math
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coopmj.cli import main
from coopmj.scenario import ScenarioError, load_scenario
from coopmj.scenario.yaml_io import parse_yaml

from .conftest import SMALL

FUZZ = settings(
    max_examples=250,
    deadline=None,  # wall time is the host's business; the bound here is "no hang, no crash"
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    derandomize=True,  # the same examples every run: a failure here reproduces
)


def _paths(node, prefix=""):
    """Every key path of a nested mapping, sections included."""
    for key, value in node.items():
        path = f"{prefix}.{key}" if prefix else key
        yield path
        if isinstance(value, dict):
            yield from _paths(value, path)


BASE = copy.deepcopy(SMALL)
BASE.update(plant="ideal", expect={"after": 1.0, "formation_error_below": 1.0})
KEY_PATHS = sorted(_paths(BASE)) + ["robots.torque_limit", "graph.delays", "record_dt"]

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e-12, 1e9, 1e300, 0.5, 2, 10000, 10001]),
    st.text(max_size=12),
    st.sampled_from(["ring", "complete", "custom", "mujoco", "ideal", "figure8", "line"]),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=6), st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=20,
)


@st.composite
def mutated(draw):
    """A valid scenario with one to three of its keys changed, deleted or misspelt."""
    data = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(KEY_PATHS))
        *sections, leaf = path.split(".")
        node = data
        for part in sections:
            if not isinstance(node.get(part), dict):
                node[part] = {}
            node = node[part]
        action = draw(st.sampled_from(["set", "set", "set", "delete", "misspell"]))
        if action == "delete":
            node.pop(leaf, None)
        elif action == "misspell":
            value = node.pop(leaf, None)
            node[leaf[:-1] + draw(st.sampled_from("xyz_"))] = value
        else:
            node[leaf] = draw(values)
    return data


def _clean_refusal(exc: ScenarioError) -> None:
    message = str(exc)
    assert message and "\n" not in message, message
    assert len(message) < 400, message
    assert "allowed" in message or "Assumption" in message or "not valid YAML" in message, message


@FUZZ
@given(mutated())
def test_mutated_scenarios_are_accepted_or_refused_with_a_key(data):
    try:
        load_scenario(data)
    except ScenarioError as exc:
        _clean_refusal(exc)


yaml_text = st.one_of(
    st.text(max_size=200),
    st.text(alphabet=st.sampled_from(list("[]{}:,-&*!|>'\"#%@`?\n \t abc01.e+")), max_size=200),
    st.builds(
        lambda lines: "\n".join(lines),
        st.lists(
            st.sampled_from(
                [
                    "name: x",
                    "name: &a [1, 2]",
                    "duration: *a",
                    "duration: 1e6",
                    "duration: 1.0e+9",
                    "robots:",
                    "  count: 3",
                    "  count: 4",
                    "<<: {duration: 2}",
                    "robots: {count: 2, mass: {nominal: .inf}}",
                    "trajectory: {type: figure8, rate: 0}",
                    "controller: {K: [1e6, 1e6]}",
                    "!!python/object:os.system ls",
                    "? [a, b]\n: 1",
                    "--- \n...",
                    "\ufeffname: bom",
                ]
            ),
            max_size=10,
        ),
    ),
)


@FUZZ
@given(yaml_text)
def test_arbitrary_text_parses_or_is_refused(text):
    try:
        data = parse_yaml(text)
    except ScenarioError as exc:
        _clean_refusal(exc)
        return
    if isinstance(data, dict):
        try:
            load_scenario(data)
        except ScenarioError as exc:
            _clean_refusal(exc)


@settings(FUZZ, max_examples=60)
@given(mutated())
def test_the_command_line_refuses_in_one_line(capsys, data):
    """The same through ``coopmj validate``: exit 0 or 2, and 2 comes with one line."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "s.yaml"
        try:
            path.write_text(yaml.safe_dump(data))
        except (yaml.YAMLError, UnicodeEncodeError):  # hypothesis text YAML cannot hold
            return
        status = main(["validate", str(path)])
    err = capsys.readouterr().err.strip()
    assert status in (0, 2), err
    if status == 2:
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"coopmj: error: {path}"), err


def test_the_fuzzer_does_reach_refusals_and_acceptances():
    """The mutations are neither all fatal nor all harmless: both outcomes occur. Most
    mutations are fatal (about 5 % are accepted), and which examples hypothesis draws
    depends on more than the seed (4 of 100 accepted in one run, over 5 in another), so
    the count is taken over as many examples as the fuzz tests themselves draw."""
    outcomes = []

    @settings(FUZZ, max_examples=250)
    @given(mutated())
    def probe(data):
        try:
            load_scenario(data)
            outcomes.append(True)
        except ScenarioError:
            outcomes.append(False)

    probe()
    accepted = sum(outcomes)
    assert 5 <= accepted <= len(outcomes) - 5, (accepted, len(outcomes))
    assert not math.isnan(accepted)


@pytest.mark.parametrize("text", ["!!python/object/apply:os.system ['true']", "a: !!binary AAAA"])
def test_tags_beyond_the_safe_schema_are_refused_or_inert(text):
    """No tag runs code: python tags are refused, standard ones stay data."""
    try:
        data = parse_yaml(text)
    except ScenarioError as exc:
        _clean_refusal(exc)
    else:
        assert data == {"a": b"\x00\x00\x00"}

"""Scenario files: typed vocabulary (:mod:`.schema`), YAML loading with refusals that name the
key (:mod:`.loader`), cross-field and assumption checks (:mod:`.validate`), and the objects
a run is made of (:mod:`.build`)."""

from .build import Setup, build
from .errors import ScenarioError
from .loader import load_scenario, to_mapping
from .schema import Scenario

__all__ = ["Scenario", "ScenarioError", "Setup", "build", "load_scenario", "to_mapping"]

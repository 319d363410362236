"""The one exception of the scenario layer: a refused scenario, naming the offending key."""

from __future__ import annotations

__all__ = ["ScenarioError"]


class ScenarioError(ValueError):
    """A scenario is refused. ``path`` is the dotted key path, e.g. ``robots.mass.spread``."""

    def __init__(self, path: str, message: str):
        super().__init__(f"{path}: {message}" if path else message)
        self.path = path

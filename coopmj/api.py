"""The Python API: load a scenario, override keys, simulate, read the metrics and series.

::

    import coopmj

    scenario = coopmj.load("paper_fig3", overrides={"duration": 5.0})
    run = coopmj.simulate(scenario)
    run.metrics["formation_error_final"], run.series.formation_error
    run.save("runs/short")

The names follow dm_control's ``suite.load(name, task_kwargs=...)`` (a shipped scenario by
name, or any file) and python-control's response objects (``simulate`` returns one object
that holds the time series and its summary). It is a thin layer over the command line's own
steps: :func:`coopmj.scenario.load_scenario`, :func:`coopmj.scenario.build`,
:func:`coopmj.sim.runner.simulate` and :class:`coopmj.sim.output.RunDirectory`, so a run
made here and ``coopmj run`` of the same scenario give the same metrics and files.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .resources import scenarios_dir
from .scenario import Scenario, ScenarioError, Setup, build, load_scenario

if TYPE_CHECKING:
    from .sim.metrics import RunMetrics
    from .sim.timeseries import Timeseries

__all__ = ["Run", "load", "simulate"]


def _yaml_value(value: Any) -> str:
    """A Python value as the YAML text of a ``--set key=value`` override (JSON is YAML)."""

    def plain(v: Any) -> Any:
        if isinstance(v, (np.generic, np.ndarray)):
            return v.tolist()
        raise TypeError(f"{type(v).__name__} is not a scenario value")

    return json.dumps(value, default=plain, allow_nan=False)


def _source(source: str | Path | Mapping[str, Any]) -> str | Path | dict:
    if isinstance(source, Mapping):
        return dict(source)
    path = Path(source)
    if not path.exists() and path.suffix == "" and path.parent == Path("."):
        shipped = scenarios_dir() / f"{path.name}.yaml"
        if shipped.is_file():  # a shipped scenario by name, e.g. "paper_fig3"
            return shipped
    return path


def load(
    source: str | Path | Mapping[str, Any], overrides: Mapping[str, Any] | None = None
) -> Scenario:
    """Read and validate a scenario, with keys overridden.

    Parameters
    ----------
    source
        A scenario YAML file; the name of a shipped scenario (``"paper_fig3"``, the stem of
        a file in ``scenarios/``); or an already parsed mapping.
    overrides
        ``{"key.path": value}``, as ``coopmj run --set key.path=value`` with the value a
        Python one (numbers, bools, strings, lists, dicts), e.g.
        ``{"duration": 5.0, "controller.adapt": False}``. Shortening ``duration`` moves
        ``expect.after`` with it, as on the command line; the note saying so is issued as a
        :class:`UserWarning`.

    Returns
    -------
    Scenario
        The typed scenario, every default filled in.

    Raises
    ------
    ScenarioError
        A key or value is not allowed (the message names the key path and what is allowed).
    FileNotFoundError
        ``source`` is neither a file nor a shipped scenario's name.
    """
    data = _source(source)
    if isinstance(data, Path) and not data.is_file():
        raise FileNotFoundError(f"{source}: no such scenario file or shipped scenario")
    items = []
    for key, value in (overrides or {}).items():
        try:
            items.append(f"{key}={_yaml_value(value)}")
        except (TypeError, ValueError) as exc:
            raise ScenarioError(
                str(key), f"{exc}; allowed: numbers, bools, strings, lists, dicts"
            ) from None
    notes: list[str] = []
    scenario = load_scenario(data, items, notes)
    for note in notes:
        warnings.warn(note, UserWarning, stacklevel=2)
    return scenario


@dataclass(frozen=True)
class Run:
    """One simulated run: what ``coopmj run`` writes into a run directory, in memory.

    Attributes
    ----------
    setup
        The built scenario (graph, reference, offsets, drawn true parameters).
    metrics
        The run's ``metrics.json`` (:class:`coopmj.sim.metrics.RunMetrics`): errors in m,
        headings in rad, times in s, ``expect`` and ``settling_time_s``.
    series
        Its ``timeseries.npz`` (:class:`coopmj.sim.timeseries.Timeseries`; every array's
        shape and unit in docs/timeseries.md).
    diverged
        Why the run stopped early, or None.
    """

    setup: Setup
    metrics: RunMetrics
    series: Timeseries
    diverged: str | None
    _result: Any = None  # the runner's RunResult, for save()

    @property
    def scenario(self) -> Scenario:
        """The scenario that was run."""
        return self.setup.scenario

    @property
    def passed(self) -> bool | None:
        """The scenario's ``expect`` held (None: it sets none)."""
        return self.metrics["expect_passed"]

    def save(self, path: str | Path, *, figures: bool = True, force: bool = False) -> Path:
        """Write the run directory ``coopmj run --out`` writes, whole or not at all.

        Parameters
        ----------
        path
            The directory: new or empty (or replaced with ``force``).
        figures
            Also draw the PNG figures (imports matplotlib).
        force
            Replace a directory that holds files.

        Returns
        -------
        Path
            ``path``.

        Raises
        ------
        coopmj.sim.output.OutputError
            ``path`` cannot be written (the message names it).
        """
        from .sim.output import write_run

        draw = None
        if figures:
            from .figures.write import run_figures

            draw = run_figures(self.setup, self._result)
        return write_run(Path(path), self.setup, self._result, figures=draw, force=force)


def simulate(scenario: Scenario | Setup, *, progress: bool = False) -> Run:
    """Run a scenario to its end (or until it diverges) headless.

    Parameters
    ----------
    scenario
        What :func:`load` returned (built here: its seed draws the true parameters), or an
        already built :class:`coopmj.scenario.Setup`.
    progress
        Show a progress bar on stderr.

    Returns
    -------
    Run
        The metrics, the series and a :meth:`Run.save` for the run directory.
    """
    from .sim.runner import simulate as run_loop

    setup = scenario if isinstance(scenario, Setup) else build(scenario)
    result = run_loop(setup, progress=progress)
    return Run(setup, result.metrics, result.timeseries, result.diverged, result)

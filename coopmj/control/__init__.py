"""Dong & Farrell (2009) cooperative control laws, pure numpy, vectorised over robots.

Importing this package never imports mujoco or viser.

- :mod:`.chained`: chained-form transformation with formation offsets (eq. 7)
- :mod:`.reference`: desired trajectories and Assumption 2 (eq. 8)
- :mod:`.graph`: communication graphs and Assumption 1
- :mod:`.kinematic`: errors (9)-(10), z dynamics (11), laws (13)-(14) / (20)-(21)
- :mod:`.adaptive`: laws (18)-(19) in body velocities
- :mod:`.delay`: history buffer for delayed neighbour values (Theorem 2)
- :mod:`.controller`: all of it composed, with the exact eta'
"""

from .config import ControllerCfg, EstimateBoundsCfg, EstimatesCfg
from .controller import ControlOutput, CooperativeController
from .graph import Graph, GraphError, make_graph
from .reference import AssumptionError, Circle, Figure8, Line, Trajectory, check_assumption2

__all__ = [
    "AssumptionError",
    "Circle",
    "ControlOutput",
    "ControllerCfg",
    "CooperativeController",
    "EstimateBoundsCfg",
    "EstimatesCfg",
    "Figure8",
    "Graph",
    "GraphError",
    "Line",
    "Trajectory",
    "check_assumption2",
    "make_graph",
]

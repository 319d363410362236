"""The closed loop, assembled from outside and driven by one generator.

Every consumer (the headless runner, the off-screen renderer, ``run --video`` and the
browser viewer) builds its loop the same way and drives it with :func:`drive`::

    controller = build_controller(setup)
    plant = make_plant(setup, controller)
    for snap in drive(plant, times):
        ...

The controller is built from the setup's controller configuration and the robots' R and L
only; the plant from its own configuration (:mod:`coopmj.plants.config`). Neither reads the
scenario, and the plant is handed its controller rather than building one.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

from ..control.controller import CooperativeController
from ..plants.base import Plant, Snapshot
from ..plants.config import IdealPlantCfg, MujocoPlantCfg
from ..scenario.build import Setup

__all__ = ["build_controller", "drive", "make_plant"]


def build_controller(setup: Setup) -> CooperativeController:
    """The cooperative controller of ``setup``: its gains, graph, offsets, reference,
    delays, the robots' wheel radius and half axle (never their mass or inertia), and the
    MuJoCo motors' torque limit (what ``controller.adapt_when_saturated`` needs).

    Parameters
    ----------
    setup
        A built scenario (:func:`coopmj.scenario.build`).
    """
    return CooperativeController(
        setup.controller,
        setup.graph,
        setup.offsets,
        setup.geometry.wheel_radius,
        setup.geometry.half_axle,
        setup.trajectory,
        delays=None if setup.network is not None else setup.delays,
        network=setup.network,
        torque_limit=setup.plant.torque_limit,
        delay_step_nodes=setup.plant.broadcasts_per_step,
    )


def make_plant(setup: Setup, controller: CooperativeController) -> Plant:
    """The scenario's plant (MuJoCo or the ideal reduced model) with ``controller`` in the
    loop, at the setup's initial state.

    Parameters
    ----------
    setup
        A built scenario; only its plant configuration and initial state are used.
    controller
        The controller in the loop (:func:`build_controller`).
    """
    cfg = setup.plant
    if isinstance(cfg, IdealPlantCfg):
        from ..plants.ideal import IdealPlant  # scipy's solvers: only for this plant

        return IdealPlant(cfg, setup.initial, controller)
    if isinstance(cfg, MujocoPlantCfg):
        from ..plants.mujoco_plant import MujocoPlant  # mujoco and the compiled loop

        return MujocoPlant(cfg, setup.initial, controller)
    raise TypeError(f"no plant for configuration {type(cfg).__name__}")


def drive(plant: Plant, times: Iterable[float]) -> Iterator[Snapshot]:
    """Advance ``plant`` to each of ``times`` in turn and yield its snapshot there.

    A time not after the plant's own is snapshotted without advancing (so the first of
    ``times`` is usually 0: the initial state). Raises
    :class:`~coopmj.plants.base.SimulationDiverged` from the plant when the physics or the
    solver fails; what was yielded before stays valid.

    Parameters
    ----------
    plant
        The closed loop (:func:`make_plant`).
    times
        Increasing simulated times [s]; may be an endless iterator (the viewer's).
    """
    for t in times:
        if t > plant.time:
            plant.advance(float(t))
        yield plant.snapshot()

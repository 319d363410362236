"""Preallocated time series of a run, written as ``timeseries.npz``.

A run that stops early keeps what it recorded: :meth:`Recorder.arrays` returns only the
samples taken so far.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..control.adaptive import lyapunov_dynamic
from ..control.kinematic import lyapunov_kinematic
from ..plants.base import Snapshot
from .errors import centroid_error, formation_error, heading_error

__all__ = ["Recorder"]


class Recorder:
    """Samples snapshots at fixed times; per robot arrays are (samples, m, ...)."""

    def __init__(self, n_samples: int, m: int, offsets: np.ndarray, trajectory, Gamma: np.ndarray,
                 extras: dict[str, tuple] | None = None):
        self.offsets, self.trajectory, self.Gamma = offsets, trajectory, Gamma
        self.n = 0
        shapes = {
            "time": (), "pose": (m, 3), "velocity": (m, 2), "torque": (m, 2), "z": (m, 3),
            "e_nu": (m, 2), "estimates": (m, 2), "params_true": (m, 2), "reference": (3,),
            "lyapunov": (), "lyapunov_kinematic": (), "formation_error": (),
            "centroid_error": (), "heading_error": (),
        }
        shapes.update(extras or {})
        self._data = {k: np.full((n_samples,) + tuple(s), np.nan) for k, s in shapes.items()}

    def add(self, snap: Snapshot) -> dict[str, float]:
        """Record one snapshot and return its scalar errors."""
        k, d = self.n, self._data
        out = snap.control
        ref = self.trajectory.jet(snap.t).pose
        d["time"][k] = snap.t
        d["pose"][k], d["velocity"][k], d["torque"][k] = snap.pose, snap.nu, snap.tau
        d["z"][k], d["e_nu"][k], d["estimates"][k] = out.z, out.e_nu, snap.a_hat
        d["params_true"][k], d["reference"][k] = snap.params_true, ref
        d["lyapunov"][k] = lyapunov_dynamic(out.z, out.e_nu, snap.params_true - snap.a_hat,
                                            snap.params_true, self.Gamma).sum()
        d["lyapunov_kinematic"][k] = lyapunov_kinematic(out.z).sum()
        errors = {
            "formation_error": formation_error(snap.pose, self.offsets),
            "centroid_error": centroid_error(snap.pose, ref[:2]),
            "heading_error": heading_error(snap.pose),
        }
        for name, value in errors.items():
            d[name][k] = value
        for name, value in snap.extras.items():
            if name in d:
                d[name][k] = value
        self.n += 1
        return errors

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: v[: self.n] for k, v in self._data.items()}

    def save(self, path: Path) -> None:
        np.savez_compressed(path, **self.arrays())

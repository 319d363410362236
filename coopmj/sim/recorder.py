"""Preallocated time series of a run, written as ``timeseries.npz``.

Each sample stores only what the plant reports (copies into preallocated arrays); the
derived series (errors, Lyapunov functions, reference) are computed once, vectorised, when
the arrays are read, which keeps logging cheap inside the loop. A run that stops early
keeps what it recorded: :meth:`Recorder.arrays` returns only the samples taken so far.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..control.adaptive import lyapunov_dynamic
from ..control.kinematic import lyapunov_kinematic
from ..plants.base import Snapshot
from .errors import centroid_error, formation_error, heading_spread

__all__ = ["Recorder", "sample_errors"]


def sample_errors(snap: Snapshot, offsets: np.ndarray, trajectory) -> dict[str, float]:
    """Formation, centroid and heading errors of one snapshot (for live consumers)."""
    ref = trajectory.jet(snap.t).pose
    return {
        "formation_error": formation_error(snap.pose, offsets),
        "centroid_error": centroid_error(snap.pose, ref[:2]),
        "heading_error": heading_spread(snap.pose),  # eq. (23); the key is the file format's
    }


def _formation_errors(pose: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """:func:`formation_error` of every sample (n, m, 3): all at once for a few robots."""
    if pose.shape[1] > 64:
        return np.array([formation_error(p, offsets) for p in pose])
    e = pose[:, :, :2] - offsets
    d = e[:, :, None, :] - e[:, None, :, :]
    return np.sqrt(np.einsum("nijk,nijk->nij", d, d).max(axis=(1, 2))) if len(e) else np.zeros(0)


class Recorder:
    """Samples snapshots at fixed times; per robot arrays are (samples, m, ...)."""

    def __init__(
        self,
        n_samples: int,
        m: int,
        offsets: np.ndarray,
        trajectory,
        Gamma: np.ndarray,
        extras: dict[str, tuple] | None = None,
    ):
        self.offsets, self.trajectory, self.Gamma = offsets, trajectory, Gamma
        self.n = 0
        shapes = {
            "time": (),
            "pose": (m, 3),
            "velocity": (m, 2),
            "torque": (m, 2),
            "z": (m, 3),
            "e_nu": (m, 2),
            "estimates": (m, 2),
            "params_true": (m, 2),
        }
        shapes.update(extras or {})
        self._data = {k: np.full((n_samples,) + tuple(s), np.nan) for k, s in shapes.items()}
        self._extras = tuple(extras or ())
        self._derived: tuple[int, dict] | None = None

    def add(self, snap: Snapshot) -> None:
        """Record one snapshot."""
        k, d = self.n, self._data
        out = snap.control
        d["time"][k] = snap.t
        d["pose"][k], d["velocity"][k], d["torque"][k] = snap.pose, snap.nu, snap.tau
        d["z"][k], d["e_nu"][k], d["estimates"][k] = out.z, out.e_nu, snap.a_hat
        d["params_true"][k] = snap.params_true
        for name in self._extras:
            d[name][k] = snap.extras[name]
        self.n += 1

    def _derive(self, a: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        t, pose = a["time"], a["pose"]
        reference = self.trajectory.jet(t).pose if len(t) else np.zeros((0, 3))
        a_tilde = a["params_true"] - a["estimates"]
        return {
            "reference": reference,
            "lyapunov": lyapunov_dynamic(
                a["z"], a["e_nu"], a_tilde, a["params_true"], self.Gamma
            ).sum(-1),
            "lyapunov_kinematic": lyapunov_kinematic(a["z"]).sum(-1),
            "formation_error": _formation_errors(pose, self.offsets),
            "centroid_error": np.linalg.norm(
                pose[:, :, :2].mean(axis=1) - reference[:, :2], axis=-1
            ),
            "heading_error": pose[:, :, 2].max(axis=1) - pose[:, :, 2].min(axis=1),
        }

    def arrays(self) -> dict[str, np.ndarray]:
        raw = {k: v[: self.n] for k, v in self._data.items()}
        if self._derived is None or self._derived[0] != self.n:
            self._derived = (self.n, self._derive(raw))
        return {**raw, **self._derived[1]}

    def save(self, path: Path) -> None:
        np.savez_compressed(path, **self.arrays())

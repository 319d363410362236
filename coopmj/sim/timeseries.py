"""The time series of a run (``timeseries.npz``): every field listed once, with its shape.

Shapes are written with ``n`` (samples) and ``m`` (robots). The recorded series are what
the plant reports at each sample; the MuJoCo plant adds its diagnostics (None on the ideal
plant); the derived series are computed from the recorded ones when the recorder hands
its :class:`Timeseries` over (:meth:`.recorder.Recorder.timeseries`). The file's keys are
the field names, so run directories written before this type existed still load; a derived
series that such a file lacks is recomputed on load when its inputs are there
(``estimate_error`` always, ``excitation`` when ``nu_d_dot`` was recorded), and a recorded
one it lacks (``nu_d_dot``) is None.
"""

from __future__ import annotations

import zipfile
import zlib
from collections.abc import Callable
from dataclasses import MISSING, Field, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from .convergence import EXCITATION_WINDOW, estimate_error, excitation

__all__ = ["Timeseries"]


def _series(shape: tuple[str | int, ...], doc: str, *, optional: bool = False) -> Any:
    """A field of :class:`Timeseries`: its shape, in ``n`` and ``m``, checked on creation."""
    meta = {"shape": shape, "doc": doc}
    return field(default=None, metadata=meta) if optional else field(metadata=meta)


def _required(f: Field) -> bool:
    return f.default is MISSING  # the optional series (diagnostics, ...) default to None


def _shape_text(shape: tuple[str | int, ...]) -> str:
    return f"({', '.join(map(str, shape))}{',' if len(shape) == 1 else ''})"


@dataclass(frozen=True, slots=True, kw_only=True)
class Timeseries:
    """A run's samples; per robot arrays are (n, m, ...). Construction checks every shape
    against ``n = len(time)`` and ``m = pose.shape[1]`` and raises ValueError naming the
    fields that disagree."""

    # -- recorded: what the plant reports at each sample
    time: np.ndarray = _series(("n",), "sample times [s]")
    pose: np.ndarray = _series(("n", "m", 3), "(x [m], y [m], theta [rad]), continuous heading")
    velocity: np.ndarray = _series(("n", "m", 2), "body velocities (v [m/s], omega [rad/s])")
    torque: np.ndarray = _series(("n", "m", 2), "wheel torques [N m], held from t on")
    z: np.ndarray = _series(
        ("n", "m", 3), "tracking errors z = q - q_d - phi (9)-(10), chained (7)"
    )
    e_nu: np.ndarray = _series(("n", "m", 2), "velocity errors nu - nu_d (v [m/s], omega [rad/s])")
    estimates: np.ndarray = _series(("n", "m", 2), "the controller's (m_hat [kg], I_hat [kg m^2])")
    params_true: np.ndarray = _series(
        ("n", "m", 2), "effective (m [kg], I [kg m^2]) as the reduced model (6) sees them"
    )
    nu_d_dot: np.ndarray | None = _series(
        ("n", "m", 2),
        "nu_d' (v_d' [m/s^2], omega_d' [rad/s^2]), the regressor Y = diag(nu_d') of (18)-(19); "
        "None in runs recorded before it was",
        optional=True,
    )
    # -- the MuJoCo plant's diagnostics (None on the ideal plant)
    wheel_slip: np.ndarray | None = _series(
        ("n", "m", 2), "wheel slip speed (right, left) [m/s]", optional=True
    )
    saturated: np.ndarray | None = _series(
        ("n", "m", 2), "1 where a wheel's torque was clipped to the limit, else 0", optional=True
    )
    floor_contact: np.ndarray | None = _series(
        ("n", "m"), "1 where a chassis or wheel hub touched the floor, else 0", optional=True
    )
    # -- derived from the recorded series
    reference: np.ndarray = _series(("n", 3), "reference pose (x_d [m], y_d [m], theta_d [rad])")
    lyapunov: np.ndarray = _series(("n",), "V of Theorem 1, summed over robots")
    lyapunov_kinematic: np.ndarray = _series(("n",), "1/2 sum |z|^2 of Lemma 3")
    formation_error: np.ndarray = _series(("n",), "formation error, eq. (22) [m]")
    centroid_error: np.ndarray = _series(("n",), "centroid error, eq. (24) [m]")
    heading_error: np.ndarray = _series(
        ("n",),
        "spread of the headings between robots, max |theta_l - theta_j|, eq. (23) [rad]; "
        "NOT the error theta - theta_d against the reference",
    )
    estimate_error: np.ndarray = _series(
        ("n", "m"), "relative estimate error ||(a_hat - a) / a|| against params_true [-]"
    )
    excitation: np.ndarray | None = _series(
        ("n", "m"),
        f"lambda_min of the integral of Y^T Y over the last {EXCITATION_WINDOW:g} s, "
        "Y = diag(nu_d') (persistent excitation) [SI: m^2/s^3, rad^2/s^3]; None without nu_d_dot",
        optional=True,
    )

    def __post_init__(self) -> None:
        n = len(self.time) if np.ndim(self.time) == 1 else -1
        m = self.pose.shape[1] if np.ndim(self.pose) == 3 else -1
        wrong = []
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                if _required(f):
                    wrong.append(f"{f.name} is missing")
                continue
            spec = f.metadata["shape"]
            want = tuple(n if d == "n" else m if d == "m" else d for d in spec)
            if np.shape(value) != want:
                wrong.append(
                    f"{f.name} has shape {np.shape(value)}, not {_shape_text(spec)} = {want}"
                )
        if wrong:
            raise ValueError(f"inconsistent time series (n = {n}, m = {m}): {'; '.join(wrong)}")

    def __len__(self) -> int:
        """The number of samples n."""
        return len(self.time)

    @classmethod
    def required(cls) -> tuple[str, ...]:
        """The fields a Timeseries must have (all but the optional ones: the diagnostics,
        ``nu_d_dot`` and ``excitation``); a ``timeseries.npz`` may lack those it derives on
        load."""
        return tuple(f.name for f in fields(cls) if _required(f))

    def arrays(self) -> dict[str, np.ndarray]:
        """The series by name, in field order, without the absent optional ones."""
        return {f.name: value for f in fields(self) if (value := getattr(self, f.name)) is not None}

    def save(self, path: Path) -> None:
        """Write ``path`` (npz; numpy adds ``.npz`` if the name lacks it), uncompressed:
        deflate took 12 s for a 500-robot minute (0.45 s stored) and gains little on
        floating-point series."""
        np.savez(path, allow_pickle=False, **self.arrays())

    @classmethod
    def load(cls, path: Path) -> Timeseries:
        """Read a ``timeseries.npz``. Raises ValueError on a file that is not a readable npz,
        lacks a required key (naming them) or has inconsistent shapes; keys that are not
        fields are ignored. OSError if it cannot be opened."""
        path = Path(path)
        names = {f.name for f in fields(cls)}
        try:
            z = np.load(path, allow_pickle=False)
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise ValueError("a single array, not an archive")
            with z:
                missing = [k for k in cls.required() if k not in z.files and k not in _DERIVED]
                arrays = {} if missing else {k: z[k] for k in z.files if k in names}
        except (ValueError, zipfile.BadZipFile, zlib.error, EOFError) as exc:
            raise ValueError(f"{path.name} is not a readable npz file ({exc})") from None
        if missing:
            raise ValueError(f"{path.name} lacks {', '.join(missing)}")
        for name, derive in _DERIVED.items():  # written before the series existed
            if name not in arrays and (value := derive(arrays)) is not None:
                arrays[name] = value
        try:
            return cls(**arrays)
        except ValueError as exc:
            raise ValueError(f"{path.name}: {exc}") from None


def _excitation(a: dict[str, np.ndarray]) -> np.ndarray | None:
    return None if "nu_d_dot" not in a else excitation(a["time"], a["nu_d_dot"])


_DERIVED: dict[str, Callable[[dict[str, np.ndarray]], np.ndarray | None]] = {
    "estimate_error": lambda a: estimate_error(a["estimates"], a["params_true"]),
    "excitation": _excitation,
}
"""Derived series that older run directories lack, recomputed on load from recorded ones."""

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
from .npz import write_npz

__all__ = ["DIMENSIONS", "Timeseries", "Unit"]

DIMENSIONS = {
    "n": "samples (len(time))",
    "m": "robots",
    "e": "network links (len(links)): every pair of robots that any of the run's graphs joins",
}
"""The symbolic dimensions of the shapes below."""


Unit = str | tuple[str, ...]
"""A series' unit: one for all its values, or one per component (its last axis)."""


def _series(
    shape: tuple[str | int, ...],
    doc: str,
    *,
    unit: Unit,
    components: tuple[str, ...] | None = None,
    kind: str = "recorded",
    optional: bool = False,
) -> Any:
    """A field of :class:`Timeseries`: its shape in ``n`` and ``m`` (checked on creation),
    what it means, its unit, the names of its last axis' components and its ``kind``
    (``recorded``, ``diagnostic``, ``network`` or ``derived``, the blocks of :class:`Timeseries`). These are the one
    description of ``timeseries.npz``: :mod:`.series_doc` writes them as
    ``timeseries.json`` beside every npz and as docs/timeseries.md."""
    if components is not None and len(components) != shape[-1]:
        raise ValueError(f"{len(components)} component names for a last axis of {shape[-1]}")
    if isinstance(unit, tuple) and (components is None or len(unit) != len(components)):
        raise ValueError("a unit per component needs the components' names, as many")
    meta = {"shape": shape, "doc": doc, "unit": unit, "components": components, "kind": kind}
    return field(default=None, metadata=meta) if optional else field(metadata=meta)


def _required(f: Field) -> bool:
    return f.default is MISSING  # the optional series (diagnostics, ...) default to None


def _shape_text(shape: tuple[str | int, ...]) -> str:
    return f"({', '.join(map(str, shape))}{',' if len(shape) == 1 else ''})"


_XY_THETA = ("x", "y", "theta")
_V_OMEGA = ("v", "omega")
_WHEELS = ("right", "left")  # the columns of Bbar, docs/math.md section 1
_PARAMS = ("mass", "inertia")


@dataclass(frozen=True, slots=True, kw_only=True)
class Timeseries:
    """A run's samples; per robot arrays are (n, m, ...). Construction checks every shape
    against ``n = len(time)`` and ``m = pose.shape[1]`` and raises ValueError naming the
    fields that disagree."""

    # -- recorded: what the plant reports at each sample
    time: np.ndarray = _series(("n",), "sample times", unit="s")
    pose: np.ndarray = _series(
        ("n", "m", 3),
        "robot poses; theta is continuous (not wrapped to (-pi, pi])",
        unit=("m", "m", "rad"),
        components=_XY_THETA,
    )
    velocity: np.ndarray = _series(
        ("n", "m", 2),
        "body velocities: forward speed and yaw rate",
        unit=("m/s", "rad/s"),
        components=_V_OMEGA,
    )
    torque: np.ndarray = _series(
        ("n", "m", 2),
        "wheel torques applied from this sample's time on (held over the control step)",
        unit="N m",
        components=_WHEELS,
    )
    z: np.ndarray = _series(
        ("n", "m", 3),
        "tracking errors z = q - q_d - phi of (9)-(10) in the chained coordinates (7): "
        "z1 heading, z2 and z3 position (docs/math.md sections 2-3)",
        unit=("rad", "m", "m"),
        components=("z1", "z2", "z3"),
    )
    e_nu: np.ndarray = _series(
        ("n", "m", 2),
        "velocity errors nu - nu_d of the adaptive law (18)",
        unit=("m/s", "rad/s"),
        components=_V_OMEGA,
    )
    estimates: np.ndarray = _series(
        ("n", "m", 2),
        "the controller's estimates a_hat = (m_hat, I_hat) of (19)",
        unit=("kg", "kg m^2"),
        components=_PARAMS,
    )
    params_true: np.ndarray = _series(
        ("n", "m", 2),
        "effective (m, I) as the reduced model (6) sees them (MuJoCo: with the wheels' "
        "spin inertia)",
        unit=("kg", "kg m^2"),
        components=_PARAMS,
    )
    nu_d_dot: np.ndarray | None = _series(
        ("n", "m", 2),
        "nu_d', the regressor Y = diag(nu_d') of (18)-(19); absent in runs recorded before it was",
        unit=("m/s^2", "rad/s^2"),
        components=_V_OMEGA,
        optional=True,
    )
    # -- the MuJoCo plant's diagnostics (None on the ideal plant)
    wheel_slip: np.ndarray | None = _series(
        ("n", "m", 2),
        "longitudinal wheel slip speed |v_centre - R omega_wheel| (MuJoCo plant only)",
        unit="m/s",
        components=_WHEELS,
        kind="diagnostic",
        optional=True,
    )
    saturated: np.ndarray | None = _series(
        ("n", "m", 2),
        "1 where a wheel's torque was clipped to the limit, else 0 (MuJoCo plant only)",
        unit="1",
        components=_WHEELS,
        kind="diagnostic",
        optional=True,
    )
    floor_contact: np.ndarray | None = _series(
        ("n", "m"),
        "1 where a chassis or wheel hub touched the floor, else 0 (MuJoCo plant only)",
        unit="1",
        kind="diagnostic",
        optional=True,
    )
    creep_estimate: np.ndarray | None = _series(
        ("n", "m"),
        "theta_hat_j, each robot's estimate of its lateral creep per unit reference turn "
        "rate, d_j = w1 theta_j (controller.creep_adaptation only; docs/creep.md)",
        unit="m",
        kind="recorded",
        optional=True,
    )
    # -- the network model's record (None without one: graph.packet_loss, jitter, switching,
    # per-link delays or faults; docs/network.md)
    links: np.ndarray | None = _series(
        ("e", 2),
        "the robots (i, j), i < j, of each network link: the union of every graph the run "
        "uses (the base graph and graph.switching's)",
        unit="1",
        components=("i", "j"),
        kind="network",
        optional=True,
    )
    link_active: np.ndarray | None = _series(
        ("n", "e"),
        "1 while the link is up (switching, link failures, a removed robot), else 0",
        unit="1",
        kind="network",
        optional=True,
    )
    message_age: np.ndarray | None = _series(
        ("n", "e", 2),
        "age (receive time minus send time) of the newest message each end of a link holds "
        "of the other: [..., 0] what robot i holds of robot j, [..., 1] what j holds of i; "
        "NaN before the first message arrives",
        unit="s",
        components=("at_i", "at_j"),
        kind="network",
        optional=True,
    )
    messages_received: np.ndarray | None = _series(
        ("n", "m"),
        "messages each robot has received since the start (cumulative)",
        unit="1",
        kind="network",
        optional=True,
    )
    robot_active: np.ndarray | None = _series(
        ("n", "m"),
        "1 while the robot takes part; 0 from its fault (faults:) on: the metrics and errors "
        "count only active robots",
        unit="1",
        kind="network",
        optional=True,
    )
    # -- derived from the recorded series
    reference: np.ndarray = _series(
        ("n", 3),
        "reference pose (x_d, y_d, theta_d)",
        unit=("m", "m", "rad"),
        components=_XY_THETA,
        kind="derived",
    )
    lyapunov: np.ndarray = _series(
        ("n",),
        "V = 1/2 (|z|^2 + e_nu^T Mbar e_nu + a_tilde^T Gamma^-1 a_tilde) of Theorem 1, "
        "summed over robots (the active ones, with faults); its terms have different units",
        unit="mixed",
        kind="derived",
    )
    lyapunov_kinematic: np.ndarray = _series(
        ("n",),
        "1/2 sum |z|^2 of Lemma 3, summed over robots (the active ones, with faults)",
        unit="mixed (rad^2, m^2)",
        kind="derived",
    )
    formation_error: np.ndarray = _series(
        ("n",), "formation error, eq. (22)", unit="m", kind="derived"
    )
    centroid_error: np.ndarray = _series(
        ("n",), "centroid error, eq. (24)", unit="m", kind="derived"
    )
    heading_error: np.ndarray = _series(
        ("n",),
        "spread of the headings between robots, max |theta_l - theta_j|, eq. (23); "
        "NOT the error theta - theta_d against the reference",
        unit="rad",
        kind="derived",
    )
    estimate_error: np.ndarray = _series(
        ("n", "m"),
        "relative estimate error ||(a_hat - a) / a|| (componentwise) against params_true",
        unit="1",
        kind="derived",
    )
    excitation: np.ndarray | None = _series(
        ("n", "m"),
        f"lambda_min of the integral of Y^T Y over the last {EXCITATION_WINDOW:g} s, "
        "Y = diag(nu_d') (persistent excitation): the smaller of the mass' channel "
        "(m^2/s^3) and the inertia's (rad^2/s^3), unscaled; absent without nu_d_dot",
        unit="m^2/s^3 | rad^2/s^3",
        kind="derived",
        optional=True,
    )

    def __post_init__(self) -> None:
        n = len(self.time) if np.ndim(self.time) == 1 else -1
        m = self.pose.shape[1] if np.ndim(self.pose) == 3 else -1
        e = len(self.links) if self.links is not None and np.ndim(self.links) == 2 else -1
        sizes = {"n": n, "m": m, "e": e}
        wrong = []
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                if _required(f):
                    wrong.append(f"{f.name} is missing")
                continue
            spec = f.metadata["shape"]
            want = tuple(sizes.get(d, d) if isinstance(d, str) else d for d in spec)
            if np.shape(value) != want:
                wrong.append(
                    f"{f.name} has shape {np.shape(value)}, not {_shape_text(spec)} = {want}"
                )
        if wrong:
            raise ValueError(
                f"inconsistent time series (n = {n}, m = {m}, e = {e}): {'; '.join(wrong)}"
            )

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
        """Write ``path`` (npz, as ``numpy.savez``: ``.npz`` is added if the name lacks it),
        uncompressed: deflate took 12 s for a 500-robot minute (0.45 s stored) and gains
        little on floating-point series. Series mapped from a recorder's spool are copied
        from their files (:func:`.npz.write_npz`)."""
        write_npz(path, self.arrays())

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

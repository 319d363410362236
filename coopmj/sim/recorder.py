"""Preallocated time series of a run, handed over as a :class:`.timeseries.Timeseries`.

Each sample stores only what the plant reports (copies into preallocated arrays); the
derived series (errors, Lyapunov functions, reference, estimate error, excitation) are
computed once, vectorised, when the time series is read, which keeps logging cheap inside
the loop. A run that stops early keeps what it recorded: :meth:`Recorder.timeseries` holds
only the samples taken so far.

Given a spool folder (the CLI gives one in its run directory's staging folder), a recorder
whose series would exceed :data:`SPOOL_ABOVE` keeps only a block of samples in memory and
appends full blocks to files there (:mod:`.spool`); the time series it hands over maps
those files, and the derived series are computed from them a chunk at a time. The values
are the same, bit for bit (``tests/test_spool.py``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..control.lyapunov import lyapunov_dynamic, lyapunov_kinematic
from ..heap import trim_heap
from ..plants.base import Plant, Samples, Snapshot
from ..scenario.build import Setup
from .convergence import estimate_error, excitation
from .errors import centroid_error, formation_centre, formation_error, heading_spread
from .spool import Spool, row_bytes
from .timeseries import Timeseries

__all__ = ["Recorder", "sample_errors"]


def sample_errors(snap: Snapshot, offsets: np.ndarray, trajectory) -> dict[str, float]:
    """Formation, centroid and heading errors of one snapshot (for live consumers); with
    faults, of the active robots only."""
    ref = trajectory.jet(snap.t).pose
    active = snap.extras.get("robot_active")
    if active is not None:
        f, c, h = _active_errors(snap.pose[None], offsets, ref[None], active[None])
        return {
            "formation_error": float(f[0]),
            "centroid_error": float(c[0]),
            "heading_error": float(h[0]),
        }
    return {
        "formation_error": formation_error(snap.pose, offsets),
        "centroid_error": centroid_error(snap.pose, ref[:2]),
        "heading_error": heading_spread(snap.pose),  # eq. (23); the key is the file format's
    }


def _formation_errors(
    pose: np.ndarray, offsets: np.ndarray, active: np.ndarray | None = None
) -> np.ndarray:
    """:func:`formation_error` of every sample (n, m, 3), of the robots at 1 in ``active``
    (n, m) if given (none or one active: 0): in one compiled pass for many robots
    (:mod:`coopmj.kernels.pairwise`), else all pairs at once, or per sample with ``active``."""
    if pose.shape[1] > 64:
        from ..kernels.pairwise import formation_errors  # numba: only for many robots

        return formation_errors(
            np.ascontiguousarray(pose, dtype=float),
            np.asarray(offsets, float),
            np.zeros((0, 0)) if active is None else np.ascontiguousarray(active, dtype=float),
        )
    if active is not None:
        on = active > 0.5
        return np.array(
            [
                formation_error(p[a], offsets[a]) if a.any() else 0.0
                for p, a in zip(pose, on, strict=True)
            ]
        )
    e = pose[:, :, :2] - offsets
    d = e[:, :, None, :] - e[:, None, :, :]
    return np.sqrt(np.einsum("nijk,nijk->nij", d, d).max(axis=(1, 2))) if len(e) else np.zeros(0)


SPOOL_ABOVE = 64 << 20
"""Bytes of series above which a recorder given a spool folder uses it (the CLI gives its
run directory's staging folder): smaller runs are recorded in memory, as without one."""

SPOOL_BLOCK_BYTES = 8 << 20
"""Bytes of samples a spooling recorder keeps in memory before appending them to its files
(and reads back at a time to derive the series)."""

_DERIVED_FROM = ("pose", "z", "e_nu", "estimates", "params_true", "robot_active")
"""The recorded series that :meth:`Recorder._derived` reads."""

ROBOT_BLOCK = 64
"""Robots per pass of the derived per-robot series (:func:`_per_robot`)."""


def _per_robot(fn, *arrays: np.ndarray) -> np.ndarray:
    """``fn(*arrays)`` for (n, m, ...) arrays whose result (n, m) is computed robot by
    robot, :data:`ROBOT_BLOCK` robots at a time: the same values (``fn`` works on each
    robot's columns alone), but its temporaries are those of 64 robots. Why: for 500
    robots and a minute of samples each (n, m, 2) temporary is 24 MB, and the excitation
    integral alone makes six of them, which were the largest part of a run's peak memory
    after the series themselves."""
    m = arrays[0].shape[1]
    if m <= ROBOT_BLOCK:
        return fn(*arrays)
    blocks = range(0, m, ROBOT_BLOCK)
    return np.concatenate(
        [fn(*(a[:, j : j + ROBOT_BLOCK] for a in arrays)) for j in blocks], axis=1
    )


def _active_errors(
    pose: np.ndarray, offsets: np.ndarray, reference: np.ndarray, active: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Formation (22), centroid (24) and heading spread (23) of the active robots only
    (``active`` (n, m) 0/1): the robots that dropped out keep their slots, so the centroid
    of the active ones is compared with the reference plus the mean of their offsets."""
    on = active > 0.5
    centre = formation_centre(pose, offsets, active)
    centroid = np.linalg.norm(centre - reference[:, :2], axis=-1)
    theta = pose[:, :, 2]
    heading = np.where(on, theta, -np.inf).max(axis=1) - np.where(on, theta, np.inf).min(axis=1)
    return _formation_errors(pose, offsets, active), centroid, heading


class Recorder:
    """Samples snapshots at fixed times into the recorded fields of :class:`Timeseries`;
    ``extras`` (name: per robot shape) are the plant's diagnostics among its fields."""

    def __init__(
        self,
        n_samples: int,
        m: int,
        offsets: np.ndarray,
        trajectory,
        Gamma: np.ndarray,
        extras: dict[str, tuple] | None = None,
        links: np.ndarray | None = None,
        spool: Path | None = None,
    ):
        self.offsets, self.trajectory, self.Gamma = offsets, trajectory, Gamma
        self.links = None if links is None else np.asarray(links, dtype=float)
        """(e, 2) the network model's links, recorded as they are (None: no network)."""
        shapes = {
            "time": (),
            "pose": (m, 3),
            "velocity": (m, 2),
            "torque": (m, 2),
            "z": (m, 3),
            "e_nu": (m, 2),
            "estimates": (m, 2),
            "params_true": (m, 2),
            "nu_d_dot": (m, 2),
        }
        shapes.update(extras or {})
        self._extras = tuple(extras or ())
        self._series: Timeseries | None = None
        sample_bytes = sum(row_bytes(s) for s in shapes.values())
        self._spool = None
        if spool is not None and n_samples * sample_bytes > SPOOL_ABOVE:
            self._spool = Spool(spool, shapes)
            rows = max(1, SPOOL_BLOCK_BYTES // sample_bytes)  # the block kept in memory
        else:
            rows = n_samples
        self._data = {k: np.full((rows,) + tuple(s), np.nan) for k, s in shapes.items()}
        self._row = 0
        """The next row of ``_data``: the samples recorded and not yet spooled."""

    @classmethod
    def for_run(
        cls, setup: Setup, plant: Plant, n_samples: int, spool: Path | None = None
    ) -> Recorder:
        """A recorder of ``n_samples`` samples of ``plant`` running ``setup`` (the runner's,
        and the benchmark's), spooling into ``spool`` if its series would be large."""
        return cls(
            n_samples,
            setup.size,
            setup.offsets,
            setup.trajectory,
            np.asarray(setup.controller.Gamma, float),
            plant.extra_shapes,
            setup.links,
            spool,
        )

    @property
    def n(self) -> int:
        """The samples recorded so far."""
        return self._row + (0 if self._spool is None else self._spool.rows)

    def _rows(self, count: int) -> int:
        """The first of ``count`` free rows of ``_data``: with a spool, the block is first
        written out if they do not fit (and grown if it is smaller than ``count``)."""
        if self._spool is not None and self._row + count > len(self._data["time"]):
            self._write_block()
            if count > len(self._data["time"]):
                self._data = {
                    k: np.full((count,) + v.shape[1:], np.nan) for k, v in self._data.items()
                }
        return self._row

    def _write_block(self) -> None:
        """Append the block's rows to the spool. Interrupt-safe: whenever it is stopped,
        every sample is counted once, in the block or in the spool (whose appends are all
        or nothing), so a run interrupted here keeps what it recorded."""
        if self._spool is None or not self._row:
            return
        before = self._spool.rows
        rows, self._row = self._row, 0
        try:
            self._spool.append({k: v[:rows] for k, v in self._data.items()})
        except BaseException:
            if self._spool.rows == before:  # not appended: the rows are still the block's
                self._row = rows
            raise

    def add(self, snap: Snapshot) -> None:
        """Record one snapshot."""
        k, d = self._rows(1), self._data
        out = snap.control
        d["time"][k] = snap.t
        d["pose"][k], d["velocity"][k], d["torque"][k] = snap.pose, snap.nu, snap.tau
        d["z"][k], d["e_nu"][k], d["estimates"][k] = out.z, out.e_nu, snap.a_hat
        d["params_true"][k], d["nu_d_dot"][k] = snap.params_true, out.nu_d_dot
        for name in self._extras:
            d[name][k] = snap.extras[name]
        self._row += 1  # last, in one step: an interrupt before it leaves the sample out

    def add_samples(self, samples: Samples) -> None:
        """Record consecutive snapshots at once (a few array copies for the lot)."""
        count = len(samples)
        k, d = self._rows(count), self._data
        rows = slice(k, k + count)
        out = samples.control
        d["time"][rows] = samples.t
        d["pose"][rows], d["velocity"][rows], d["torque"][rows] = (
            samples.pose,
            samples.nu,
            samples.tau,
        )
        d["z"][rows], d["e_nu"][rows], d["estimates"][rows] = out.z, out.e_nu, samples.a_hat
        d["params_true"][rows], d["nu_d_dot"][rows] = samples.params_true, out.nu_d_dot
        for name in self._extras:
            d[name][rows] = samples.extras[name]
        self._row += count  # last, in one step: an interrupt before it leaves them out

    def _lyapunov_terms(self, z, e_nu, estimates, params_true) -> np.ndarray:
        """Each robot's term of V (Theorem 1), a_tilde = a - a_hat."""
        return lyapunov_dynamic(z, e_nu, params_true - estimates, params_true, self.Gamma)

    def _derived(self, a: dict[str, np.ndarray], reference: np.ndarray) -> dict[str, np.ndarray]:
        """The derived series that each sample gives alone (all but the excitation), of the
        recorded rows ``a`` and their ``reference`` poses."""
        pose, z, e_nu = a["pose"], a["z"], a["e_nu"]
        estimates, params_true = a["estimates"], a["params_true"]
        active = a.get("robot_active")
        # With faults the errors and the Lyapunov sums count only the active robots: a
        # removed robot's z grows as the reference moves on, and is no longer the law's.
        w = 1.0 if active is None else active
        if active is not None:
            formation, centroid, heading = _active_errors(pose, self.offsets, reference, active)
        else:
            formation = _formation_errors(pose, self.offsets)
            centroid = np.linalg.norm(pose[:, :, :2].mean(axis=1) - reference[:, :2], axis=-1)
            heading = pose[:, :, 2].max(axis=1) - pose[:, :, 2].min(axis=1)  # eq. (23)
        v_terms = _per_robot(self._lyapunov_terms, z, e_nu, estimates, params_true)
        return {
            "lyapunov": (v_terms * w).sum(-1),
            "lyapunov_kinematic": (_per_robot(lyapunov_kinematic, z) * w).sum(-1),
            "formation_error": formation,
            "centroid_error": centroid,
            "heading_error": heading,
            "estimate_error": _per_robot(estimate_error, estimates, params_true),
        }

    def _reference(self, t: np.ndarray) -> np.ndarray:
        return self.trajectory.jet(t).pose if len(t) else np.zeros((0, 3))

    def _spooled(self) -> tuple[dict[str, np.ndarray], np.ndarray, dict[str, np.ndarray]]:
        """With a spool: the recorded series as read-only memmaps of its files, their
        reference poses, and the per-sample derived series (:meth:`_derived`) computed a
        chunk of samples at a time from plain reads (so that one chunk is in memory at a
        time, where reads through the maps would keep every page they touched resident)."""
        spool = self._spool
        assert spool is not None
        self._write_block()
        a = {k: spool.mapped(k) for k in spool.shapes}
        n, reference = self.n, self._reference(spool.read("time", 0, self.n))
        names = [k for k in _DERIVED_FROM if k in spool.shapes]
        chunk = max(1, SPOOL_BLOCK_BYTES // sum(spool.row_bytes[k] for k in names))
        derived: dict[str, np.ndarray] = {}
        for i in range(0, n, chunk):  # each chunk's rows written into the whole series
            rows = {k: spool.read(k, i, min(i + chunk, n)) for k in names}
            for k, v in self._derived(rows, reference[i : i + chunk]).items():
                if k not in derived:
                    derived[k] = np.empty((n, *v.shape[1:]))
                derived[k][i : i + len(v)] = v
        if not n:
            derived = self._derived(a, reference)  # nothing recorded: empty series
        return a, reference, derived

    def timeseries(self) -> Timeseries:
        """The samples recorded so far, with their derived series: views of the recorder's
        arrays (with a spool, read-only memmaps of its files), derived once per number of
        samples."""
        if self._series is not None and len(self._series) == self.n:
            return self._series
        if self._spool is None:
            a = {k: v[: self.n] for k, v in self._data.items()}
            reference = self._reference(a["time"])
            derived = self._derived(a, reference)
            nu_d_dot = a["nu_d_dot"]
        else:
            a, reference, derived = self._spooled()
            nu_d_dot = self._spool.read("nu_d_dot", 0, self.n)  # in memory, not mapped
        # The excitation integrates over time, robot by robot: from all rows at once.
        t = a["time"]
        derived["excitation"] = _per_robot(lambda x: excitation(t, x), nu_d_dot)
        if self._spool is not None:
            del nu_d_dot
            trim_heap()  # the chunks' freed temporaries (coopmj.heap)
        self._series = Timeseries(
            time=a["time"],
            pose=a["pose"],
            velocity=a["velocity"],
            torque=a["torque"],
            z=a["z"],
            e_nu=a["e_nu"],
            estimates=a["estimates"],
            params_true=a["params_true"],
            nu_d_dot=a["nu_d_dot"],
            **{name: a[name] for name in self._extras},  # the plant's diagnostics
            links=self.links,
            reference=reference,
            **derived,
        )
        return self._series

"""The formation error (22) as the recorder computes it, for few and for many robots: the
largest distance between two robots' offset-corrected positions, whichever path (all pairs
at once in numpy up to 64 robots, the compiled pass beyond, the convex hull per sample)."""

from __future__ import annotations

import numpy as np
import pytest

from coopmj.sim.errors import formation_error
from coopmj.sim.recorder import _formation_errors


def _brute(pose: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    e = pose[:, :, :2] - offsets
    d = np.linalg.norm(e[:, :, None, :] - e[:, None, :, :], axis=-1)
    return d.max(axis=(1, 2))


@pytest.mark.parametrize("m", [2, 5, 64, 65, 130])
def test_series_is_the_largest_pairwise_distance(m):
    rng = np.random.default_rng(m)
    pose, offsets = rng.normal(size=(40, m, 3)), rng.normal(size=(m, 2))
    series = _formation_errors(pose, offsets)
    np.testing.assert_allclose(series, _brute(pose, offsets), rtol=1e-12)
    np.testing.assert_allclose(series, [formation_error(p, offsets) for p in pose], rtol=1e-12)


def test_robots_on_a_circle_in_their_slots_have_the_circle_as_error():
    """100 robots in their slots, each then moved onto a circle of radius 0.3 about its
    slot (opposite ones opposite): the error is the circle's diameter."""
    m = 100
    angle = 2 * np.pi * np.arange(m) / m
    offsets = np.column_stack([np.cos(angle), np.sin(angle)]) * 5.0
    moved = offsets + 0.3 * np.column_stack([np.cos(angle), np.sin(angle)])
    pose = np.concatenate([moved, np.zeros((m, 1))], axis=1)[None]
    assert _formation_errors(pose, offsets)[0] == pytest.approx(0.6, rel=1e-12)


@pytest.mark.parametrize("m", [5, 100])
def test_a_sample_with_a_non_finite_pose_has_no_error(m):
    """A diverged sample's error is NaN on every path, not the largest of the finite ones."""
    rng = np.random.default_rng(1)
    pose, offsets = rng.normal(size=(3, m, 3)), rng.normal(size=(m, 2))
    pose[1, m // 2, 0] = np.nan
    series = _formation_errors(pose, offsets)
    assert np.isnan(series[1]) and np.isfinite(series[[0, 2]]).all()


@pytest.mark.parametrize("m", [5, 65, 130])
def test_with_faults_only_the_active_robots_count(m):
    """A run with faults: each sample's error is that of its active robots alone, 0 with
    none or one active, on the numpy and the compiled path alike."""
    rng = np.random.default_rng(m)
    pose, offsets = rng.normal(size=(40, m, 3)), rng.normal(size=(m, 2))
    active = (rng.random((40, m)) > 0.3).astype(float)
    active[0] = 0.0  # nobody left
    active[1] = 0.0
    active[1, m // 2] = 1.0  # one robot left
    pose[2:, :, :][active[2:] < 0.5] = np.nan  # a removed robot's pose plays no part
    series = _formation_errors(pose, offsets, active)
    expected = [
        _brute(p[None, a > 0.5], offsets[a > 0.5])[0] if (a > 0.5).sum() > 1 else 0.0
        for p, a in zip(pose, active, strict=True)
    ]
    np.testing.assert_allclose(series, expected, rtol=1e-12)
    assert series[0] == 0.0 and series[1] == 0.0

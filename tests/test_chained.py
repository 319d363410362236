"""Chained-form transformation (eq. 7): round trips and the identities q' = (u1, u2, u1 q2)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from coopmj.control.chained import (
    body_to_chained_inputs,
    chained_rates,
    chained_to_body,
    from_chained,
    to_chained,
)

finite = st.floats(-50, 50, allow_nan=False)
angle = st.floats(-20, 20, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(x=finite, y=finite, th=angle, px=finite, py=finite)
def test_round_trip(x, y, th, px, py):
    pose = np.array([[x, y, th]])
    off = np.array([[px, py]])
    np.testing.assert_allclose(from_chained(to_chained(pose, off), off), pose, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(q1=angle, q2=finite, q3=finite, v=finite, w=st.floats(-5, 5))
def test_input_round_trip(q1, q2, q3, v, w):
    q = np.array([q1, q2, q3])
    nu = np.array([v, w])
    np.testing.assert_allclose(chained_to_body(q, body_to_chained_inputs(q, nu)), nu, atol=1e-9)


def test_chained_identities_along_unicycle_motion():
    """Moving a unicycle with body velocity nu, d/dt to_chained(pose) equals (u1, u2, u1 q2)
    with u = P(q) nu, for every heading (checked by central differences on exact arcs)."""
    rng = np.random.default_rng(0)
    m = 200
    pose = np.column_stack([rng.uniform(-40, 40, (m, 2)), rng.uniform(-10, 10, m)])
    nu = np.column_stack([rng.uniform(-3, 3, m), rng.uniform(-2, 2, m)])
    off = rng.uniform(-5, 5, (m, 2))

    def arc(h):  # exact unicycle motion with constant nu for time h
        th = pose[:, 2] + nu[:, 1] * h
        # sin/cos differences written so that omega -> 0 stays exact enough
        x = pose[:, 0] + nu[:, 0] / nu[:, 1] * (np.sin(th) - np.sin(pose[:, 2]))
        y = pose[:, 1] - nu[:, 0] / nu[:, 1] * (np.cos(th) - np.cos(pose[:, 2]))
        return np.column_stack([x, y, th])

    h = 1e-5
    fd = (to_chained(arc(h), off) - to_chained(arc(-h), off)) / (2 * h)
    q = to_chained(pose, off)
    rates = chained_rates(q, body_to_chained_inputs(q, nu))
    np.testing.assert_allclose(fd, rates, rtol=1e-6, atol=1e-6)

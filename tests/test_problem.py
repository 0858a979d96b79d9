"""TrackingProblem: derived objects of (4), (5) and the reference map; python-control round trip."""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.signal import cont2discrete

from lqt_verify import TrackingProblem
from lqt_verify import tolerances as tol
from lqt_verify.costs import stage_costs
from lqt_verify.errors import ShapeError

from strategies import tracking_problems


def _close(actual, desired, rtol=tol.FORMULA_RTOL, scale=None):
    assert_allclose(actual, desired, rtol=rtol, atol=rtol * (tol.scale(desired) if scale is None else scale))


@given(tracking_problems(), st.integers(0, 2**31 - 1))
def test_derived_objects(p, seed):
    """C̄ of (4) is the orthogonal projector onto Ker C_r; x̃ maps to r; (3) equals (5) samplewise."""
    rng = np.random.default_rng(seed)
    n = p.n
    _close(p.Cbar @ p.Cbar, p.Cbar, scale=1.0)
    _close(p.Cbar, p.Cbar.T, scale=1.0)
    _close(p.Cr @ p.Cbar, np.zeros((p.r, n)), scale=tol.scale(p.Cr))
    assert_allclose(np.trace(p.Cbar), n - p.r, rtol=0, atol=tol.FORMULA_RTOL * n)  # projector of rank n − r
    _close(p.Cr_pinv, np.linalg.pinv(p.Cr))  # C_rᵀ(C_r C_rᵀ)⁻¹ is the pseudo-inverse for full row rank
    ref = rng.standard_normal((6, p.r))
    xt = p.reference_state(ref)
    _close(xt @ p.Cr.T, ref)
    _close(p.Cbar @ xt.T, np.zeros((n, 6)), scale=tol.scale(xt))
    # (5): (x − x̃)ᵀ Q (x − x̃) = ȳᵀ Q1 ȳ + eᵀ Q2 e
    x = rng.standard_normal((6, n))
    d = x - xt
    lhs = 0.5 * np.einsum("ki,ij,kj->k", d, p.Q, d)
    _close(stage_costs(p, x, np.zeros((0, p.m)), ref), lhs, scale=tol.scale(lhs))
    assert_allclose(p.Q, p.Cbar.T @ p.Q1 @ p.Cbar + p.Cr.T @ p.Q2 @ p.Cr, rtol=tol.FORMULA_RTOL,
                    atol=tol.FORMULA_RTOL * tol.scale(p.Q))


def test_vector_weights_are_diagonals_and_arrays_are_read_only():
    p = TrackingProblem(A=[[1, 0.1], [0, 1]], B=[[0.005], [0.1]], Cr=[[1, 0]], Q1=[0, 2], Q2=[10], R=0.1)
    assert np.array_equal(p.Q1, np.diag([0.0, 2.0])) and np.array_equal(p.R, [[0.1]])
    with pytest.raises(ValueError):
        p.A[0, 0] = 5.0
    with pytest.raises(AttributeError):
        p.A = np.eye(2)
    assert (p.n, p.m, p.r, p.p, p.case) == (2, 1, 1, 0, "square")
    assert p.state_labels == ("x1", "x2") and p.output_labels == ("y1",)
    q = p.replace(R=[1.0], name="other")
    assert q.R[0, 0] == 1.0 and q.name == "other" and p.R[0, 0] == 0.1


def _plant():
    A = np.array([[0.0, 1.0, 0.0], [0.0, -0.5, 2.0], [0.0, 0.0, -3.0]])
    B = np.array([[0.0], [0.0], [3.0]])
    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return A, B, C


def test_from_statespace_discrete_roundtrip_and_tracked_rows():
    A, B, C = _plant()
    Ad, Bd, *_ = cont2discrete((A, B, C, np.zeros((2, 1))), 0.1, method="zoh")
    sys = control.ss(Ad, Bd, C, np.zeros((2, 1)), 0.1)
    p = TrackingProblem.from_statespace(sys, Q1=np.ones(3), Q2=[1.0], R=[1.0], tracked=[0])
    assert np.array_equal(p.A, Ad) and np.array_equal(p.B, Bd) and np.array_equal(p.C, C)
    assert np.array_equal(p.Cr, C[[0]]) and p.dt == 0.1
    back = p.to_statespace()
    assert back.dt == 0.1
    assert np.array_equal(back.A, Ad) and np.array_equal(back.B, Bd) and np.array_equal(back.C, C[[0]])
    assert np.array_equal(back.D, np.zeros((1, 1)))
    p2 = TrackingProblem.from_statespace(sys, Q1=np.ones(3), Q2=[1.0], R=[1.0], Cr=[[0.0, 1.0, 0.0]])
    assert np.array_equal(p2.Cr, [[0.0, 1.0, 0.0]])
    with pytest.raises(ShapeError, match="already discrete"):
        TrackingProblem.from_statespace(sys, Q1=np.ones(3), Q2=[1.0], R=[1.0], tracked=[0], dt=0.2)


def test_from_statespace_continuous_matches_scipy_zoh():
    A, B, C = _plant()
    sys = control.ss(A, B, C, np.zeros((2, 1)))
    p = TrackingProblem.from_statespace(sys, Q1=np.ones(3), Q2=[1.0, 1.0], R=[1.0], dt=0.05)
    Ad, Bd, *_ = cont2discrete((A, B, C, np.zeros((2, 1))), 0.05, method="zoh")
    _close(p.A, Ad)
    _close(p.B, Bd)
    assert p.case == "over" and p.dt == 0.05
    q = TrackingProblem.from_continuous(A, B, C, dt=0.05, Q1=np.ones(3), Q2=[1.0, 1.0], R=[1.0])
    _close(q.A, Ad)
    _close(q.B, Bd)
    with pytest.raises(ShapeError, match="continuous.*expected a sample time"):
        TrackingProblem.from_statespace(sys, Q1=np.ones(3), Q2=[1.0, 1.0], R=[1.0])
    with pytest.raises(ShapeError, match="dt: expected a positive"):
        TrackingProblem.from_statespace(sys, Q1=np.ones(3), Q2=[1.0, 1.0], R=[1.0], dt=-0.1)


def test_from_statespace_rejects_feedthrough_and_non_statespace():
    A, B, C = _plant()
    sys = control.ss(A, B, C, np.array([[0.0], [0.5]]))
    with pytest.raises(ShapeError, match=r"sys\.D: expected a zero feedthrough"):
        TrackingProblem.from_statespace(sys, Q1=np.ones(3), Q2=[1.0, 1.0], R=[1.0], dt=0.1)
    with pytest.raises(ShapeError, match="expected a control.StateSpace"):
        TrackingProblem.from_statespace(control.tf([1], [1, 1]), Q1=np.ones(1), Q2=[1.0], R=[1.0], dt=0.1)

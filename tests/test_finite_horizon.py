"""finite_horizon (recursion (7)) against an independent dense least-squares solution of (3)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from lqt_verify import design, finite_horizon
from lqt_verify import tolerances as tol
from lqt_verify.errors import ShapeError

from strategies import CASES, tracking_problems


def _sqrt_psd(M):
    w, V = np.linalg.eigh(M)
    return (V * np.sqrt(np.clip(w, 0, None))) @ V.T


def dense_solution(p, ref, x0):
    """Minimize (3) directly: x = Φ x0 + Γ u stacked over k = 0 … N, cost in u solved by lstsq.

    (3) = ½‖W (H u − g)‖² with rows  Q1^½ C̄ x_k,  Q2^½ (C_r x_k − r_k)  (k = 0 … N)  and  R^½ u_k
    (k = 0 … N − 1). Nothing from lqt_verify except the matrices of the problem is used; C̄ is
    rebuilt from (4).
    """
    A, B, Cr = p.A, p.B, p.Cr
    n, m = p.n, p.m
    N = ref.shape[0] - 1
    Cbar = np.eye(n) - Cr.T @ np.linalg.solve(Cr @ Cr.T, Cr)  # (4)
    Phi = np.vstack([np.linalg.matrix_power(A, k) for k in range(N + 1)])  # (N+1)n × n
    Gam = np.zeros(((N + 1) * n, N * m))
    for k in range(1, N + 1):
        for j in range(k):
            Gam[k * n:(k + 1) * n, j * m:(j + 1) * m] = np.linalg.matrix_power(A, k - 1 - j) @ B
    q1h, q2h, rh = _sqrt_psd(p.Q1), _sqrt_psd(p.Q2), _sqrt_psd(p.R)
    Wy = np.kron(np.eye(N + 1), q1h @ Cbar)
    We = np.kron(np.eye(N + 1), q2h @ Cr)
    H = np.vstack([Wy @ Gam, We @ Gam, np.kron(np.eye(N), rh)])
    g = np.concatenate([-Wy @ Phi @ x0,
                        np.kron(np.eye(N + 1), q2h) @ ref.ravel() - We @ Phi @ x0,
                        np.zeros(N * m)])
    u = np.linalg.lstsq(H, g, rcond=None)[0]
    x = (Phi @ x0 + Gam @ u).reshape(N + 1, n)
    cost = 0.5 * float(np.sum((H @ u - g) ** 2))
    return x, u.reshape(N, m), cost, np.linalg.cond(H)


@pytest.mark.parametrize("case", CASES)
def test_recursion_7_equals_dense_least_squares(case):
    @given(tracking_problems(case, max_n=4), st.integers(2, 8), st.integers(0, 2**31 - 1))
    def run(p, N, seed):
        rng = np.random.default_rng(seed)
        ref = rng.standard_normal((N + 1, p.r))
        x0 = rng.standard_normal(p.n)
        sol = finite_horizon(p, ref, x0)
        x, u, cost, cond = dense_solution(p, ref, x0)
        # a 1e-9 comparison is meaningful only if the dense problem's own rounding (~eps·cond) is far below it
        assume(cond * tol.EPS < 1e-2 * tol.DENSE_RTOL)
        rtol = tol.DENSE_RTOL
        assert_allclose(sol.u, u, rtol=rtol, atol=rtol * tol.scale(u))
        assert_allclose(sol.x, x, rtol=rtol, atol=rtol * tol.scale(x))
        assert_allclose(sol.cost, cost, rtol=rtol)  # both costs are > 0 (Q2, R ≻ 0)
        # the recursion's terminal conditions of (7)
        assert_allclose(sol.P[-1], p.Q, rtol=0, atol=0)
        xt_N = p.Cr.T @ np.linalg.solve(p.Cr @ p.Cr.T, ref[-1])
        assert_allclose(sol.SR[-1], p.Q @ xt_N, rtol=tol.FORMULA_RTOL, atol=tol.FORMULA_RTOL * tol.scale(p.Q @ xt_N))

    run()


def test_cost_is_minimal_against_perturbations():
    """The recursion's u is a minimizer: the cost (3) of u + δ exceeds it by ½ δᵀHᵀHδ > 0."""
    from lqt_verify.catalogue import double_integrator
    from lqt_verify.costs import tracking_cost

    p = double_integrator().problem
    rng = np.random.default_rng(1)
    N = 12
    ref = rng.standard_normal((N + 1, 1))
    x0 = np.array([0.3, -0.1])
    sol = finite_horizon(p, ref, x0)
    for _ in range(5):
        du = 1e-3 * rng.standard_normal(sol.u.shape)
        x = np.empty_like(sol.x)
        x[0] = x0
        for k in range(N):
            x[k + 1] = p.A @ x[k] + p.B @ (sol.u[k] + du[k])
        assert tracking_cost(p, x, sol.u + du, ref) > sol.cost


def test_long_horizon_gains_converge_to_infinite_horizon_Kx():
    """K_{x_0} of (7) tends to Kx of (9) as N grows (the k → ∞ limit the paper takes)."""
    from lqt_verify.catalogue import double_integrator

    p = double_integrator().problem
    t = design(p)
    sol = finite_horizon(p, np.zeros((401, 1)), np.zeros(2))
    assert_allclose(sol.P[0], t.P, rtol=tol.FORMULA_RTOL, atol=tol.FORMULA_RTOL * tol.scale(t.P))
    assert_allclose(sol.Kx[0], t.Kx, rtol=tol.FORMULA_RTOL, atol=tol.FORMULA_RTOL * tol.scale(t.Kx))


def test_bad_inputs():
    from lqt_verify.catalogue import double_integrator

    p = double_integrator().problem
    with pytest.raises(ShapeError, match="at least 2 rows"):
        finite_horizon(p, np.zeros((1, 1)), np.zeros(2))
    with pytest.raises(ShapeError, match=r"x0: expected shape \(2,\)"):
        finite_horizon(p, np.zeros((5, 1)), np.zeros(3))
    with pytest.raises(ShapeError, match=r"reference: expected shape \(K \+ 1, 1\)"):
        finite_horizon(p, np.zeros((5, 2)), np.zeros(2))

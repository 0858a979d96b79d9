"""Finite-horizon LQ output tracking, Section III: the exact optimum of (3)/(5) by the recursion (7)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _validate as v
from .costs import tracking_cost
from .problem import TrackingProblem
from .references import as_reference

__all__ = ["FiniteHorizonSolution", "finite_horizon"]


@dataclass(frozen=True, eq=False)
class FiniteHorizonSolution:
    """Result of :func:`finite_horizon`: the optimal trajectory and the recursion's matrices."""

    x: np.ndarray
    """states x_0 … x_N, shape (N + 1, n)"""
    u: np.ndarray
    """optimal inputs u_0 … u_{N−1}, shape (N, m)"""
    P: np.ndarray
    """P_0 … P_N, shape (N + 1, n, n)"""
    SR: np.ndarray
    """SR_0 … SR_N, shape (N + 1, n)"""
    Kx: np.ndarray
    """time-varying gains K_{x_k}, k = 0 … N−1, shape (N, m, n)"""
    v: np.ndarray
    """feedforward terms RB_k·SR_{k+1} of (7), shape (N, m): u_k = −K_{x_k} x_k + v_k"""
    reference: np.ndarray
    cost: float
    """the optimal value of (5) (= (3)), with the paper's factor ½"""


def finite_horizon(problem: TrackingProblem, reference, x0) -> FiniteHorizonSolution:
    """Exact minimizer of the finite-horizon cost (3)/(5) by the recursion (7).

    With :math:`\\tilde x_k = C_r^T (C_r C_r^T)^{-1} r_k` and the stable forms
    :math:`G_k = R + B^T P_{k+1} B`,

    .. math::

        P_N &= Q, \\qquad SR_N = Q \\tilde x_N \\\\
        K_{x_k} &= G_k^{-1} B^T P_{k+1} A
                  \\;(= R^{-1} B^T P_{k+1} [I + B R^{-1} B^T P_{k+1}]^{-1} A) \\\\
        P_k &= Q + A^T P_{k+1} (A - B K_{x_k}) \\\\
        SR_k &= Q \\tilde x_k + (A - B K_{x_k})^T SR_{k+1}
                \\;(= Q\\tilde x_k + A^T [I + P_{k+1} B R^{-1} B^T]^{-1} SR_{k+1}) \\\\
        u_k &= -K_{x_k} x_k + G_k^{-1} B^T SR_{k+1}
               \\;(RB = R^{-1} B^T [I + P_{k+1} B R^{-1} B^T]^{-1} = G_k^{-1} B^T)

    Parameters
    ----------
    reference : (N + 1, r) array_like
        Rows :math:`r_0 … r_N` (the horizon N is ``len(reference) − 1``, N >= 1).
    x0 : (n,) array_like
        Initial state :math:`x_0 = a`.

    Raises
    ------
    ShapeError
        Wrong reference or x0 shape, or N < 1.
    """
    ref = as_reference(reference, problem.r)
    N = ref.shape[0] - 1
    if N < 1:
        from .errors import ShapeError

        raise ShapeError(f"reference: expected at least 2 rows (r_0 … r_N with N >= 1), found {ref.shape[0]}")
    x0 = v.as_array("x0", x0, ndim=1)
    if x0.shape != (problem.n,):
        from .errors import ShapeError

        raise ShapeError(f"x0: expected shape ({problem.n},), found {x0.shape}")
    A, B, Q, R = problem.A, problem.B, problem.Q, problem.R
    n, m = problem.n, problem.m
    xt = problem.reference_state(ref)
    P = np.empty((N + 1, n, n))
    SR = np.empty((N + 1, n))
    K = np.empty((N, m, n))
    vff = np.empty((N, m))
    Qxt = xt @ Q.T  # rows Q x̃_k
    BT = B.T
    P[N] = Q
    SR[N] = Qxt[N]
    for k in range(N - 1, -1, -1):
        Pk1 = P[k + 1]
        BtP = BT @ Pk1
        G = R + BtP @ B
        # one solve with G = R + BᵀP_{k+1}B (m × m, positive definite) for K_{x_k} and G⁻¹BᵀSR_{k+1}
        sol = np.linalg.solve(G, np.column_stack([BtP @ A, BT @ SR[k + 1]]))
        K[k] = sol[:, :n]
        vff[k] = sol[:, n]
        phi = A - B @ K[k]
        Pk = Q + A.T @ Pk1 @ phi
        P[k] = 0.5 * (Pk + Pk.T)
        SR[k] = Qxt[k] + phi.T @ SR[k + 1]
    x = np.empty((N + 1, n))
    u = np.empty((N, m))
    x[0] = x0
    for k in range(N):
        u[k] = -K[k] @ x[k] + vff[k]
        x[k + 1] = A @ x[k] + B @ u[k]
    return FiniteHorizonSolution(x=x, u=u, P=P, SR=SR, Kx=K, v=vff, reference=ref,
                                 cost=tracking_cost(problem, x, u, ref))

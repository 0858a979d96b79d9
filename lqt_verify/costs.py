"""Cost functionals of the paper, evaluated on trajectories: (3)/(5), the centralized cost (8), Table I norms."""

from __future__ import annotations

import numpy as np

from .problem import TrackingProblem

__all__ = ["tracking_cost", "stage_costs", "centralized_cost", "centralized_stage_costs", "two_norm_trapezoid"]


def stage_costs(problem: TrackingProblem, x, u, reference) -> np.ndarray:
    """Per-step terms of (3): ½(ȳ_kᵀQ1ȳ_k + e_kᵀQ2e_k + u_kᵀRu_k), k = 0 … N (u_N := 0, the terminal term).

    ``x`` has N + 1 rows, ``u`` N rows, ``reference`` N + 1 rows.
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    ref = np.asarray(reference, dtype=float)
    ybar = x @ problem.Cbar.T
    e = x @ problem.Cr.T - ref
    s = np.einsum("ki,ij,kj->k", ybar, problem.Q1, ybar) + np.einsum("ki,ij,kj->k", e, problem.Q2, e)
    s[: u.shape[0]] += np.einsum("ki,ij,kj->k", u, problem.R, u)
    return 0.5 * s


def tracking_cost(problem: TrackingProblem, x, u, reference) -> float:
    """The finite-horizon cost (3) (equal to (5)) of a trajectory, with the paper's factor ½.

    .. math::

        J = \\tfrac12 \\sum_{k=0}^{N-1} (\\bar y_k^T Q_1 \\bar y_k + e_k^T Q_2 e_k + u_k^T R u_k)
            + \\tfrac12 (\\bar y_N^T Q_1 \\bar y_N + e_N^T Q_2 e_N)
    """
    return float(np.sum(stage_costs(problem, x, u, reference)))


def centralized_stage_costs(problem: TrackingProblem, x, u, r_inf, x_inf, u_inf) -> np.ndarray:
    """Summands of the centralized cost (8) for k = 0 … N−1 (``x`` may have N or N + 1 rows).

    .. math::

        \\ell_k = \\tfrac12 (\\bar y_k^T Q_1 \\bar y_k + e_k^T Q_2 e_k + u_k^T R u_k
                 - \\bar y_\\infty^T Q_1 \\bar y_\\infty - u_\\infty^T R u_\\infty)
    """
    u = np.asarray(u, dtype=float)
    N = u.shape[0]
    x = np.asarray(x, dtype=float)[:N]
    ref = np.tile(np.asarray(r_inf, dtype=float).reshape(1, -1), (N, 1))
    ybar_inf = problem.Cbar @ np.asarray(x_inf, dtype=float)
    u_inf = np.asarray(u_inf, dtype=float)
    offset = 0.5 * (ybar_inf @ problem.Q1 @ ybar_inf + u_inf @ problem.R @ u_inf)
    full = stage_costs(problem, np.vstack([x, x[-1:]]), u, np.vstack([ref, ref[-1:]]))[:N]
    return full - offset


def centralized_cost(problem: TrackingProblem, x, u, r_inf, x_inf, u_inf) -> float:
    """The centralized cost (8) truncated at N = len(u): :math:`\\sum_{k<N} \\ell_k`."""
    return float(np.sum(centralized_stage_costs(problem, x, u, r_inf, x_inf, u_inf)))


def two_norm_trapezoid(signal, dt: float) -> np.ndarray:
    """Approximate L2 norm :math:`(\\int s(t)^2 dt)^{1/2}` per column by the trapezoid rule (Table I)."""
    s = np.asarray(signal, dtype=float)
    if s.ndim == 1:
        s = s[:, None]
    return np.sqrt(np.trapezoid(s ** 2, dx=dt, axis=0))

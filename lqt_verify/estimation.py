"""State estimation, eq. (24): the current-form estimator used in Theorem 3.

.. math::

    \\bar x_k = A \\hat x_{k-1} + B u_{k-1}, \\qquad
    \\hat x_k = \\bar x_k + L_o (y_k - C \\bar x_k), \\qquad
    x^e_{k+1} = (I - L_o C) A x^e_k

The gain :math:`L_o` is given, placed by poles of :math:`(I - L_o C) A`, or the steady-state
Kalman (filter-form) gain for process noise :math:`w_k \\sim N(0, W)` entering
:math:`x_{k+1} = A x_k + B u_k + w_k` and measurement noise :math:`v_k \\sim N(0, V)` in
:math:`y_k = C x_k + v_k`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from . import _validate as v
from . import tolerances as tol
from .errors import DAREError, NotStabilizingError, ShapeError
from .problem import TrackingProblem

__all__ = ["Estimator", "estimator_from_gain", "estimator_from_poles", "kalman_estimator"]


@dataclass(frozen=True, eq=False)
class Estimator:
    """A current-form state estimator (24) for a problem with measured outputs ``C``."""

    C: np.ndarray
    L: np.ndarray
    """:math:`L_o`, shape (n, p)"""
    W: np.ndarray | None = None
    """process-noise covariance (n, n) used in simulation (None = no process noise)"""
    V: np.ndarray | None = None
    """measurement-noise covariance (p, p) used in simulation (None = no measurement noise)"""
    kind: str = "given"

    def error_matrix(self, A) -> np.ndarray:
        """:math:`(I - L_o C) A`, the estimation-error dynamics of (24)."""
        n = A.shape[0]
        return (np.eye(n) - self.L @ self.C) @ A

    def spectral_radius(self, A) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(self.error_matrix(A)))))


def _measured(problem: TrackingProblem) -> np.ndarray:
    if problem.C is None:
        raise ShapeError("C: expected a measured-output matrix for state estimation (24), found None")
    return problem.C


def _check_stable(problem, est) -> Estimator:
    rho = est.spectral_radius(problem.A)
    if rho >= 1 - tol.STABILITY_MARGIN:
        raise NotStabilizingError(f"estimator: (I − L_o C)A has spectral radius {rho:.6g} >= 1")
    return est


def _cov(name, value, size):
    if value is None:
        return None
    return v.as_weight(name, value, size, definite=False)


def estimator_from_gain(problem: TrackingProblem, L, *, W=None, V=None) -> Estimator:
    """Estimator (24) with a user-given gain :math:`L_o` (n × p); it must make (I − L_o C)A stable."""
    C = _measured(problem)
    L = v.as_matrix("L", L, rows=problem.n, cols=C.shape[0])
    return _check_stable(problem, Estimator(C=C, L=L, W=_cov("W", W, problem.n), V=_cov("V", V, C.shape[0]),
                                            kind="given"))


def estimator_from_poles(problem: TrackingProblem, poles, *, W=None, V=None) -> Estimator:
    """Estimator (24) whose error dynamics (I − L_o C)A has the given eigenvalues.

    Since :math:`(I - L_o C) A = A - L_o (C A)`, this is pole placement for the pair
    :math:`(A^T, (CA)^T)` by :func:`scipy.signal.place_poles`.
    """
    from scipy.signal import place_poles

    C = _measured(problem)
    A = problem.A
    poles = np.asarray(poles, dtype=complex)
    if poles.shape != (problem.n,):
        raise ShapeError(f"poles: expected {problem.n} estimator poles, found shape {poles.shape}")
    try:
        res = place_poles(A.T, (C @ A).T, poles)
    except ValueError as exc:
        raise ShapeError(f"poles: cannot place {poles} for (A, C A): {exc}") from None
    L = res.gain_matrix.T
    return _check_stable(problem, Estimator(C=C, L=L, W=_cov("W", W, problem.n), V=_cov("V", V, C.shape[0]),
                                            kind="poles"))


def kalman_estimator(problem: TrackingProblem, W, V) -> Estimator:
    """Steady-state Kalman filter (measurement-update form) as the estimator (24).

    The prior covariance Σ solves the filter DARE
    :math:`\\Sigma = A \\Sigma A^T - A \\Sigma C^T (C \\Sigma C^T + V)^{-1} C \\Sigma A^T + W` and
    :math:`L_o = \\Sigma C^T (C \\Sigma C^T + V)^{-1}`.

    Raises
    ------
    NotDefiniteError
        W not PSD or V not positive definite.
    DAREError
        The filter DARE could not be solved.
    """
    C = _measured(problem)
    W = v.as_weight("W", W, problem.n, definite=False)
    V = v.as_weight("V", V, C.shape[0], definite=True)
    try:
        S = sla.solve_discrete_are(problem.A.T, C.T, W, V)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DAREError(f"Kalman filter DARE failed: {exc}") from None
    L = np.linalg.solve(C @ S @ C.T + V, C @ S).T
    return _check_stable(problem, Estimator(C=C, L=L, W=W, V=V, kind="kalman"))

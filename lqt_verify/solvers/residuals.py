"""The one primal-residual definition used by every solver path (cvxpy QPs and CasADi OCPs)."""

from __future__ import annotations

import numpy as np

from ..problem import TrackingProblem

__all__ = ["primal_residual"]


def primal_residual(problem: TrackingProblem, x, u, x0, *, xN=None) -> float:
    """Relative residual of the dynamics (1), x_{k+1} = A x_k + B u_k, of x_0 = a and (optionally) x_N = x_N^*.

    .. math::

        \\frac{\\max(\\max_k \\|x_{k+1} - A x_k - B u_k\\|_\\infty,\\; \\|x_0 - a\\|_\\infty,\\;
                     \\|x_N - x_N^*\\|_\\infty)}
             {\\|A\\|_\\infty \\max_k\\|x_k\\|_\\infty + \\|B\\|_\\infty \\max_k\\|u_k\\|_\\infty
              + \\|a\\|_\\infty + \\|x_N^*\\|_\\infty}

    The denominator bounds the size of the terms whose difference the numerator measures, so the
    residual is scale invariant and at round-off (≈ eps) for an exact solution.

    Examples
    --------
    >>> import numpy as np
    >>> from lqt_verify import TrackingProblem
    >>> p = TrackingProblem(A=[[1, 0.1], [0, 1]], B=[[0.005], [0.1]], Cr=[[1, 0]], Q1=[0, 1], Q2=[1], R=[1])
    >>> u = np.ones((3, 1)); x = np.zeros((4, 2))
    >>> for k in range(3): x[k + 1] = p.A @ x[k] + p.B @ u[k]
    >>> primal_residual(p, x, u, np.zeros(2)) < 1e-15
    True
    """
    x = np.asarray(x, float)
    u = np.asarray(u, float)
    a = np.asarray(x0, float)
    A, B = problem.A, problem.B
    res = x[1:] - x[:-1] @ A.T - u @ B.T
    num = max(float(np.max(np.abs(res))) if res.size else 0.0, float(np.max(np.abs(x[0] - a))))
    den = (np.linalg.norm(A, np.inf) * float(np.max(np.abs(x))) + np.linalg.norm(B, np.inf) * float(np.max(np.abs(u)))
           + float(np.max(np.abs(a))))
    if xN is not None:
        xN = np.asarray(xN, float)
        num = max(num, float(np.max(np.abs(x[-1] - xN))))
        den += float(np.max(np.abs(xN)))
    return num / max(float(den), np.finfo(float).tiny)

"""Closed-loop simulation of the tracking laws (15) and (17), optionally with the estimator (24)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _validate as v
from .design import Tracker
from .errors import InputError, ShapeError
from .estimation import Estimator
from .problem import TrackingProblem
from .references import as_reference

__all__ = ["Trajectory", "simulate", "propagate", "LAWS"]

LAWS = ("preview", "extrapolation")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated closed-loop trajectory over K steps.

    ``x``, ``y_r``, ``e``, ``reference`` have K + 1 rows (k = 0 … K); ``u`` has K rows.
    """

    x: np.ndarray
    u: np.ndarray
    y_r: np.ndarray
    """tracked output C_r x_k"""
    e: np.ndarray
    """tracking error e_k = C_r x_k − r_k"""
    reference: np.ndarray
    law: str
    dt: float | None
    held_samples: int
    """how many reference samples beyond r_K the law needed (filled by holding r_K)"""
    xhat: np.ndarray | None = None
    """estimates x̂_k (with an estimator), K + 1 rows"""
    y: np.ndarray | None = None
    """measured outputs y_k = C x_k + v_k (with an estimator), K + 1 rows"""

    @property
    def t(self) -> np.ndarray:
        k = np.arange(self.x.shape[0], dtype=float)
        return k * (self.dt if self.dt else 1.0)

    @property
    def estimation_error(self) -> np.ndarray | None:
        """x^e_k = x̂_k − x_k of (24)."""
        return None if self.xhat is None else self.xhat - self.x


def propagate(phi, drive, x0) -> np.ndarray:
    """States of :math:`x_{k+1} = \\varphi x_k + d_k`, k = 0 … K−1, for the rows :math:`d_k` of ``drive``.

    Computed in the complex Schur basis :math:`\\varphi = Z T Z^H` (unitary, so backward stable): with
    :math:`z = Z^H x` the last component is a scalar first-order recursion, and each earlier one is a scalar
    recursion driven by the components already computed,
    :math:`z_i(k+1) = T_{ii} z_i(k) + (Z^H d_k)_i + \\sum_{j>i} T_{ij} z_j(k)`,
    which :func:`scipy.signal.lfilter` evaluates in compiled code. Cost O(n² K) without a Python loop over k;
    the result equals the step-by-step recursion to round-off. Returns an array of shape (K + 1, n).
    """
    from scipy.linalg import schur
    from scipy.signal import lfilter

    phi = np.asarray(phi, dtype=float)
    drive = np.asarray(drive, dtype=float)
    K, n = drive.shape
    out = np.empty((K + 1, n))
    out[0] = x0
    if K == 0:
        return out
    T, Z = schur(phi, output="complex")
    h = drive @ Z.conj()  # rows (Z^H d_k)^T
    z0 = Z.conj().T @ np.asarray(x0, dtype=float)
    z = np.empty((K + 1, n), dtype=complex, order="F")  # z[k] = Z^H x_k; columns contiguous for the filters
    z[0] = z0
    for i in range(n - 1, -1, -1):
        d = h[:, i] + z[:K, i + 1:] @ T[i, i + 1:]
        lam = T[i, i]
        z[1:, i] = lfilter([1.0], [1.0, -lam], d, zi=np.array([lam * z0[i]]))[0]
    out[1:] = (z[1:] @ Z.T).real
    return out


def simulate(problem: TrackingProblem, tracker: Tracker, reference, x0, *, law: str = "preview",
             estimator: Estimator | None = None, xhat0=None, noise: bool = True, seed: int | None = 0) -> Trajectory:
    """Simulate :math:`x_{k+1} = A x_k + B u_k` under law (15) or (17) for K = len(reference) − 1 steps.

    Laws
    ----
    ``"preview"`` (15): :math:`u_k = -K_x x_k + K_Q r_{k+1} - K_S r_{k+2}` (one-step preview).
    ``"extrapolation"`` (17): :math:`u_k = -K_x x_k + K_S r_k + (K_Q - 2K_S) r_{k+1}`.

    End of a finite reference
    -------------------------
    The reference has rows :math:`r_0 … r_K`. The last input :math:`u_{K-1}` of the preview law needs
    :math:`r_{K+1}`, which is not given: **the reference is held at its last sample**
    (:math:`r_{K+1} := r_K`), and ``Trajectory.held_samples`` records that (1 for ``preview``, 0 for
    ``extrapolation``, which only ever uses :math:`r_k, r_{k+1}`).

    Estimation
    ----------
    With ``estimator`` the law uses :math:`\\hat x_k` of (24) instead of :math:`x_k`.
    The prior estimate is ``xhat0`` (default zero), so :math:`\\hat x_0 = \\bar x_0 + L_o(y_0 - C\\bar x_0)`.
    When ``noise`` is true and the estimator carries covariances W/V, seeded Gaussian process noise
    :math:`w_k \\sim N(0, W)` and measurement noise :math:`v_k \\sim N(0, V)` are added.
    """
    if law not in LAWS:
        raise InputError(f"law: expected one of {LAWS} ((15) or (17)), found {law!r}")
    if tracker.problem is not problem:
        # allow equal-but-distinct objects; check dimensions at least
        if (tracker.problem.n, tracker.problem.m, tracker.problem.r) != (problem.n, problem.m, problem.r):
            raise ShapeError("tracker: was designed for a problem of different dimensions")
    ref = as_reference(reference, problem.r)
    K = ref.shape[0] - 1
    x0 = v.as_array("x0", x0, ndim=1)
    if x0.shape != (problem.n,):
        raise ShapeError(f"x0: expected shape ({problem.n},), found {x0.shape}")
    held = 1 if (law == "preview" and K >= 1) else 0
    ext = np.vstack([ref, ref[-1:]])  # r_{K+1} := r_K
    A, B = problem.A, problem.B
    n, m = problem.n, problem.m
    x = np.empty((K + 1, n))
    u = np.empty((K, m))
    x[0] = x0
    Kx, KQ, KS = tracker.Kx, tracker.KQ, tracker.KS
    # feedforward part of the law, precomputed for all k (vectorized)
    if law == "preview":
        ff = ext[1:K + 1] @ KQ.T - ext[2:K + 2] @ KS.T
    else:
        ff = ref[:K] @ KS.T + ref[1:K + 1] @ (KQ - 2 * KS).T
    xhat = y = None
    if estimator is None:
        x[:] = propagate(tracker.phi, ff @ B.T, x0)
        u[:] = -x[:K] @ Kx.T + ff
    else:
        C, L = estimator.C, estimator.L
        p = C.shape[0]
        rng = np.random.default_rng(seed)
        use_w = noise and estimator.W is not None
        use_v = noise and estimator.V is not None
        w = rng.multivariate_normal(np.zeros(n), estimator.W, size=K) if use_w else np.zeros((K, n))
        vn = rng.multivariate_normal(np.zeros(p), estimator.V, size=K + 1) if use_v else np.zeros((K + 1, p))
        xhat = np.empty((K + 1, n))
        y = np.empty((K + 1, p))
        xbar = np.zeros(n) if xhat0 is None else v.as_array("xhat0", xhat0, ndim=1)
        if xbar.shape != (n,):
            raise ShapeError(f"xhat0: expected shape ({n},), found {xbar.shape}")
        for k in range(K + 1):
            y[k] = C @ x[k] + vn[k]
            xhat[k] = xbar + L @ (y[k] - C @ xbar)
            if k == K:
                break
            u[k] = -Kx @ xhat[k] + ff[k]
            x[k + 1] = A @ x[k] + B @ u[k] + w[k]
            xbar = A @ xhat[k] + B @ u[k]
    y_r = x @ problem.Cr.T
    return Trajectory(x=x, u=u, y_r=y_r, e=y_r - ref, reference=ref, law=law, dt=problem.dt,
                      held_samples=held, xhat=xhat, y=y)

"""Closed-loop simulation of the tracking laws (15) and (17), optionally with the estimator (24)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _validate as v
from . import tolerances as tol
from .design import Tracker
from .errors import InputError, NumericalError, ProblemMismatchError, ShapeError, SimulationDivergedError
from .estimation import Estimator, check_stable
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
    plant_mismatch: bool = False
    """True when the state was propagated with a ``plant=`` other than the design problem"""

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

    phi = v.as_matrix("phi", phi)
    n = phi.shape[0]
    if phi.shape != (n, n):
        raise ShapeError(f"phi: expected a square matrix, found shape {phi.shape}")
    if np.ndim(drive) == 2 and np.shape(drive)[0] == 0:  # K = 0 steps: nothing to propagate
        drive = np.zeros((0, n)) if np.shape(drive)[1] == n else np.asarray(drive)
    else:
        drive = v.as_array("drive", drive, ndim=2)
    if drive.shape[1] != n:
        raise ShapeError(f"drive: expected shape (K, {n}), found {drive.shape}")
    x0 = v.as_vector("x0", x0, n)
    K = drive.shape[0]
    out = np.empty((K + 1, n))
    out[0] = x0
    if K == 0:
        return out
    try:
        T, Z = schur(phi, output="complex")
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise NumericalError(f"phi: the complex Schur form of the closed-loop matrix failed (condition "
                             f"{np.linalg.cond(phi):.3g}): {exc}") from None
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


def _check_problem(problem, tracker) -> None:
    """``problem`` must be ``tracker.problem`` (the same object, or one with equal matrices)."""
    if not isinstance(tracker, Tracker):
        raise InputError(f"tracker: expected a Tracker from design(problem), found {type(tracker).__name__}")
    if not isinstance(problem, TrackingProblem):
        raise InputError(f"problem: expected a TrackingProblem, found {type(problem).__name__}")
    tp = tracker.problem
    if tp is problem:
        return
    hint = ("simulate() propagates the problem the tracker was designed for; for a model-mismatch study pass "
            "the tracker's own problem and the true plant as plant=")
    if (tp.n, tp.m, tp.r) != (problem.n, problem.m, problem.r):
        raise ProblemMismatchError(f"problem: expected tracker.problem's dimensions (n, m, r) = {(tp.n, tp.m, tp.r)}, "
                                   f"found {(problem.n, problem.m, problem.r)}; {hint}")
    for name in ("A", "B", "Cr", "C", "Q1", "Q2", "R"):
        a, b = getattr(tp, name), getattr(problem, name)
        if a is None and b is None:
            continue
        if a is None or b is None or a.shape != b.shape or not np.array_equal(a, b):
            if a is None or b is None or a.shape != b.shape:
                found = f"{name} {'missing' if b is None else 'given'} where tracker.problem has " \
                        f"{'none' if a is None else 'one of shape ' + str(a.shape)}"
            else:
                found = f"a different {name} (‖Δ{name}‖/‖{name}‖ = {tol.rel_diff(b, a):.3g})"
            raise ProblemMismatchError(f"problem: expected tracker.problem (the problem the tracker was designed "
                                       f"for) or an equal one, found {found}; {hint}")


def _check_plant(problem, plant) -> TrackingProblem:
    if plant is None:
        return problem
    if not isinstance(plant, TrackingProblem):
        raise InputError(f"plant: expected a TrackingProblem (the true A, B, Cr, C), found {type(plant).__name__}")
    if (plant.n, plant.m, plant.r) != (problem.n, problem.m, problem.r):
        raise ProblemMismatchError(f"plant: expected the dimensions (n, m, r) = {(problem.n, problem.m, problem.r)} "
                                   f"of the design problem, found {(plant.n, plant.m, plant.r)}")
    return plant


def _check_estimator(problem, plant, estimator) -> np.ndarray:
    """Validate the estimator against the problem; return the true measurement matrix."""
    if not isinstance(estimator, Estimator):
        raise InputError(f"estimator: expected an Estimator (lqt_verify.estimation), found {type(estimator).__name__}")
    if estimator.n != problem.n:
        raise ProblemMismatchError(f"estimator: expected an estimator of n = {problem.n} states, found "
                                   f"C of shape {estimator.C.shape} and L of shape {estimator.L.shape}")
    check_stable(estimator, problem.A)
    if plant is problem or plant.C is None:
        return estimator.C
    if plant.C.shape != estimator.C.shape:
        raise ProblemMismatchError(f"plant: expected a measured-output matrix C of shape {estimator.C.shape} "
                                   f"(the estimator's), found {plant.C.shape}")
    return plant.C


def _noise(rng, name: str, cov: np.ndarray, size: int) -> np.ndarray:
    """Seeded Gaussian samples N(0, cov); a failed factorization of the covariance is a NumericalError."""
    try:
        return rng.multivariate_normal(np.zeros(cov.shape[0]), cov, size=size)  # default SVD: same samples as before
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise NumericalError(f"{name}: the noise covariance could not be factorized (condition "
                             f"{np.linalg.cond(cov):.3g}): {exc}") from None


def _check_finite(K: int, **signals) -> None:
    """Raise :class:`SimulationDivergedError` naming the first signal and step that is NaN/inf."""
    for name, arr in signals.items():
        if arr is None or np.all(np.isfinite(arr)):
            continue
        bad = np.flatnonzero(~np.all(np.isfinite(arr.reshape(arr.shape[0], -1)), axis=1))
        k = int(bad[0])
        last = arr[:k][np.all(np.isfinite(arr[:k].reshape(k, -1)), axis=1)] if k else arr[:0]
        big = float(np.max(np.abs(last))) if last.size else float("nan")
        raise SimulationDivergedError(
            f"{name}: the simulation diverged: non-finite {name}_k from k = {k} of K = {K} (largest finite "
            f"|{name}| before: {big:.3g}); the closed loop is unstable or overflows")


def simulate(problem: TrackingProblem, tracker: Tracker, reference, x0, *, law: str = "preview",
             estimator: Estimator | None = None, xhat0=None, noise: bool = True, seed: int | None = 0,
             plant: TrackingProblem | None = None) -> Trajectory:
    """Simulate :math:`x_{k+1} = A x_k + B u_k` under law (15) or (17) for K = len(reference) − 1 steps.

    Laws
    ----
    ``"preview"`` (15): :math:`u_k = -K_x x_k + K_Q r_{k+1} - K_S r_{k+2}` (one-step preview).
    ``"extrapolation"`` (17): :math:`u_k = -K_x x_k + K_S r_k + (K_Q - 2K_S) r_{k+1}`.

    Problem, tracker and plant
    --------------------------
    ``problem`` must be ``tracker.problem``: the same object or one with equal A, B, C_r, C, Q1, Q2, R
    (a tracker knows the problem it was designed for, so a different one would propagate one plant and
    measure another). Any other problem is a :class:`~lqt_verify.errors.ProblemMismatchError`.
    A model-mismatch study says so explicitly with the keyword-only ``plant``: a
    :class:`~lqt_verify.problem.TrackingProblem` of the same n, m, r whose A, B propagate the state,
    whose C_r gives ``y_r`` and ``e``, and whose C (if given; else the estimator's) gives the
    measurements. The law's gains and the estimator's prediction :math:`\\bar x_k = A\\hat x_{k-1} + Bu_{k-1}`
    keep the design problem's matrices. ``plant=None`` (the default) is the design problem itself.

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

    Raises
    ------
    ShapeError, NotRealError, NotFiniteError
        reference, x0 or xhat0 of the wrong shape, complex, or NaN/inf.
    InputError
        An unknown ``law``, a ``seed`` that is not an integer, arguments of the wrong type.
    ProblemMismatchError
        ``problem`` is not ``tracker.problem``; ``plant`` or ``estimator`` of other dimensions.
    UnstableEstimatorError, NotStabilizingError
        :math:`\\rho((I - L_o C) A) \\ge 1` for the design problem's A (see
        :func:`~lqt_verify.estimation.check_stable`).
    SimulationDivergedError
        The simulated x, u or x̂ overflowed to NaN/inf (e.g. a ``plant`` the law does not stabilize):
        never an all-NaN trajectory returned silently.
    """
    if not isinstance(law, str) or law not in LAWS:
        raise InputError(f"law: expected one of {LAWS} ((15) or (17)), found {law!r}")
    _check_problem(problem, tracker)
    plant = _check_plant(problem, plant)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
        raise InputError(f"seed: expected an integer or None, found {type(seed).__name__} {seed!r}")
    ref = as_reference(reference, problem.r)
    K = ref.shape[0] - 1
    x0 = v.as_vector("x0", x0, problem.n)
    held = 1 if (law == "preview" and K >= 1) else 0
    A, B = problem.A, problem.B  # the model: the estimator's prediction
    Ap, Bp = plant.A, plant.B  # the plant: the state's propagation
    n, m = problem.n, problem.m
    x = np.empty((K + 1, n))
    u = np.empty((K, m))
    x[0] = x0
    Kx = tracker.Kx
    # feedforward part of the law for all k (vectorized; r_{K+1} := r_K held): the one definition, in design
    ff = tracker.feedforward(ref, law=law, held=True)
    xhat = y = None
    with np.errstate(over="ignore", invalid="ignore"):
        if estimator is None:
            phi = tracker.phi if plant is problem else Ap - Bp @ Kx
            x[:] = propagate(phi, ff @ Bp.T, x0)
            u[:] = -x[:K] @ Kx.T + ff
        else:
            Cm = _check_estimator(problem, plant, estimator)
            C, L = estimator.C, estimator.L
            p = C.shape[0]
            rng = np.random.default_rng(seed)
            use_w = noise and estimator.W is not None
            use_v = noise and estimator.V is not None
            w = _noise(rng, "W", estimator.W, K) if use_w else np.zeros((K, n))
            vn = _noise(rng, "V", estimator.V, K + 1) if use_v else np.zeros((K + 1, p))
            xhat = np.empty((K + 1, n))
            y = np.empty((K + 1, p))
            xbar = np.zeros(n) if xhat0 is None else v.as_array("xhat0", xhat0, ndim=1)
            if xbar.shape != (n,):
                raise ShapeError(f"xhat0: expected shape ({n},), found {xbar.shape}")
            for k in range(K + 1):
                y[k] = Cm @ x[k] + vn[k]
                xhat[k] = xbar + L @ (y[k] - C @ xbar)
                if k == K:
                    break
                u[k] = -Kx @ xhat[k] + ff[k]
                x[k + 1] = Ap @ x[k] + Bp @ u[k] + w[k]
                xbar = A @ xhat[k] + B @ u[k]
        y_r = x @ plant.Cr.T
        e = y_r - ref
    _check_finite(K, x=x, u=u, xhat=xhat, y=y, y_r=y_r, e=e)
    return Trajectory(x=x, u=u, y_r=y_r, e=e, reference=ref, law=law, dt=problem.dt,
                      held_samples=held, xhat=xhat, y=y, plant_mismatch=plant is not problem)

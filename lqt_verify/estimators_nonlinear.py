"""Nonlinear state estimators, the counterexample side of Theorem 3 ("for any type of state estimator").

The proof of Theorem 3 uses the linear current-form estimator (24),
:math:`\\hat x_k = \\bar x_k + L_o (y_k - C \\bar x_k)`, :math:`\\bar x_k = A \\hat x_{k-1} + B u_{k-1}`.
Here the correction step is a general map :math:`\\hat x_k = g(\\bar x_k, y_k)` and the closed loop with
law (15) or (17) is simulated noise-free. Two such maps are provided:

``clipped_innovation_update`` — :math:`\\hat x_k = \\bar x_k + L_o\\,\\mathrm{sat}_c(y_k - C \\bar x_k)`.
    Nonlinear, but *still separates*: with :math:`y_k = C x_k` and :math:`x_k = A x_{k-1} + B u_{k-1}`,
    the innovation is :math:`y_k - C\\bar x_k = -C A x^e_{k-1}`, so
    :math:`x^e_k = A x^e_{k-1} + L_o\\,\\mathrm{sat}_c(-C A x^e_{k-1})` is autonomous: neither the state nor
    the reference enters. What (24)–(25) really use is that the estimator is a copy of the model corrected
    by a function of the innovation alone.

``projected_update`` — :math:`\\hat x_k = \\Pi_X(\\bar x_k + L_o (y_k - C \\bar x_k))`, the estimate of (24)
    projected (clipped componentwise) onto a box X = [lower, upper] known to contain the state
    (estimate projection, a standard constrained state estimator: D. Simon, "Kalman filtering with state
    constraints: a survey of linear and nonlinear algorithms", IET Control Theory Appl. 4(8), 2010).
    Then :math:`x^e_k = \\Pi_X(x_k + (I - L_o C) A x^e_{k-1}) - x_k` depends on where the state is, and with
    it on the reference: separation fails.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import _validate as v
from .design import Tracker
from .errors import InputError, ShapeError
from .estimation import Estimator
from .problem import TrackingProblem
from .references import as_reference
from .simulation import LAWS

__all__ = ["EstimatorRun", "simulate_estimator_update", "linear_update", "clipped_innovation_update",
           "projected_update", "ProjectedRuns", "projected_runs_in_box"]

#: an estimator correction step: (x̄_k, y_k) -> (x̂_k, active) with ``active`` true where a nonlinearity engaged
Update = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, bool]]


@dataclass(frozen=True, eq=False)
class EstimatorRun:
    """A noise-free closed-loop run with an estimator correction step (K + 1 rows of x, x̂)."""

    x: np.ndarray
    xhat: np.ndarray
    u: np.ndarray
    active_steps: int
    """number of samples k at which the estimator's nonlinearity was active"""

    @property
    def estimation_error(self) -> np.ndarray:
        """x^e_k = x̂_k − x_k."""
        return self.xhat - self.x


def linear_update(estimator: Estimator) -> Update:
    """The correction step of (24): x̂ = x̄ + L_o (y − C x̄) (never 'active')."""
    C, L = estimator.C, estimator.L

    def update(xbar, y):
        return xbar + L @ (y - C @ xbar), False

    return update


def clipped_innovation_update(estimator: Estimator, level) -> Update:
    """x̂ = x̄ + L_o sat(y − C x̄), the innovation clipped componentwise to [−level, level].

    Raises
    ------
    InputError
        ``level`` is not positive and finite (one value, or one per measured output).
    """
    C, L = estimator.C, estimator.L
    lev = np.broadcast_to(np.asarray(level, dtype=float), (C.shape[0],)).copy()
    if not np.all(np.isfinite(lev)) or np.any(lev <= 0):
        raise InputError(f"level: expected positive finite clipping levels, found {lev}")

    def update(xbar, y):
        innov = y - C @ xbar
        sat = np.clip(innov, -lev, lev)
        return xbar + L @ sat, bool(np.any(sat != innov))

    return update


def projected_update(estimator: Estimator, lower, upper) -> Update:
    """x̂ = clip(x̄ + L_o (y − C x̄), lower, upper): the estimate (24) projected onto the box X.

    A bound may be infinite (−inf below, +inf above): that component is not constrained on that side.

    Raises
    ------
    ShapeError
        ``lower``/``upper`` are not of length n.
    InputError
        ``lower > upper`` in some component.
    """
    C, L = estimator.C, estimator.L
    n = L.shape[0]
    lo = np.asarray(lower, dtype=float).reshape(-1)
    hi = np.asarray(upper, dtype=float).reshape(-1)
    if lo.shape != (n,) or hi.shape != (n,):
        raise ShapeError(f"lower, upper: expected shape ({n},), found {lo.shape} and {hi.shape}")
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo == np.inf) or np.any(hi == -np.inf):
        raise InputError(f"lower, upper: expected numbers (lower may be −inf, upper +inf), found {lo} and {hi}")
    if np.any(lo > hi):
        raise InputError(f"lower, upper: expected lower <= upper, found lower − upper = {lo - hi}")

    def update(xbar, y):
        z = xbar + L @ (y - C @ xbar)
        c = np.clip(z, lo, hi)
        return c, bool(np.any(c != z))

    return update


def simulate_estimator_update(problem: TrackingProblem, tracker: Tracker, reference, x0, *, update: Update,
                              C, xhat0, law: str = "preview") -> EstimatorRun:
    """Noise-free closed loop of law (15)/(17) driven by the estimate of a general correction step.

    .. math::

        y_k = C x_k, \\quad \\hat x_k = g(\\bar x_k, y_k), \\quad u_k = -K_x \\hat x_k + (\\text{feedforward of (15)/(17)}),
        \\quad x_{k+1} = A x_k + B u_k, \\quad \\bar x_{k+1} = A \\hat x_k + B u_k

    with :math:`\\bar x_0` = ``xhat0``. The end of a finite reference is handled as in
    :func:`lqt_verify.simulate` (r_{K+1} := r_K for the preview law). With :func:`linear_update` this is the
    estimator (24) of :func:`lqt_verify.simulate`.

    Raises
    ------
    InputError, ShapeError
        Unknown law; x0, xhat0 or C of the wrong shape.
    """
    if law not in LAWS:
        raise InputError(f"law: expected one of {LAWS} ((15) or (17)), found {law!r}")
    ref = as_reference(reference, problem.r)
    K = ref.shape[0] - 1
    n = problem.n
    x0 = v.as_array("x0", x0, ndim=1)
    xbar = v.as_array("xhat0", xhat0, ndim=1).copy()
    C = v.as_array("C", C, ndim=2)
    if x0.shape != (n,) or xbar.shape != (n,) or C.shape[1] != n:
        raise ShapeError(f"x0, xhat0, C: expected ({n},), ({n},), (p, {n}); found {x0.shape}, {xbar.shape}, {C.shape}")
    ext = np.vstack([ref, ref[-1:]])
    if law == "preview":
        ff = ext[1:K + 1] @ tracker.KQ.T - ext[2:K + 2] @ tracker.KS.T
    else:
        ff = ref[:K] @ tracker.KS.T + ref[1:K + 1] @ (tracker.KQ - 2 * tracker.KS).T
    A, B = problem.A, problem.B
    x = np.empty((K + 1, n))
    xhat = np.empty((K + 1, n))
    u = np.empty((K, problem.m))
    x[0] = x0
    active = 0
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging nonlinear loop is reported, not warned about
        for k in range(K + 1):
            xhat[k], act = update(xbar, C @ x[k])
            active += int(act)
            if k == K:
                break
            u[k] = -tracker.Kx @ xhat[k] + ff[k]
            x[k + 1] = A @ x[k] + B @ u[k]
            xbar = A @ xhat[k] + B @ u[k]
    return EstimatorRun(x=x, xhat=xhat, u=u, active_steps=active)


@dataclass(frozen=True, eq=False)
class ProjectedRuns:
    """Closed-loop runs with :func:`projected_update` on a box X that contains every simulated state."""

    lower: np.ndarray
    upper: np.ndarray
    runs: tuple[EstimatorRun, ...]
    iterations: int
    violation: float
    """max over runs, k, i of the distance of x_k from X (0 when X contains every state)"""


def projected_runs_in_box(problem: TrackingProblem, tracker: Tracker, cases, *, estimator: Estimator,
                          bound: tuple[int, int] | None = None, law: str = "preview",
                          max_iter: int = 20) -> ProjectedRuns:
    """Run the projected estimator on ``cases`` = [(reference, x0, xhat0), …] with a box X known to hold the state.

    X is the smallest box containing the true states of every run *under the projected estimator itself*:
    start from the hull of the states under (24), re-run with the projection, enlarge X by the new states, and
    repeat until no state lies outside X (a fixed point; the box only grows, so the projection only relaxes).
    The constraint x_k ∈ X the estimator uses is then true in every run, which makes the projection a
    legitimate constrained estimator, not a wrong prior. ``violation`` reports how far the last iterate is
    from that (0 at the fixed point; inf when the projected loop diverged). ``max_iter = 1`` keeps the hull of
    the states under (24): the projection then engages wherever the estimate of (24) leaves that range, but the
    states under the projected estimator may leave X (``violation`` > 0).

    ``bound = (i, side)`` constrains only component i, from above (side = +1) or below (side = −1): a one-sided
    bound x_i ≤ max_k x_i (or ≥ min_k x_i); the other bounds are ±inf. Default: every bound of the box.
    """
    n = problem.n
    if bound is not None and (not 0 <= bound[0] < n or bound[1] not in (-1, 1)):
        raise InputError(f"bound: expected (component 0..{n - 1}, side ±1), found {bound}")
    lin = [simulate_estimator_update(problem, tracker, r, x0, update=linear_update(estimator), C=estimator.C,
                                     xhat0=xh, law=law) for r, x0, xh in cases]
    keep_lo = np.ones(n, dtype=bool) if bound is None else (np.arange(n) == bound[0]) & (bound[1] == -1)
    keep_hi = np.ones(n, dtype=bool) if bound is None else (np.arange(n) == bound[0]) & (bound[1] == 1)

    def hull(runs, lo, hi):
        lo = np.minimum(lo, np.min([run.x.min(axis=0) for run in runs], axis=0))
        hi = np.maximum(hi, np.max([run.x.max(axis=0) for run in runs], axis=0))
        return np.where(keep_lo, lo, -np.inf), np.where(keep_hi, hi, np.inf)

    lo, hi = hull(lin, np.full(n, np.inf), np.full(n, -np.inf))
    runs: list[EstimatorRun] = []
    viol = np.inf
    it = 0
    for it in range(1, max_iter + 1):
        upd = projected_update(estimator, lo, hi)
        runs = [simulate_estimator_update(problem, tracker, r, x0, update=upd, C=estimator.C, xhat0=xh, law=law)
                for r, x0, xh in cases]
        if not all(np.all(np.isfinite(run.x)) for run in runs):
            viol = np.inf  # the projection destabilized the closed loop: no box holds the states
            break
        viol = max(float(max(np.max(run.x - hi), np.max(lo - run.x), 0.0)) for run in runs)
        if viol == 0.0 or it == max_iter:
            break
        lo, hi = hull(runs, lo, hi)
    return ProjectedRuns(lower=lo, upper=hi, runs=tuple(runs), iterations=it, violation=viol)

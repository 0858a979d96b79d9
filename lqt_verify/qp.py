"""Long-horizon QPs in cvxpy + Clarabel, held against the closed-form results (issue 3).

Three optimization problems, each an independent computation of something the paper gives in
closed form:

(a) :func:`centered_qp` — the LQ regulator about the steady state :math:`(x_\\infty, u_\\infty)`
    of (11)/(21); for a constant reference law (15) reads
    :math:`u_k = -K_x x_k + M r_\\infty = u_\\infty - K_x (x_k - x_\\infty)`, which must be its
    minimizer (:func:`centered_agreement`).
(b) :func:`literal_cost_qp` — the literal centralized cost (8) with the terminal condition
    :math:`x_N = x_\\infty` of Section IV, on a ladder of horizons (:func:`literal_cost_ladder`),
    with the analytic boundedness condition :func:`literal_cost_condition`.
(c) :func:`full_preview_qp` — the finite-horizon cost (5) with the whole reference known, which
    must equal the recursion (7) (:func:`lqt_verify.finite_horizon`); :func:`optimality_gap`
    compares laws (15) and (17) with it.

Formulation
-----------
The literal (b) and full-preview (c) QPs are written with matrix variables ``X`` of shape
(N + 1, n) and ``U`` of shape (N, m) and **one** vectorized dynamics constraint
``X[1:] == X[:-1] @ A.T + U @ B.T``; the weights enter as ``sum_squares`` of factor-scaled
variables (``Q = L Lᵀ`` from ``eigh``, so a PSD ``Q`` is fine). The centered QP (a), the one the
benchmarks run at N up to 100 000, is written in one flat variable with sparse block data (a
``quad_form`` of the variable itself, so cvxpy adds no auxiliary variables) and with its dynamics
multipliers shifted away from zero so that no subnormal numbers slow Clarabel down
(:func:`_build_centered`, issue 6). The data that change between solves (initial state, steady
state, reference) are cvxpy ``Parameter`` objects, and compiled problems are cached per
(problem, tracker, N, formulation): a second solve of the same structure does not recompile
("compile once, solve many").

Solver status
-------------
Only status ``cvxpy.OPTIMAL`` is accepted. ``OPTIMAL_INACCURATE``, an iteration/time limit,
infeasibility or a cvxpy ``SolverError`` raise :class:`lqt_verify.errors.SolverError` with
``backend="cvxpy-clarabel"`` and the status. Note that these QPs have *only equality
constraints*: Clarabel then solves them exactly in its initial KKT solve and reports
``iterations == 0`` — that is not a failure, and the evidence that the backend ran is the status,
the solver's own solve time and the primal residual we compute from the returned solution.
"""

from __future__ import annotations

import math
import warnings
from collections import OrderedDict
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from . import tolerances as tol
from .costs import centralized_cost, centralized_stage_costs, tracking_cost
from .design import Tracker, steady_state
from .errors import InputError, ShapeError, SolverError
from .finite_horizon import finite_horizon
from .problem import TrackingProblem
from .references import as_reference, constant
from .simulation import simulate

__all__ = [
    "BACKEND",
    "QPResult",
    "CenteredAgreement",
    "LiteralCondition",
    "LiteralLadder",
    "PreviewGap",
    "centered_qp",
    "centered_cost",
    "centered_agreement",
    "literal_cost_qp",
    "literal_cost_condition",
    "literal_cost_ladder",
    "full_preview_qp",
    "optimality_gap",
    "extrapolation_error",
    "clear_cache",
]

BACKEND = "cvxpy-clarabel"
_CACHE_SIZE = 32
_CACHE: "OrderedDict[tuple, tuple]" = OrderedDict()


# ============================================================================ results
@dataclass(frozen=True, eq=False)
class QPResult:
    """A QP solved by Clarabel through cvxpy, with numbers we computed ourselves.

    ``objective`` is the solver's value; ``cost`` is recomputed by us from ``x``, ``u`` with
    :mod:`lqt_verify.costs` (or :func:`centered_cost`). ``primal_residual`` is
    ``max(|x_{k+1} − A x_k − B u_k|, |x_0 − x0|, |x_N − x∞|)`` divided by
    ``max(‖A‖₂ max|x|, ‖B‖₂ max|u|, max|x0|, max|x∞|)``.
    """

    x: np.ndarray
    """states x_0 … x_N, shape (N + 1, n)"""
    u: np.ndarray
    """inputs u_0 … u_{N−1}, shape (N, m)"""
    objective: float
    cost: float
    status: str
    iterations: int
    compile_time: float
    """seconds cvxpy spent compiling (small on a cached, already-compiled problem)"""
    solve_time: float
    """seconds Clarabel reports for its solve"""
    primal_residual: float
    solver: str
    N: int
    formulation: str = ""
    cached: bool = False
    """True when the compiled problem came from the cache"""


def clear_cache() -> None:
    """Drop all cached compiled problems."""
    _CACHE.clear()


# ============================================================================ helpers
def _factor(M: np.ndarray) -> np.ndarray:
    """L with ``M = L Lᵀ`` for a symmetric PSD M (eigh; columns of zero eigenvalues dropped)."""
    M = 0.5 * (np.asarray(M, dtype=float) + np.asarray(M, dtype=float).T)
    w, V = np.linalg.eigh(M)
    keep = w > tol.PSD_RTOL * max(float(np.max(np.abs(w))) if w.size else 0.0, np.finfo(float).tiny)
    if not np.any(keep):
        return np.zeros((M.shape[0], 1))
    return V[:, keep] * np.sqrt(w[keep])


def _check_N(N) -> int:
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or N < 1:
        raise InputError(f"N: expected a positive integer horizon, found {N!r}")
    return int(N)


def _vec(name: str, value, size: int) -> np.ndarray:
    a = np.asarray(value, dtype=float).reshape(-1)
    if a.shape != (size,):
        raise ShapeError(f"{name}: expected shape ({size},), found {np.shape(value)}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite values, found {a}")
    return a


def _rows(param: cp.Parameter, k: int, n: int):
    """A (k, n) expression whose every row is the (n,) parameter (DPP: constant @ parameter)."""
    return np.ones((k, 1)) @ cp.reshape(param, (1, n), order="C")


def _cached(key: tuple, owners: tuple, build):
    hit = _CACHE.get(key)
    if hit is not None and all(a is b for a, b in zip(hit[0], owners)):
        _CACHE.move_to_end(key)
        return hit[1], True
    comp = build()
    _CACHE[key] = (owners, comp)
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return comp, False


def _solve(prob: cp.Problem, *, what: str, solver_options: dict | None) -> tuple[str, int, float, float]:
    opts = dict(solver_options or {})
    # cvxpy's COO canonicalization backend: on the centered QP ≈ 20 % faster than the default C++
    # one (quadrotor, N = 8000: 0.084 s vs 0.103 s), and on the full-preview QP, whose (N+1, n)
    # reference Parameter the SciPy backend handles badly, 0.012 s vs 0.063 s (C++) vs 2.8 s (SciPy)
    # at N = 400 (measured, issue 6)
    opts.setdefault("canon_backend", cp.COO_CANON_BACKEND)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # the inaccurate-status warning: we raise instead
            prob.solve(solver=cp.CLARABEL, **opts)
    except cp.error.SolverError as exc:
        raise SolverError(f"{what}: Clarabel failed: {exc}", backend=BACKEND, status="solver_error") from None
    status = prob.status
    if status != cp.OPTIMAL:
        raise SolverError(f"{what}: expected status {cp.OPTIMAL!r}, found {status!r} (only an exactly optimal "
                          f"status is accepted)", backend=BACKEND, status=status)
    stats = prob.solver_stats
    iters = int(stats.num_iters) if stats.num_iters is not None else -1
    if iters < 0:
        raise SolverError(f"{what}: Clarabel reported no iteration count", backend=BACKEND, status=status)
    solve_t = float(stats.solve_time) if stats.solve_time is not None else float("nan")
    comp_t = float(prob.compilation_time) if prob.compilation_time is not None else float("nan")
    return status, iters, comp_t, solve_t


def _primal_residual(problem: TrackingProblem, x, u, x0, xN=None) -> float:
    A, B = problem.A, problem.B
    r = float(np.max(np.abs(x[1:] - x[:-1] @ A.T - u @ B.T)))
    r = max(r, float(np.max(np.abs(x[0] - x0))))
    sc = max(np.linalg.norm(A, 2) * float(np.max(np.abs(x))), np.linalg.norm(B, 2) * float(np.max(np.abs(u))),
             float(np.max(np.abs(x0))))
    if xN is not None:
        r = max(r, float(np.max(np.abs(x[-1] - xN))))
        sc = max(sc, float(np.max(np.abs(xN))))
    return r / max(sc, np.finfo(float).tiny)


def _u_scale(*arrays) -> float:
    return max(max(float(np.max(np.abs(a))) if np.size(a) else 0.0 for a in arrays), np.finfo(float).tiny)


# ============================================================================ (a) centered
def centered_cost(problem: TrackingProblem, x, u, x_inf, u_inf, *, P=None) -> float:
    """Centered LQ cost about the steady state (21), with the paper's factor ½.

    .. math::

        J_0 = \\tfrac12 \\sum_{k<N} (\\delta x_k^T Q \\delta x_k + \\delta u_k^T R \\delta u_k)
              \\; [+ \\tfrac12 \\delta x_N^T P \\delta x_N], \\qquad
        \\delta x = x - x_\\infty,\\; \\delta u = u - u_\\infty

    ``x`` has N + 1 rows, ``u`` N rows; the bracketed terminal term is added when ``P`` is given.
    """
    dx = np.asarray(x, dtype=float) - np.asarray(x_inf, dtype=float)
    du = np.asarray(u, dtype=float) - np.asarray(u_inf, dtype=float)
    N = du.shape[0]
    J = 0.5 * (np.einsum("ki,ij,kj->", dx[:N], problem.Q, dx[:N]) + np.einsum("ki,ij,kj->", du, problem.R, du))
    if P is not None:
        J += 0.5 * float(dx[N] @ np.asarray(P) @ dx[N])
    return float(J)


#: size of the constant shift of the dynamics multipliers, relative to ‖P‖₂ (see :func:`_build_centered`).
#: Not a tolerance: any value far above the subnormal range (≈ 1e-308) and far below the multipliers'
#: own scale works; measured |Δu| against the unshifted solve: quadrotor 2.5e-15 at 1e-6 (3.9e-11 at
#: 1e-3), DAREX #11 ≈ 1e-9 for every value 1e-12 … 1e-6 (see _SHIFT_DECADES; issue 6 notes).
_DUAL_SHIFT = 1e-6
#: with ``terminal="equality"`` the shift is applied only when N ≥ n and ρᴺ ≤ 10^(−_SHIFT_DECADES),
#: ρ the closed-loop spectral radius. Adding cᵀ(G z) leaves the minimizer unchanged only where
#: the constraints are consistent; x_N = x∞ is inconsistent, to O(ρᴺ) relative, when an
#: uncontrollable mode (|λ| ≤ ρ) must be steered to zero in N steps, or for N below the
#: controllability index (≤ n). 32 decades = eps²: an inconsistency that small is invisible in
#: double precision even after amplification by a condition number of 1/eps. Measured: DAREX #11
#: (ρ = 0.90) at N ≤ 50 ends 'optimal_inaccurate' with the shift, 'optimal' without (issue 6 notes).
#: ``terminal="cost"`` (only x_0 and the dynamics, always consistent) uses the same ρᴺ rule: for
#: shorter horizons the gain is small (quadrotor, N = 2000: solve 0.053 s → 0.049 s), and the
#: plain problem is solved more accurately where Q is singular and B badly scaled (DAREX #11,
#: N = 1000: early |Δu| against law (15) 2.4e-15 unshifted, 1.4e-12 shifted; N = 4000 equality: 2.3e-15 vs 9.9e-11).
_SHIFT_DECADES = 32.0


def _stagewise(problem: TrackingProblem, N: int):
    """Sparse data of the stage-wise LQ problem in one flat variable ``z = [x_0 … x_N, u_0 … u_{N−1}]``.

    Returns ``(G, nx, nu)`` with the dynamics ``x_{k+1} − A x_k − B u_k = 0`` as ``G z = 0``
    (G of shape (N n, nx + nu); row nnz 1 + nnz(row of A) + nnz(row of B): linear in N).
    """
    n, m = problem.n, problem.m
    A, B = sp.csr_matrix(problem.A), sp.csr_matrix(problem.B)
    Gx = sp.kron(sp.eye(N, N + 1, k=1), sp.eye(n)) - sp.kron(sp.eye(N, N + 1), A)
    G = sp.hstack([Gx, -sp.kron(sp.eye(N), B)], format="csc")
    return G, (N + 1) * n, N * m


def _sym(M) -> np.ndarray:
    M = np.asarray(M, dtype=float)
    return 0.5 * (M + M.T)


def _build_centered(problem: TrackingProblem, tracker: Tracker, N: int, terminal: str):
    """The centered QP (a) for a unit-scaled δx0, as one flat cvxpy variable with sparse data.

    Two choices here are about speed only; neither changes the minimizer (issue 6):

    * **No auxiliary variables.** ``½ zᵀ H z`` with the block-diagonal ``H = diag(I_N ⊗ Q, P_N, I_N ⊗ R)``
      (P_N = P of (9) for ``terminal="cost"``, else 0) is passed as a ``quad_form`` of the variable
      itself, so Clarabel receives P = H and the dynamics ``G z = 0``. The earlier
      ``sum_squares(dX[:-1] @ Lq)`` made cvxpy add one auxiliary variable and one equality per
      entry of ``dX @ Lq`` and ``dU @ Lr`` (KKT twice as large).
    * **Multipliers kept away from zero.** The minimizer decays geometrically along the horizon
      (from both ends with the terminal equality), and so do the multipliers of the dynamics
      (the costates). For long horizons most of them, and of the vectors inside Clarabel's
      triangular solves, fall below 2.2e-308 into the *subnormal* range, where every x86
      floating-point operation is roughly 10–100× slower: the time of one KKT solve grew like
      N^1.6 (measured 2000 → 16000: ×28 for ×8 the non-zeros, identical call counts; with the
      CPU's flush-to-zero/denormals-are-zero flags set in a test harness the same solve took
      0.078 s instead of 0.392 s at N = 16000, i.e. linear again). Adding
      ``cᵀ(G z)`` — identically zero on the feasible set — to the objective shifts those
      multipliers by the constant −c (``c = _DUAL_SHIFT·‖P‖₂·1``), so none of them is
      subnormal; the objective reported is ``prob.value − cᵀ G z`` (a residual-size correction).
      It is used only for long horizons, ρᴺ ≤ 10^(−_SHIFT_DECADES) (ρ the closed-loop spectral
      radius), and with the terminal equality only for N ≥ n: there the equality is consistent to
      round-off. Cost of the shift, measured: on the quadrotor none (|Δu| vs the unshifted
      solve 2.5e-15), on DAREX #11 (singular Q, B ~ 1e-3) the early inputs agree with law (15)
      to ≈ 1e-10 instead of 2e-15 — four decades inside QP_RTOL; ``_DUAL_SHIFT = 0`` disables it.
    """
    n = problem.n
    G, nx, nu = _stagewise(problem, N)
    PN = sp.csr_matrix(_sym(tracker.P)) if terminal == "cost" else sp.csr_matrix((n, n))
    H = sp.block_diag([sp.kron(sp.eye(N), sp.csr_matrix(_sym(problem.Q))), PN,
                       sp.kron(sp.eye(N), sp.csr_matrix(_sym(problem.R)))], format="csc")
    rho = float(tracker.certificates.spectral_radius)
    decades = N * -math.log10(rho) if 0.0 < rho < 1.0 else (math.inf if rho == 0.0 else 0.0)
    shift = decades >= _SHIFT_DECADES and (terminal == "cost" or N >= n)
    z = cp.Variable(nx + nu, name="dz")
    d0 = cp.Parameter(n, name="dx0_unit")
    obj = 0.5 * cp.quad_form(z, H, assume_PSD=True)
    if shift:
        c = _DUAL_SHIFT * max(float(np.linalg.norm(tracker.P, 2)), 1.0) * np.ones(G.shape[0])
        g = np.asarray(G.T @ c).ravel()
        obj = obj + g @ z
    else:
        g = np.zeros(nx + nu)
    cons = [G @ z == 0, z[:n] == d0]
    if terminal == "equality":
        cons.append(z[N * n:nx] == 0)
    return cp.Problem(cp.Minimize(obj), cons), z, d0, g


def centered_qp(problem: TrackingProblem, tracker: Tracker, r_inf, x0, N: int, *, terminal: str = "equality",
                solver_options: dict | None = None) -> QPResult:
    """Centered LQ problem about the steady state (11)/(21), solved by Clarabel.

    .. math::

        \\min_{u}\\; \\tfrac12 \\sum_{k=0}^{N-1} (x_k - x_\\infty)^T Q (x_k - x_\\infty)
              + (u_k - u_\\infty)^T R (u_k - u_\\infty)
        \\quad\\text{s.t. } x_{k+1} = A x_k + B u_k,\\; x_0 \\text{ given},

    and either :math:`x_N = x_\\infty` (``terminal="equality"``) or the extra term
    :math:`\\tfrac12 (x_N - x_\\infty)^T P (x_N - x_\\infty)` (``terminal="cost"``, P of (9)).
    :math:`(x_\\infty, u_\\infty)` = :func:`lqt_verify.design.steady_state` (``tracker``, ``r_inf``).

    With the terminal cost P (the infinite-horizon cost-to-go of the centered problem) the
    minimizer is :math:`u_k = u_\\infty - K_x (x_k - x_\\infty)` — law (15) for a constant
    reference — for every N; with the terminal equality it converges to it as N grows.

    For r > m (case 2 of Section IV) :math:`(x_\\infty, u_\\infty)` is the least-squares steady
    state of (23) with :math:`e_\\infty \\ne 0`; the centered problem then checks that law (15) is
    the LQ regulator about the steady state (21) that the law itself converges to, not that it
    tracks r∞ (it cannot).

    Parameters
    ----------
    problem, tracker : the problem and its design (:func:`lqt_verify.design`)
    r_inf : (r,) array_like — constant reference
    x0 : (n,) array_like — initial state
    N : int — horizon (number of inputs)
    terminal : {"equality", "cost"}
    solver_options : dict, optional — passed to Clarabel (e.g. ``max_iter``)

    Raises
    ------
    SolverError
        Clarabel's status is not exactly ``optimal``.
    """
    if terminal not in ("equality", "cost"):
        raise InputError(f"terminal: expected 'equality' or 'cost', found {terminal!r}")
    N = _check_N(N)
    x0 = _vec("x0", x0, problem.n)
    x_inf, u_inf = steady_state(tracker, _vec("r_inf", r_inf, problem.r))
    (prob, z, d0, g), hit = _cached((id(problem), id(tracker), N, "centered-" + terminal), (problem, tracker),
                                    lambda: _build_centered(problem, tracker, N, terminal))
    # the centered problem is homogeneous in δx0 (minimizer linear, value quadratic): solve it for
    # δx0/σ, σ = max|δx0|, so that the compiled shift c of _build_centered is relative to the data
    dx0 = x0 - x_inf
    sigma = float(np.max(np.abs(dx0)))
    if sigma == 0.0:
        sigma = 1.0
    d0.value = dx0 / sigma
    status, iters, ct, st = _solve(prob, what=f"centered QP (N = {N}, terminal = {terminal})",
                                   solver_options=solver_options)
    n, m = problem.n, problem.m
    zv = z.value
    x = sigma * zv[:(N + 1) * n].reshape(N + 1, n) + x_inf
    u = sigma * zv[(N + 1) * n:].reshape(N, m) + u_inf
    objective = sigma ** 2 * (float(prob.value) - float(g @ zv))
    P = tracker.P if terminal == "cost" else None
    return QPResult(x=x, u=u, objective=objective, cost=centered_cost(problem, x, u, x_inf, u_inf, P=P),
                    status=status, iterations=iters, compile_time=ct, solve_time=st,
                    primal_residual=_primal_residual(problem, x, u, x0, x_inf if terminal == "equality" else None),
                    solver=prob.solver_stats.solver_name, N=N, formulation="centered-" + terminal, cached=hit)


@dataclass(frozen=True, eq=False)
class CenteredAgreement:
    """Centered QP vs law (15) on a ladder of horizons (:func:`centered_agreement`)."""

    horizons: tuple[int, ...]
    du_early: np.ndarray
    """per N: max_{k<early} ‖u_QP,k − u_law,k‖_∞ / scale"""
    du_profile: np.ndarray
    """|Δu_k|_∞ / scale for every k < N of the largest horizon"""
    results: tuple[QPResult, ...]
    scale: float
    """max |u_law| over the largest horizon (floored), the denominator of du"""
    early: int
    terminal: str
    tolerance: float
    """QP_RTOL: what 'solver precision' means here"""

    @property
    def converged(self) -> bool:
        return bool(self.du_early[-1] <= self.tolerance)


def centered_agreement(problem: TrackingProblem, tracker: Tracker, r_inf, x0, horizons, *, early: int = 10,
                       terminal: str = "equality", solver_options: dict | None = None) -> CenteredAgreement:
    """Early-step agreement of :func:`centered_qp` with law (15), per horizon N.

    Law (15) is simulated from the same x0 with the constant reference (:func:`lqt_verify.simulate`,
    ``law="preview"``); for a constant reference it is :math:`u_k = u_\\infty - K_x(x_k - x_\\infty)`,
    the LQR about the steady state (21). With ``terminal="equality"`` the difference over the
    first ``early`` steps must fall to solver precision as N grows; with ``terminal="cost"`` it
    must be at solver precision for every N.
    """
    hs = tuple(_check_N(N) for N in horizons)
    if not hs:
        raise InputError("horizons: expected at least one horizon, found none")
    if isinstance(early, bool) or not isinstance(early, (int, np.integer)) or early < 1:
        raise InputError(f"early: expected a positive integer, found {early!r}")
    r_inf = _vec("r_inf", r_inf, problem.r)
    Nmax = max(hs)
    law = simulate(problem, tracker, constant(Nmax + 1, r_inf, r=problem.r), x0, law="preview")
    sc = _u_scale(law.u)
    res, du = [], []
    profile = None
    for N in hs:
        q = centered_qp(problem, tracker, r_inf, x0, N, terminal=terminal, solver_options=solver_options)
        res.append(q)
        d = np.max(np.abs(q.u - law.u[:N]), axis=1) / sc
        du.append(float(np.max(d[:min(early, N)])))
        if N == Nmax:
            profile = d
    return CenteredAgreement(horizons=hs, du_early=np.array(du), du_profile=profile, results=tuple(res), scale=sc,
                             early=int(early), terminal=terminal, tolerance=tol.QP_RTOL)


# ============================================================================ (b) literal (8)
def _build_literal(problem: TrackingProblem, N: int):
    n, m = problem.n, problem.m
    A, B = problem.A, problem.B
    Lq, Lr = _factor(problem.Q), _factor(problem.R)
    X = cp.Variable((N + 1, n), name="X")
    U = cp.Variable((N, m), name="U")
    x0 = cp.Parameter(n, name="x0")
    xt = cp.Parameter(n, name="xtilde_inf")
    xN = cp.Parameter(n, name="x_inf")
    off = cp.Parameter(name="offset")
    # ȳᵀQ1ȳ + eᵀQ2e = (x − x̃∞)ᵀQ(x − x̃∞) because C̄x̃∞ = 0 and C_r x̃∞ = r∞ (Section III)
    obj = (0.5 * cp.sum_squares((X[:-1] - _rows(xt, N, n)) @ Lq) + 0.5 * cp.sum_squares(U @ Lr) - N * off)
    cons = [X[1:] == X[:-1] @ A.T + U @ B.T, X[0] == x0, X[N] == xN]
    return cp.Problem(cp.Minimize(obj), cons), X, U, x0, xt, xN, off


def literal_cost_qp(problem: TrackingProblem, tracker: Tracker, r_inf, x0, N: int, *,
                    solver_options: dict | None = None) -> QPResult:
    """Minimize the literal centralized cost (8) truncated at N, with :math:`x_N = x_\\infty`.

    .. math::

        \\min_u \\sum_{k=0}^{N-1} \\ell(x_k, u_k), \\quad
        \\ell = \\tfrac12(\\bar y^T Q_1 \\bar y + e^T Q_2 e + u^T R u
                 - \\bar y_\\infty^T Q_1 \\bar y_\\infty - u_\\infty^T R u_\\infty)

    s.t. :math:`x_{k+1} = A x_k + B u_k`, :math:`x_0` given, :math:`x_N = x_\\infty` (the
    zero-steady-state-error condition of Section IV), :math:`(x_\\infty, u_\\infty)` of (21).
    For finite N this QP is strictly convex in U and always has a minimizer. ``cost`` is
    recomputed with :func:`lqt_verify.costs.centralized_cost`; ``objective`` is the solver's.
    """
    N = _check_N(N)
    x0 = _vec("x0", x0, problem.n)
    r_inf = _vec("r_inf", r_inf, problem.r)
    x_inf, u_inf = steady_state(tracker, r_inf)
    ybar_inf = problem.Cbar @ x_inf
    (prob, X, U, p0, pt, pN, poff), hit = _cached((id(problem), None, N, "literal-8"), (problem,),
                                                  lambda: _build_literal(problem, N))
    p0.value, pt.value, pN.value = x0, problem.reference_state(r_inf), x_inf
    poff.value = 0.5 * float(ybar_inf @ problem.Q1 @ ybar_inf + u_inf @ problem.R @ u_inf)
    status, iters, ct, st = _solve(prob, what=f"literal cost (8) QP (N = {N})", solver_options=solver_options)
    x, u = X.value, U.value
    return QPResult(x=x, u=u, objective=float(prob.value),
                    cost=centralized_cost(problem, x, u, r_inf, x_inf, u_inf), status=status, iterations=iters,
                    compile_time=ct, solve_time=st, primal_residual=_primal_residual(problem, x, u, x0, x_inf),
                    solver=prob.solver_stats.solver_name, N=N, formulation="literal-8", cached=hit)


@dataclass(frozen=True, eq=False)
class LiteralCondition:
    """Analytic condition for the literal cost (8) to be bounded below (:func:`literal_cost_condition`)."""

    q: np.ndarray
    """Q(x∞ − x̃∞) = C̄ᵀQ1ȳ∞ + C_rᵀQ2e∞: gradient of ℓ in x at the steady state"""
    s: np.ndarray
    """R u∞: gradient of ℓ in u at the steady state"""
    lam: np.ndarray
    """least-squares λ* of [A − I, B]ᵀλ = [q; s]"""
    residual: float
    """‖[q; s] − [A − I, B]ᵀλ*‖ / scale"""
    tolerance: float
    scale: float
    """‖Q‖₂(‖x∞‖ + ‖x̃∞‖) + ‖R‖₂‖u∞‖"""
    bounded: bool
    """residual ≤ tolerance: the linear terms telescope, (8) = centered cost + constant + N·ℓ∞"""
    ell_inf: float
    """ℓ(x∞, u∞) = ½e∞ᵀQ2e∞: the summand of (8) at the law's own steady state"""
    ell_tolerance: float
    law_finite: bool
    """ell_inf ≤ ell_tolerance: the law's summand tends to zero (r ≤ m), so J_c(law) is finite"""
    predicted_slope: float
    """min of ℓ over steady states (A − I)ξ + Bν = 0 about (x∞, u∞): the slope of J_c(N) vs N"""
    best_steady_state: tuple[np.ndarray, np.ndarray]
    """(x∞ + ξ*, u∞ + ν*): the steady state where ℓ is smallest"""

    @property
    def predicted_verdict(self) -> str:
        """``"law-infinite"`` (ℓ∞ ≠ 0), ``"bounded-optimal"`` (telescopes) or ``"unbounded"``."""
        if not self.law_finite:
            return "law-infinite"
        return "bounded-optimal" if self.bounded else "unbounded"


def _ell_scale(problem: TrackingProblem, x_inf, u_inf, xt) -> float:
    """Size of the terms the summand ℓ of (8) is made of near (x∞, u∞):
    ½(‖Q‖(‖x∞‖ + ‖x̃∞‖)² + ‖R‖‖u∞‖²); round-off in ℓ is ROUNDOFF_RTOL times this."""
    return max(0.5 * (np.linalg.norm(problem.Q, 2) * (np.linalg.norm(x_inf) + np.linalg.norm(xt)) ** 2
                      + np.linalg.norm(problem.R, 2) * np.linalg.norm(u_inf) ** 2), np.finfo(float).tiny)


def literal_cost_condition(problem: TrackingProblem, tracker: Tracker, r_inf) -> LiteralCondition:
    """Analytic condition for (8) to be bounded below, and the predicted slope of J_c(N).

    **Expansion.** With :math:`\\delta x = x - x_\\infty`, :math:`\\delta u = u - u_\\infty` and
    :math:`\\tilde x_\\infty = C_r^T (C_r C_r^T)^{-1} r_\\infty`, the summand of (8) is exactly

    .. math::

        \\ell(x, u) = \\tfrac12(\\delta x^T Q \\delta x + \\delta u^T R \\delta u) + q^T\\delta x + s^T\\delta u
                     + \\ell_\\infty,\\quad q = Q(x_\\infty - \\tilde x_\\infty),\\; s = R u_\\infty,\\;
        \\ell_\\infty = \\tfrac12 e_\\infty^T Q_2 e_\\infty,

    because :math:`\\bar y^T Q_1 \\bar y + e^T Q_2 e = (x - \\tilde x_\\infty)^T Q (x - \\tilde x_\\infty)`.

    **Telescoping.** Along any trajectory :math:`\\delta x_{k+1} = A\\delta x_k + B\\delta u_k`
    (since :math:`x_\\infty = A x_\\infty + B u_\\infty`). If :math:`[q; s] = [A - I, B]^T\\lambda`
    then :math:`q^T\\delta x_k + s^T\\delta u_k = \\lambda^T(\\delta x_{k+1} - \\delta x_k)` and
    :math:`\\sum_{k<N} \\ell = \\text{centered cost} + \\lambda^T(\\delta x_N - \\delta x_0) + N\\ell_\\infty`:
    with :math:`\\ell_\\infty = 0` (r ≤ m) (8) is bounded below and its minimizer is the LQR about
    the steady state, i.e. law (15).

    **Otherwise** the component of :math:`g = [q; s]` orthogonal to the row space is non-zero,
    i.e. there is a steady-state direction :math:`z = (\\xi, \\nu)`, :math:`[A - I, B] z = 0`, with
    :math:`g^T z \\ne 0`; sitting at :math:`(x_\\infty + \\varepsilon\\xi, u_\\infty + \\varepsilon\\nu)`
    costs :math:`\\varepsilon g^T z + O(\\varepsilon^2) + \\ell_\\infty` per step, which is below
    :math:`\\ell_\\infty` for a suitable ε: (8) is unbounded below even with :math:`x_N = x_\\infty`.
    The best such steady state solves :math:`\\min \\tfrac12 z^T H z + g^T z` s.t.
    :math:`[A - I, B] z = 0`, :math:`H = \\operatorname{diag}(Q, R)`, in closed form on a null-space
    basis Z: :math:`z^* = -Z (Z^T H Z)^{-1} Z^T g`, value
    :math:`-\\tfrac12 g^T Z (Z^T H Z)^{-1} Z^T g`. ``predicted_slope`` = ℓ∞ + that value is the
    per-step cost of the best steady state and predicts the slope of J_c(N) vs N (turnpike:
    an optimal long trajectory goes there, stays, and returns to x∞). :math:`Z^T H Z` is positive
    definite because R > 0 and :math:`(Q^{1/2}, A)` has no unobservable mode at z = 1.
    """
    n = problem.n
    r_inf = _vec("r_inf", r_inf, problem.r)
    x_inf, u_inf = steady_state(tracker, r_inf)
    xt = problem.reference_state(r_inf)
    Q, R = problem.Q, problem.R
    q = Q @ (x_inf - xt)
    s = R @ u_inf
    g = np.concatenate([q, s])
    G = np.hstack([problem.A - np.eye(n), problem.B])
    lam, *_ = np.linalg.lstsq(G.T, g, rcond=None)
    sc = max(np.linalg.norm(Q, 2) * (np.linalg.norm(x_inf) + np.linalg.norm(xt)) + np.linalg.norm(R, 2)
             * np.linalg.norm(u_inf), np.finfo(float).tiny)
    residual = float(np.linalg.norm(g - G.T @ lam) / sc)
    e_inf = problem.Cr @ x_inf - r_inf
    ell_inf = 0.5 * float(e_inf @ problem.Q2 @ e_inf)
    ell_tol = tol.ROUNDOFF_RTOL * _ell_scale(problem, x_inf, u_inf, xt)
    Z = sla.null_space(G)
    H = sla.block_diag(Q, R)
    Hz = Z.T @ H @ Z
    gz = Z.T @ g
    w = -np.linalg.solve(Hz, gz)
    z = Z @ w
    descent = 0.5 * float(gz @ w)  # = −½ gzᵀ Hz⁻¹ gz ≤ 0
    return LiteralCondition(q=q, s=s, lam=lam, residual=residual, tolerance=tol.ROWSPACE_RTOL, scale=sc,
                            bounded=bool(residual <= tol.ROWSPACE_RTOL), ell_inf=ell_inf, ell_tolerance=ell_tol,
                            law_finite=bool(ell_inf <= ell_tol), predicted_slope=ell_inf + descent,
                            best_steady_state=(x_inf + z[:n], u_inf + z[n:]))


@dataclass(frozen=True, eq=False)
class LiteralLadder:
    """The literal cost (8) on a ladder of horizons (:func:`literal_cost_ladder`)."""

    horizons: tuple[int, ...]
    Jc_qp: np.ndarray
    """J_c(N) of the QP minimizer, recomputed by :func:`lqt_verify.costs.centralized_cost`"""
    Jc_law: float
    """J_c of law (15) summed until the summand is at round-off (inf when it tends to ℓ∞ ≠ 0)"""
    Jc_law_partial: np.ndarray
    """Σ_{k<N} ℓ_k along law (15), per N (finite even when J_c(law) is not)"""
    law_steps: int
    law_summand_limit: float
    """|ℓ_K| at the end of the law simulation"""
    law_tail_bound: float
    """geometric bound on the neglected tail |ℓ_K| ρ/(1 − ρ)"""
    slopes: np.ndarray
    """(J_c(N_i) − J_c(N_{i−1}))/(N_i − N_{i−1}) between consecutive rungs"""
    du_early: np.ndarray
    """per N: max_{k<early} ‖u_QP − u_law‖_∞ / scale"""
    cost_tolerance: float
    """absolute tolerance on J comparisons: QP_RTOL·(|J_c(law)| + ½δx0ᵀPδx0 + N_max·(offset + |ℓ_K|)),
    offset = ½(ȳ∞ᵀQ1ȳ∞ + u∞ᵀRu∞)"""
    du_tolerance: float
    verdict: str
    """"unbounded", "bounded-optimal", "law-infinite" or "inconclusive" (from the numbers above)"""
    results: tuple[QPResult, ...]
    counterexample: QPResult | None = None
    """a QP trajectory with J_c(N) < J_c(law) − tol, when there is one"""
    notes: tuple[str, ...] = field(default_factory=tuple)


def literal_cost_ladder(problem: TrackingProblem, tracker: Tracker, r_inf, x0,
                        horizons=(50, 100, 200, 400, 800), *, early: int = 10, max_law_steps: int = 200_000,
                        solver_options: dict | None = None) -> LiteralLadder:
    """Solve :func:`literal_cost_qp` on a ladder of N and compare with J_c of law (15).

    **Key fact.** Any finite trajectory with :math:`x_N = x_\\infty`, continued by staying at
    :math:`(x_\\infty, u_\\infty)`, is feasible for the infinite-horizon problem (8), and when
    :math:`e_\\infty = 0` (r ≤ m) the continuation adds nothing: its stage cost
    :math:`\\ell(x_\\infty, u_\\infty) = \\tfrac12 e_\\infty^T Q_2 e_\\infty` is zero. Hence, if law (15)
    minimized (8), :math:`J_c(N) \\ge J_c(\\text{law})` for every N. A QP value
    :math:`J_c(N) < J_c(\\text{law}) - \\text{tol}` is therefore an explicit counterexample trajectory
    (it is returned as ``counterexample``).

    Verdict (from the measured numbers only):

    * ``"law-infinite"``: the law's summand does not vanish (|ℓ_K| > round-off): J_c(law) = ∞.
    * ``"unbounded"``: J_c(N_max) < J_c(law) − tol and the last two slopes are negative
      (J_c(N) keeps decreasing, roughly linearly in N).
    * ``"bounded-optimal"``: J_c(N) ≥ J_c(law) − tol for all N, |J_c(N_max) − J_c(law)| ≤ tol and
      the early QP controls agree with the law to QP_RTOL.
    * ``"inconclusive"`` otherwise.
    """
    hs = tuple(sorted({_check_N(N) for N in horizons}))
    if len(hs) < 3:
        raise InputError(f"horizons: expected at least 3 distinct horizons (two slopes), found {horizons!r}")
    r_inf = _vec("r_inf", r_inf, problem.r)
    x0 = _vec("x0", x0, problem.n)
    x_inf, u_inf = steady_state(tracker, r_inf)
    rho = float(tracker.certificates.spectral_radius)
    # the law's summand decays at least like ρ^k: simulate until ρ^K is far below round-off
    K = hs[-1] + 1
    if 0 < rho < 1:
        K = max(K, int(math.ceil(math.log(tol.ROUNDOFF_RTOL * 1e-6) / math.log(rho))))
    K = min(K, int(max_law_steps))
    K = max(K, hs[-1] + 1)
    law = simulate(problem, tracker, constant(K + 1, r_inf, r=problem.r), x0, law="preview")
    ell = centralized_stage_costs(problem, law.x, law.u, r_inf, x_inf, u_inf)
    csum = np.cumsum(ell)
    xt = problem.reference_state(r_inf)
    limit = float(abs(ell[-1]))
    tail = limit * rho / (1 - rho) if rho < 1 else float("inf")
    law_finite = limit <= tol.ROUNDOFF_RTOL * _ell_scale(problem, x_inf, u_inf, xt)
    Jlaw = float(csum[-1]) if law_finite else float("inf")
    partial = np.array([float(csum[N - 1]) for N in hs])
    dx0 = x0 - x_inf
    ybar_inf = problem.Cbar @ x_inf
    offset = 0.5 * float(ybar_inf @ problem.Q1 @ ybar_inf + u_inf @ problem.R @ u_inf)
    # magnitudes the J values are made of: the law's value, the transient, and N·offset that (8)
    # subtracts from N quadratic terms (the cancellation the solver's relative accuracy applies to)
    Jscale = (abs(Jlaw) if law_finite else 0.0) + 0.5 * abs(float(dx0 @ tracker.P @ dx0)) \
        + hs[-1] * (offset + abs(float(ell[-1])))
    Jtol = tol.QP_RTOL * Jscale
    usc = _u_scale(law.u[:hs[-1]])
    results, Jc, du = [], [], []
    for N in hs:
        q = literal_cost_qp(problem, tracker, r_inf, x0, N, solver_options=solver_options)
        results.append(q)
        Jc.append(q.cost)
        du.append(float(np.max(np.abs(q.u[:min(early, N)] - law.u[:min(early, N)])) / usc))
    Jc = np.array(Jc)
    du = np.array(du)
    slopes = np.diff(Jc) / np.diff(np.array(hs, dtype=float))
    counter = None
    notes = []
    if not law_finite:
        verdict = "law-infinite"
        notes.append(f"summand of (8) along law (15) tends to {ell[-1]:.6g} ≠ 0 (e∞ ≠ 0): J_c(law) = ∞")
    else:
        below = Jc < Jlaw - Jtol
        if np.any(below):
            counter = results[int(np.argmin(Jc))]
        if below[-1] and slopes[-1] < 0 and slopes[-2] < 0:
            verdict = "unbounded"
        elif (not np.any(below)) and abs(Jc[-1] - Jlaw) <= Jtol and du[-1] <= tol.QP_RTOL:
            verdict = "bounded-optimal"
        else:
            verdict = "inconclusive"
    return LiteralLadder(horizons=hs, Jc_qp=Jc, Jc_law=Jlaw, Jc_law_partial=partial, law_steps=K,
                         law_summand_limit=limit, law_tail_bound=tail, slopes=slopes, du_early=du,
                         cost_tolerance=Jtol, du_tolerance=tol.QP_RTOL, verdict=verdict, results=tuple(results),
                         counterexample=counter, notes=tuple(notes))


# ============================================================================ (c) full preview
def _build_preview(problem: TrackingProblem, N: int):
    n, m = problem.n, problem.m
    A, B = problem.A, problem.B
    Lq, Lr = _factor(problem.Q), _factor(problem.R)
    X = cp.Variable((N + 1, n), name="X")
    U = cp.Variable((N, m), name="U")
    x0 = cp.Parameter(n, name="x0")
    XT = cp.Parameter((N + 1, n), name="xtilde")
    obj = 0.5 * cp.sum_squares((X - XT) @ Lq) + 0.5 * cp.sum_squares(U @ Lr)
    cons = [X[1:] == X[:-1] @ A.T + U @ B.T, X[0] == x0]
    return cp.Problem(cp.Minimize(obj), cons), X, U, x0, XT


def full_preview_qp(problem: TrackingProblem, reference, x0, *, solver_options: dict | None = None) -> QPResult:
    """The finite-horizon cost (5) with the whole reference known, solved by Clarabel.

    .. math::

        \\min_u \\tfrac12 \\sum_{k=0}^{N-1} ((x_k - \\tilde x_k)^T Q (x_k - \\tilde x_k) + u_k^T R u_k)
               + \\tfrac12 (x_N - \\tilde x_N)^T Q (x_N - \\tilde x_N)

    s.t. :math:`x_{k+1} = A x_k + B u_k`, :math:`x_0` given, :math:`\\tilde x_k = C_r^T(C_rC_r^T)^{-1}r_k`,
    N = len(reference) − 1. Its minimizer must equal the recursion (7)
    (:func:`lqt_verify.finite_horizon`). ``cost`` is :func:`lqt_verify.costs.tracking_cost` (3).
    """
    ref = as_reference(reference, problem.r)
    N = ref.shape[0] - 1
    if N < 1:
        raise ShapeError(f"reference: expected at least 2 rows (r_0 … r_N with N >= 1), found {ref.shape[0]}")
    x0 = _vec("x0", x0, problem.n)
    (prob, X, U, p0, pT), hit = _cached((id(problem), None, N, "preview-5"), (problem,),
                                        lambda: _build_preview(problem, N))
    p0.value = x0
    pT.value = problem.reference_state(ref)
    status, iters, ct, st = _solve(prob, what=f"full-preview QP of (5) (N = {N})", solver_options=solver_options)
    x, u = X.value, U.value
    return QPResult(x=x, u=u, objective=float(prob.value), cost=tracking_cost(problem, x, u, ref), status=status,
                    iterations=iters, compile_time=ct, solve_time=st,
                    primal_residual=_primal_residual(problem, x, u, x0), solver=prob.solver_stats.solver_name, N=N,
                    formulation="preview-5", cached=hit)


def extrapolation_error(reference) -> float:
    """max‖r_{k+2} − 2r_{k+1} + r_k‖ / max‖r_k − r_0‖: how wrong the extrapolation of (17) is.

    0 for a ramp, 1 for a step; compared with
    :data:`~lqt_verify.tolerances.SMOOTH_EXTRAPOLATION_RTOL` to call a reference smooth.
    """
    ref = np.asarray(reference, dtype=float)
    if ref.ndim != 2 or ref.shape[0] < 3:
        return float("nan")
    d2 = float(np.max(np.linalg.norm(ref[2:] - 2 * ref[1:-1] + ref[:-2], axis=1)))
    rng = float(np.max(np.linalg.norm(ref - ref[0], axis=1)))
    return d2 / rng if rng > 0 else 0.0


@dataclass(frozen=True, eq=False)
class PreviewGap:
    """Costs (5) of laws (15)/(17) against the full-preview optimum (:func:`optimality_gap`)."""

    N: int
    J_opt: float
    """optimum of (5) from the QP (recomputed from its x, u)"""
    J_recursion: float
    """optimum of (5) from the recursion (7)"""
    J_preview: float
    """cost (5) of law (15) (reference held at r_N beyond the horizon)"""
    J_extrapolation: float
    """cost (5) of law (17)"""
    ratio_preview: float
    ratio_extrapolation: float
    cost_rel_diff: float
    """|J_opt − J_recursion| / max(|J_opt|, |J_recursion|)"""
    du_max: float
    """max |u_QP − u_(7)| / max |u_(7)|"""
    extrapolation_error: float
    qp: QPResult


def optimality_gap(problem: TrackingProblem, tracker: Tracker, reference, x0, *,
                   solver_options: dict | None = None) -> PreviewGap:
    """Cost (5) of law (15) and law (17) divided by the full-preview optimum, on the same horizon.

    The laws are simulated by :func:`lqt_verify.simulate` over N = len(reference) − 1 steps and
    costed by :func:`lqt_verify.costs.tracking_cost`; the optimum is :func:`full_preview_qp`,
    cross-checked against :func:`lqt_verify.finite_horizon` (7). Any causal law is feasible for
    the QP, so both ratios are ≥ 1 up to solver precision.
    """
    ref = as_reference(reference, problem.r)
    x0 = _vec("x0", x0, problem.n)
    qp = full_preview_qp(problem, ref, x0, solver_options=solver_options)
    fh = finite_horizon(problem, ref, x0)
    Jp = tracking_cost(problem, (tp := simulate(problem, tracker, ref, x0, law="preview")).x, tp.u, ref)
    te = simulate(problem, tracker, ref, x0, law="extrapolation")
    Je = tracking_cost(problem, te.x, te.u, ref)
    den = max(abs(qp.cost), np.finfo(float).tiny)
    return PreviewGap(N=qp.N, J_opt=qp.cost, J_recursion=fh.cost, J_preview=Jp, J_extrapolation=Je,
                      ratio_preview=Jp / den, ratio_extrapolation=Je / den,
                      cost_rel_diff=abs(qp.cost - fh.cost) / max(abs(qp.cost), abs(fh.cost), np.finfo(float).tiny),
                      du_max=float(np.max(np.abs(qp.u - fh.u))) / _u_scale(fh.u),
                      extrapolation_error=extrapolation_error(ref), qp=qp)

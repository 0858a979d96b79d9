"""Certificate checks of the design: the DARE (9), closed-loop stability, (12), and rank F of (14)."""

from __future__ import annotations

import warnings

import numpy as np

from .. import tolerances as tol
from ..design import dare_residual, equilibrated_condition
from ..results import CONFIRMED, ERROR, NOT_APPLICABLE, REFUTED
from .registry import check

#: iterations allowed for the independent Riccati value iteration
_MAX_RICCATI_ITERATIONS = 200_000


def riccati_value_iteration(A, B, Q, R, *, rtol: float = tol.VALUE_ITERATION_STOP,
                            max_iter: int = _MAX_RICCATI_ITERATIONS):
    """Iterate the finite-horizon Riccati map of (7) from P_N = Q until it stops changing.

    This is the limit "k → ∞" of (7) by which Section IV obtains (9); it shares no code with
    :func:`scipy.linalg.solve_discrete_are` and so is an independent computation of P.
    Returns (P, iterations, converged).
    """
    P = Q.copy()
    for it in range(1, max_iter + 1):
        G = R + B.T @ P @ B
        Pn = Q + A.T @ P @ A - A.T @ P @ B @ np.linalg.solve(G, B.T @ P @ A)
        Pn = 0.5 * (Pn + Pn.T)
        if np.linalg.norm(Pn - P) <= rtol * np.linalg.norm(Pn):
            return Pn, it, True
        P = Pn
    return P, max_iter, False


@check("dare_certificate", claim="P of (9) solves the DARE and is the limit of the finite-horizon recursion (7); "
       "P is positive semidefinite.", equations="(7), (9)", needs="partial", kind="theorem")
def dare_certificate(variant, res, d):
    p = variant.problem
    resid = dare_residual(p.A, p.B, p.Q, p.R, d.P)
    res.measure("relative DARE residual", resid, tol.DARE_RESIDUAL_RTOL)
    eigP = np.linalg.eigvalsh(d.P)
    res.measure("min eig(P) / max eig(P)", eigP[0] / max(eigP[-1], np.finfo(float).tiny), -tol.PSD_RTOL, ">=")
    Pvi, iters, converged = riccati_value_iteration(p.A, p.B, p.Q, p.R)
    rd = tol.rel_diff(Pvi, d.P)
    rho = float(np.max(np.abs(np.linalg.eigvals(d.phi))))
    if converged:
        # the iteration contracts by ≈ ρ² near P: stopping at a relative step s leaves a distance ≤ s/(1 − ρ²)
        vi_tol = max(tol.FORMULA_RTOL, 10 * tol.VALUE_ITERATION_STOP / max(1 - rho ** 2, tol.EPS))
        res.measure("‖P_valueiteration − P_dare‖/‖P‖", rd, vi_tol,
                    note=f"value iteration of (7) converged in {iters} iterations; tolerance 10·stop/(1 − ρ²)")
    else:
        res.measure("‖P_valueiteration − P_dare‖/‖P‖", rd, relation="info",
                    note=f"value iteration of (7) did not converge in {iters} iterations (ρ(φ) = {rho:.8g}): "
                         "no independent P; the residual certificate alone decides")
    res.verdict = CONFIRMED if res.all_passed() else REFUTED
    if res.verdict == REFUTED:
        res.reason = "a DARE certificate failed: see the measurements"
    return res


@check("closed_loop_stable", claim="The LQ state feedback places all closed-loop poles of φ = A − B·Kx strictly "
       "inside the unit circle.", equations="(9), (12)", needs="partial", kind="theorem")
def closed_loop_stable(variant, res, d):
    p = variant.problem
    eig = np.linalg.eigvals(d.phi)
    rho = float(np.max(np.abs(eig)))
    res.measure("spectral radius ρ(A − B·Kx)", rho, 1 - tol.STABILITY_MARGIN, "<")
    # independent certificate: a positive definite Lyapunov solution of φᵀXφ − X + I = 0 exists iff ρ < 1
    import scipy.linalg as sla

    with warnings.catch_warnings():  # an ill-conditioned solve is judged by the residual below, not by a warning
        warnings.simplefilter("ignore", sla.LinAlgWarning)
        X = sla.solve_discrete_lyapunov(d.phi.T, np.eye(p.n))
    lyap_res = np.linalg.norm(d.phi.T @ X @ d.phi - X + np.eye(p.n)) / (1 + np.linalg.norm(X))
    res.measure("Lyapunov residual ‖φᵀXφ − X + I‖/(1+‖X‖)", lyap_res, tol.FORMULA_RTOL * p.n)
    res.measure("min eig(X) of the Lyapunov certificate", float(np.linalg.eigvalsh(0.5 * (X + X.T))[0]), 0.0, ">")
    res.details["eigenvalues"] = {"re": eig.real.tolist(), "im": eig.imag.tolist()}
    ok = res.all_passed()
    res.verdict = CONFIRMED if ok else REFUTED
    if not ok:
        res.reason = f"closed loop not certified stable: ρ = {rho:.6g}"
    return res


@check("eq12_nonsingular", claim="det(I − A + B·Kx) ≠ 0, so the steady state (11) exists; it equals the "
       "closed-loop characteristic polynomial at z = 1.", equations="(11), (12)", needs="partial", kind="theorem")
def eq12_nonsingular(variant, res, d):
    p = variant.problem
    lam = np.linalg.eigvals(d.phi)
    dist1 = float(np.min(np.abs(1.0 - lam)))
    m_dist = res.measure("min_i |1 − λ_i(φ)| (no closed-loop pole at z = 1)", dist1, 0.0, ">")
    M = np.eye(p.n) - d.phi
    s = np.linalg.svd(M, compute_uv=False)
    res.measure("σ_min(I − φ)/σ_max(I − φ)", s[-1] / s[0], relation="info", note="raw, scaling-dependent")
    ceq = equilibrated_condition(M)
    well = 1.0 / ceq > 1 / tol.MAX_CONDITION
    res.measure("1 / cond(D_r (I − φ) D_c) (equilibrated)", 1.0 / ceq, relation="info",
                note=f"below 1/{tol.MAX_CONDITION:g}, (11) is numerically singular: a property of this model's numbers, "
                     "not of the paper's claim")
    det = float(np.linalg.det(M))
    charpoly_at_1 = float(np.real(np.prod(1.0 - lam)))
    consistent = res.measure("|det(I − φ) − Π(1 − λ_i)| / |det(I − φ)|", abs(det - charpoly_at_1) / max(abs(det), tol.TINY),
                             tol.FORMULA_RTOL * p.n * ceq,
                             note="(12): det(zI − φ) at z = 1 from the eigenvalues vs the determinant")
    res.measure("φ_c(1) = det(I − A + B Kx)", det, relation="info")
    if not consistent.passed:
        res.verdict = ERROR
        res.reason = "det(I − φ) and the characteristic polynomial at z = 1 disagree numerically: cannot decide"
    elif m_dist.passed:
        res.verdict = CONFIRMED
        if not well:
            res.reason = (f"(12) holds (ρ(φ) < 1, nearest closed-loop pole at distance {dist1:.3g} from z = 1); "
                          f"numerically, I − φ has equilibrated condition number {ceq:.3g}, so the steady state (11) "
                          "and F of (14) are ill-determined in floating point for this model — a numerical caveat "
                          "of ours, not an erratum of the paper")
    else:
        res.verdict = REFUTED
        res.reason = "a closed-loop pole at z = 1 or an inconsistent characteristic polynomial"
    return res


def rosenbrock_rank_at_one(problem) -> tuple[int, np.ndarray]:
    """Rank of the Rosenbrock system matrix [[A − I, B], [C_r, 0]] at z = 1 (SVD, relative tolerance).

    Normal rank is n + min(r, m); a drop means an invariant zero of (A, B, C_r) at z = 1. State feedback
    does not move invariant zeros, so rank F = rank(Rosenbrock at 1) − n whenever I − φ is invertible.
    """
    n, m, r = problem.n, problem.m, problem.r
    Rb = np.block([[problem.A - np.eye(n), problem.B], [problem.Cr, np.zeros((r, m))]])
    s = np.linalg.svd(Rb, compute_uv=False)
    thresh = tol.RANK_RTOL * max(Rb.shape) * s[0]
    return int(np.count_nonzero(s > thresh)), s


@check("rank_F", claim="rank(F) = min(r, m) for F = C_r (I − A + B·Kx)^-1 B (Section IV, after (14)).",
       equations="(14)", needs="partial", kind="hypothesis")
def rank_F(variant, res, d):
    p = variant.problem
    if d.F is None:
        res.verdict = NOT_APPLICABLE
        res.reason = f"F of (14) cannot be formed: {d.error}"
        return res
    rank, s, thresh = d.rank_F()
    expected = min(p.r, p.m)
    m_rank = res.measure("rank(F)", rank, expected, ">=", note=f"expected min(r, m) = {expected}; singular-value "
                         f"threshold {thresh:.3g}")
    res.measure("σ_min(F) / (‖C_r‖·‖(I − φ)^-1 B‖)", s[-1] / d.F_scale, tol.RANK_RTOL * max(d.F.shape), ">",
                note="relative to the size F would have without cancellation")
    rk_rb, s_rb = rosenbrock_rank_at_one(p)
    res.measure("rank([[A − I, B], [C_r, 0]]) − n (independent)", rk_rb - p.n, relation="info",
                note="should equal rank F: an invariant zero at z = 1 lowers both")
    m_cons = res.measure("rank F − (rank Rosenbrock − n)", abs(rank - (rk_rb - p.n)), 0, "<=")
    res.details["singular_values_F"] = s.tolist()
    if m_cons.passed is False:
        res.verdict = ERROR
        res.reason = "rank F and the Rosenbrock rank test disagree: our analysis is inconsistent"
    elif m_rank.passed and res.all_passed():
        res.verdict = CONFIRMED
    else:
        res.verdict = REFUTED
        res.reason = (f"rank F = {rank} < min(r, m) = {expected} (σ(F) = {np.array2string(s, precision=3)}): "
                      "(A, B, C_r) has an invariant zero at z = 1 (the Rosenbrock matrix at z = 1 loses rank too), "
                      "so the claim rank F = min(r, m) is false in general")
    return res


@check("eq9_KQ_notation", claim="(9) as printed: K_Q = R^-1 Bᵀ [I + P B R^-1 Bᵀ]^-1 Q Cᵀ (C Cᵀ)^-1, with C the "
       "measured-output matrix of (1) (the finite-horizon (7) writes C_r).", equations="(1), (7), (9)",
       needs="partial", kind="notation")
def eq9_KQ_notation(variant, res, d):
    """A typo finding, model-independent: evidence on a model whose measured outputs C differ from the tracked
    C_r. Graded: the rows of C against the rows of C_r (K_Q r_(k+1) needs an m × r gain), and — when the shapes
    agree — the printed K_Q against the one with C_r."""
    p = variant.problem
    if p.C is None:
        res.verdict = NOT_APPLICABLE
        res.reason = "the model has no measured-output matrix C of (1): (9) as printed cannot be evaluated"
        return res
    pC = p.C.shape[0]
    m_rows = res.measure("|rows of C − rows of C_r| (K_Q r_(k+1) needs m × r)", abs(pC - p.r), 0, "<=",
                         note=f"C is {pC} × {p.n}, C_r is {p.r} × {p.n}: with C, K_Q is {p.m} × {pC}")
    if m_rows.passed and pC == p.r:
        G = p.C @ p.C.T
        cond = float(np.linalg.cond(G))
        m_cond = res.measure("1 / cond(C Cᵀ)", 1.0 / cond, 1 / tol.MAX_CONDITION, ">",
                             note="(C Cᵀ)^-1 of (9) must exist")
        if m_cond.passed:
            RB = np.linalg.solve(p.R + p.B.T @ d.P @ p.B, p.B.T)  # R^-1Bᵀ[I + PBR^-1Bᵀ]^-1, stable form
            KQ_C = RB @ p.Q @ p.C.T @ np.linalg.inv(G)
            KQ_Cr = RB @ p.Q @ p.Cr.T @ np.linalg.inv(p.Cr @ p.Cr.T)
            res.measure("‖K_Q(C) − K_Q(C_r)‖ / ‖K_Q(C_r)‖", tol.rel_diff(KQ_C, KQ_Cr), tol.FORMULA_RTOL,
                        note="(9) with C against (9) with C_r, both in the stable form (R + BᵀPB)^-1 Bᵀ")
    if res.all_passed():
        res.verdict = CONFIRMED
        res.reason = "on this model C and C_r give the same K_Q: the typo of (9) is harmless here"
    else:
        res.verdict = REFUTED
        res.reason = ("(9) must read C_r, not C: " + "; ".join(f"{m.name} = {m.value:.3g} (tolerance {m.relation} "
                                                            f"{m.tolerance:.3g})" for m in res.failed())
                      + " — a typo of the paper (model-independent), not a property of this model")
    return res

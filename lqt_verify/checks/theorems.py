"""Checks of Theorems 1–3 (Section V), the extrapolated law (17), ramp tracking and Table I (Section VI)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from .. import tolerances as tol
from ..costs import two_norm_trapezoid
from ..design import steady_state
from ..references import constant, ramp, step
from ..results import CONFIRMED, ERROR, NOT_APPLICABLE, REFUTED
from ..simulation import LAWS, simulate
from . import check
from ._common import tracker_or_na

#: the numbers of Table I of the paper (two norms by the trapezoid rule): (preview, extrapolation)
PAPER_TABLE_I = {
    "δpitch": (0.0934, 0.1277),
    "δroll": (3e-16, 3.93e-16),
    "δyaw": (4.1056, 4.1465),
    "δasc/desc": (0.7076, 0.7165),
    "u error": (0.0743, 0.0745),
    "v error": (1.12e-14, 1.12e-14),
    "z error": (0.0432, 0.0432),
    "ψ error": (0.0962, 0.0962),
}
_N_BATCHES = 20


def _verdict_from_measurements(res, fail_reason: str):
    res.verdict = CONFIRMED if res.all_passed() else REFUTED
    if res.verdict == REFUTED and not res.reason:
        res.reason = f"{fail_reason}: failed {[m.name for m in res.failed()]}"
    return res


def _convergence_rate(err: np.ndarray, hi: float = 1e-2, lo: float = 1e-9) -> float | None:
    """Geometric decay rate of ‖e_k‖, from a least-squares fit of log E_k over the stretch E_k/E_0 ∈ [lo, hi].

    E_k = max_{j ≥ k} ‖e_j‖ is the upper envelope: a complex pole pair makes ‖e_k‖ itself oscillate, so that
    a two-point estimate can land anywhere, while the envelope of ‖φ^k d‖ decays like ρ^k (Gelfand).
    """
    env = np.maximum.accumulate(np.asarray(err, dtype=float)[::-1])[::-1]
    if env[0] <= 0:
        return None
    rel = env / env[0]
    idx = np.nonzero((rel <= hi) & (rel >= lo))[0]
    if idx.size < 4:
        return None
    slope = np.polyfit(idx.astype(float), np.log(env[idx]), 1)[0]
    return float(np.exp(slope))


# ----------------------------------------------------------------------------- Theorem 1
@check("thm1_stability", claim="Theorem 1: for a finite constant reference, laws (15) and (17) give a bounded "
       "response that converges to x∞ = (I − φ)^-1 B M r∞, at the rate of ρ(φ).", equations="(18)–(21)",
       needs="tracker")
def thm1_stability(variant, res, tr):
    p = variant.problem
    K = variant.horizon
    r_inf = variant.r_const
    x_inf, _ = steady_state(tr, r_inf)
    ref = constant(K + 1, r_inf)
    rho = tr.certificates.spectral_radius
    # (19): x_k − x∞ = φ^k (x_0 − x∞) when r_k = r∞ for all k (the sum of the geometric series in closed form)
    d0 = variant.x0 - x_inf
    pred = np.empty((K + 1, p.n))
    pred[0] = d0
    for k in range(K):
        pred[k + 1] = tr.phi @ pred[k]
    transient = float(np.linalg.norm(pred[-1])) / tol.scale(x_inf, variant.x0)
    if transient > tol.STEADY_STATE_RTOL:
        res.reason = (f"horizon K = {K} too short to decide: the predicted transient ‖φ^K(x_0 − x∞)‖/scale = "
                      f"{transient:.3g} > {tol.STEADY_STATE_RTOL:g} (ρ(φ) = {rho:.6g}); give the model a longer horizon")
        return res  # verdict stays error: the check could not be completed
    for law in LAWS:
        traj = simulate(p, tr, ref, variant.x0, law=law)
        dev = traj.x - x_inf
        errn = np.linalg.norm(dev, axis=1)
        sc = tol.scale(x_inf, variant.x0)
        res.measure(f"[{law}] max_k ‖x_k − x∞ − φ^k(x_0 − x∞)‖ / scale", np.max(np.linalg.norm(dev - pred, axis=1)) / sc,
                    tol.STEADY_STATE_RTOL, note="(19)–(21) in closed form vs simulation")
        res.measure(f"[{law}] sup_k ‖x_k‖", float(np.max(np.linalg.norm(traj.x, axis=1))), relation="info",
                    note="bounded: graded through the closed form above, whose terms are bounded by ‖φ^k‖")
        res.measure(f"[{law}] ‖x_K − x∞‖ / scale at K = {K}", errn[-1] / sc, tol.STEADY_STATE_RTOL)
        rate = _convergence_rate(errn)
        if rate is not None:
            res.measure(f"[{law}] measured decay rate of ‖x_k − x∞‖", rate, rho + tol.RATE_SLACK * (1 - rho),
                        note=f"ρ(φ) = {rho:.6g}; tolerance ρ + {tol.RATE_SLACK}·(1 − ρ)")
        if law == "preview":
            res.details["plots"] = [{"title": "Theorem 1: ‖x_k − x∞‖ (preview law)", "kind": "semilogy",
                                     "x": list(range(K + 1)),
                                     "series": {"‖x_k − x∞‖": np.maximum(errn, 1e-300).tolist(),
                                                "ρ^k ‖x_0 − x∞‖": (errn[0] * rho ** np.arange(K + 1)).tolist()},
                                     "xlabel": "k", "ylabel": "norm"}]
    phin = np.linalg.matrix_power(tr.phi, p.n)
    res.measure("‖φ^n‖₂ (zero iff φ nilpotent, as the proof says)", float(np.linalg.norm(phin, 2)), relation="info",
                note="the proof calls φ nilpotent; what holds is ρ(φ) < 1 (see check phi_nilpotent)")
    return _verdict_from_measurements(res, "Theorem 1 failed")


@check("phi_nilpotent", claim="Proof of Theorem 1: φ = A − B·Kx 'is a nilpotent matrix' (φ^k = 0 for some k).",
       equations="(19)–(20)", needs="partial")
def phi_nilpotent(variant, res, d):
    """Nilpotent ⇔ every eigenvalue is 0. An eigenvalue λ with condition number κ (1/|yᴴx| for unit left/right
    eigenvectors) moves by at most ≈ κ·‖E‖ under the rounding perturbation E (‖E‖ ≲ n·eps·‖φ‖), so
    |λ| > κ·n·eps·‖φ‖ certifies a nonzero eigenvalue of φ itself. Conversely φ^n = 0 to round-off
    (relative to ‖φ‖^n, the error bound of the matrix power) is the evidence for nilpotency."""
    import scipy.linalg as sla

    n = variant.problem.n
    phi = d.phi
    nphi = float(np.linalg.norm(phi, 2))
    w, vl, vr = sla.eig(phi, left=True, right=True)
    i = int(np.argmax(np.abs(w)))
    yx = abs(np.vdot(vl[:, i], vr[:, i])) / (np.linalg.norm(vl[:, i]) * np.linalg.norm(vr[:, i]))
    kappa = 1.0 / yx if yx > 0 else np.inf
    bound = kappa * n * tol.EPS * nphi
    lam = float(np.abs(w[i]))
    res.measure("|λ_max(φ)| (largest eigenvalue modulus)", lam, bound, "<=",
                note=f"a nilpotent φ has only zero eigenvalues; perturbation bound κ·n·eps·‖φ‖ with κ = {kappa:.3g}")
    phin = np.linalg.matrix_power(phi, n)
    nrm = float(np.linalg.norm(phin, 2))
    res.measure("‖φ^n‖₂", nrm, tol.ROUNDOFF_RTOL * n * max(nphi, 1.0) ** n, "<=",
                note="a nilpotent n×n matrix has φ^n = 0; tolerance = round-off bound of the matrix power")
    certified_nonzero = lam > bound
    if not certified_nonzero and nrm <= tol.ROUNDOFF_RTOL * n * max(nphi, 1.0) ** n:
        res.verdict = CONFIRMED
        res.reason = "φ is nilpotent to working precision (a deadbeat closed loop)"
    elif certified_nonzero:
        res.verdict = REFUTED
        res.reason = (f"φ is not nilpotent: it has the eigenvalue |λ| = {lam:.4g} (certified: > {bound:.2g}) and "
                      f"‖φ^n‖ = {nrm:.3g}. The proof needs only ρ(φ) < 1 (φ^k → 0 as k → ∞), which holds; "
                      "'nilpotent' is a misnomer for 'convergent'.")
    else:
        res.verdict = ERROR
        res.reason = "nilpotency undecidable in floating point: no certified nonzero eigenvalue, φ^n not at round-off"
    return res


# ----------------------------------------------------------------------------- Theorem 2
@check("thm2_zero_error", claim="Theorem 2: for r ≤ m, laws (15) and (17) give zero steady-state error for a "
       "constant reference; for r > m the error is e∞ = (F(FᵀF)^-1Fᵀ − I) r∞ of (23).", equations="(22), (23)",
       needs="partial")
def thm2_zero_error(variant, res, d):
    p = variant.problem
    r_inf = variant.r_const
    if d.F is None:
        res.verdict = NOT_APPLICABLE
        res.reason = f"F of (14) cannot be formed: {d.error}"
        return res
    if d.tracker is None:
        # (14) has no solution. Every steady state of (10) has C_r x∞ = F·(something) ∈ range F.
        rank, s, thresh = d.rank_F()
        U = np.linalg.svd(d.F)[0][:, :rank]  # orthonormal basis of the numerical range of F
        dist = float(np.linalg.norm(r_inf - U @ (U.T @ r_inf)) / max(np.linalg.norm(r_inf), 1e-300))
        res.measure("σ_min(F) / (‖C_r‖·‖(I − φ)^-1 B‖)", s[-1] / d.F_scale, tol.RANK_RTOL * max(d.F.shape), ">")
        res.measure("distance of r∞ from range(F), relative", dist, tol.STEADY_STATE_RTOL,
                    note="any feedforward gives C_r x∞ = F M r∞ ∈ range(F): this is the smallest achievable error")
        if p.r <= p.m and dist > tol.STEADY_STATE_RTOL:
            res.verdict = REFUTED
            res.reason = (f"r = {p.r} ≤ m = {p.m}, but F is rank deficient (invariant zero at z = 1), so no gain K_S "
                          f"gives zero error: the best any feedforward can do leaves ‖e∞‖/‖r∞‖ = {dist:.3g} for "
                          f"r∞ = {np.array2string(r_inf, precision=3)}")
        else:
            res.verdict = NOT_APPLICABLE
            res.reason = f"{type(d.error).__name__}: {d.error}"
        return res
    tr = d.tracker
    K = variant.horizon
    ref = constant(K + 1, r_inf)
    sc = max(float(np.linalg.norm(r_inf)), np.finfo(float).tiny)
    x_inf, _ = steady_state(tr, r_inf)
    d_K = np.asarray(variant.x0 - x_inf, dtype=float)
    for _ in range(K):
        d_K = tr.phi @ d_K
    transient = float(np.linalg.norm(p.Cr @ d_K)) / sc
    if transient > tol.STEADY_STATE_RTOL:
        res.reason = (f"horizon K = {K} too short to decide: the predicted output transient ‖C_r φ^K(x_0 − x∞)‖/‖r∞‖ "
                      f"= {transient:.3g} > {tol.STEADY_STATE_RTOL:g}; give the model a longer horizon")
        return res  # verdict stays error
    F = tr.F
    if p.r <= p.m:
        res.measure("‖F M − I‖₂", float(np.linalg.norm(F @ tr.M - np.eye(p.r), 2)),
                    tol.FM_IDENTITY_RTOL * max(1.0, tr.certificates.cond_F), note="(22): FM = I for r ≤ m")
        e_pred = np.zeros(p.r)
    else:
        # (23) with an explicit normal-equation solve, independent of the lstsq used for M
        e_pred = F @ np.linalg.solve(F.T @ F, F.T @ r_inf) - r_inf
        res.measure("‖e∞ of (23)‖ / ‖r∞‖ (tracking impossible)", np.linalg.norm(e_pred) / sc, relation="info")
    for law in LAWS:
        traj = simulate(p, tr, ref, variant.x0, law=law)
        res.measure(f"[{law}] ‖e_K − e∞‖/‖r∞‖ at K = {K}", np.linalg.norm(traj.e[-1] - e_pred) / sc,
                    tol.STEADY_STATE_RTOL * max(1.0, tr.certificates.cond_F),
                    note="e∞ = 0 (r ≤ m) or (23) (r > m)")
    return _verdict_from_measurements(res, "Theorem 2 failed")


# ----------------------------------------------------------------------------- Theorem 3
def _eig_backward_error(M: np.ndarray, lams: np.ndarray) -> float:
    """max over λ of σ_min(λI − M)/‖M‖: how far each λ is from being an eigenvalue of M (backward error)."""
    n = M.shape[0]
    sc = max(float(np.linalg.norm(M, 2)), 1.0)
    return max(float(np.linalg.svd(lam * np.eye(n) - M, compute_uv=False)[-1]) / sc for lam in lams)


def _batch_t(x: np.ndarray, mean0: np.ndarray) -> np.ndarray:
    """Batch-means t statistic per column of x against the expected mean ``mean0``."""
    b = np.array_split(x, _N_BATCHES)
    means = np.array([bb.mean(axis=0) for bb in b])
    se = means.std(axis=0, ddof=1) / np.sqrt(_N_BATCHES)
    return (means.mean(axis=0) - mean0) / np.maximum(se, np.finfo(float).tiny)


@check("thm3_separation", claim="Theorem 3: with the estimator (24), eig(A_a) of (25) = eig(A − B·Kx) ∪ eig((I − L_o C)A); "
       "the estimation error depends on neither the reference nor the state; zero steady-state error remains; "
       "with noise the mean error behaves as without.", equations="(24), (25)")
def thm3_separation(variant, res):
    est = variant.estimator
    if est is None:
        res.verdict = NOT_APPLICABLE
        res.reason = "the variant has no measured outputs C / estimator (24)"
        return res
    tr = tracker_or_na(variant, res)
    if tr is None:
        return res
    p = variant.problem
    n = p.n
    A, B = p.A, p.B
    Ae = est.error_matrix(A)
    Aa = np.block([[tr.phi, -B @ tr.Kx], [np.zeros((n, n)), Ae]])
    predicted = np.concatenate([np.linalg.eigvals(tr.phi), np.linalg.eigvals(Ae)])
    actual = np.linalg.eigvals(Aa)
    be1 = _eig_backward_error(Aa, predicted)
    be2 = max(min(_eig_backward_error(tr.phi, [lam]), _eig_backward_error(Ae, [lam])) for lam in actual)
    res.measure("max σ_min(λI − A_a)/‖A_a‖ over λ ∈ eig(φ) ∪ eig((I − L_oC)A)", be1, relation="info",
                note="given the block-triangular A_a of (25) this is linear algebra; (25) itself is graded below "
                     "against the simulated closed loop")
    res.measure("max over λ ∈ eig(A_a) of the backward error w.r.t. φ or (I − L_oC)A", be2, relation="info")
    cost = np.abs(predicted[:, None] - actual[None, :])
    ri, ci = linear_sum_assignment(cost)
    res.measure("max |λ_pred − λ(A_a)| after optimal matching", float(cost[ri, ci].max()), relation="info",
                note="forward error; large only for defective eigenvalues")
    res.measure("ρ((I − L_oC)A)", est.spectral_radius(A), 1 - tol.STABILITY_MARGIN, "<")

    # (ii) the estimation error does not depend on the reference or the state (noise-free, two runs)
    K = variant.horizon
    rng = np.random.default_rng(12345)
    prior_err = 0.1 * rng.standard_normal(n) * max(1.0, float(np.linalg.norm(variant.x0)))
    ref_a = constant(K + 1, variant.r_const)
    ref_b = next(iter(variant.references.values()))[: K + 1] if variant.references else 2 * ref_a
    if ref_b.shape[0] < K + 1:
        ref_b = np.vstack([ref_b, np.repeat(ref_b[-1:], K + 1 - ref_b.shape[0], axis=0)])
    x0_b = variant.x0 + 0.5 * rng.standard_normal(n)
    ta = simulate(p, tr, ref_a, variant.x0, estimator=est, xhat0=variant.x0 + prior_err, noise=False)
    tb = simulate(p, tr, ref_b, x0_b, estimator=est, xhat0=x0_b + prior_err, noise=False)
    ea, eb = ta.estimation_error, tb.estimation_error
    # x^e = x̂ − x is a difference of quantities of size ~ (1 + ‖L_o‖‖C‖)·‖x‖: its round-off is relative to that
    gain = 1.0 + float(np.linalg.norm(est.L, 2) * np.linalg.norm(est.C, 2))
    sc = tol.scale(prior_err) + gain * float(max(np.max(np.linalg.norm(ta.x, axis=1)), np.max(np.linalg.norm(tb.x, axis=1))))
    res.measure("max_k ‖x^e_k(ref a, x0 a) − x^e_k(ref b, x0 b)‖ / D", float(np.max(np.linalg.norm(ea - eb, axis=1))) / sc,
                tol.STEADY_STATE_RTOL, note="(24): estimation error independent of reference and state; "
                "D = ‖x̄_0 − x_0‖ + (1 + ‖L_o‖‖C‖)·max‖x_k‖, the size of what x^e is computed from")
    # (25): the simulated pair (x_k, x^e_k) of the closed loop with the estimator (24) follows A_a plus the forcing
    ext = np.vstack([ref_b, ref_b[-1:]])
    forcing = np.hstack([(ext[1:K + 1] @ tr.KQ.T - ext[2:K + 2] @ tr.KS.T) @ B.T, np.zeros((K, n))])
    z = np.hstack([tb.x, eb])
    z_pred = z[:-1] @ Aa.T + forcing
    res.measure("max_k ‖[x; x^e]_{k+1} − A_a[x; x^e]_k − [B K_Q r_{k+1} − B K_S r_{k+2}; 0]‖ / D",
                float(np.max(np.linalg.norm(z_pred - z[1:], axis=1))) / sc, tol.STEADY_STATE_RTOL,
                note="(25) against the simulated closed loop with the estimator (reference b)")
    xe = np.empty_like(ea)
    xe[0] = ea[0]
    for k in range(K):
        xe[k + 1] = Ae @ xe[k]
    res.measure("max_k ‖x^e_k − ((I − L_oC)A)^k x^e_0‖ / D", float(np.max(np.linalg.norm(ea - xe, axis=1))) / sc,
                tol.STEADY_STATE_RTOL, note="(24) recursion")
    # (iii) zero steady-state error with the estimator (r ≤ m), (23) otherwise
    r_inf = variant.r_const
    e_pred = np.zeros(p.r) if p.r <= p.m else tr.F @ np.linalg.solve(tr.F.T @ tr.F, tr.F.T @ r_inf) - r_inf
    res.measure("‖e_K − e∞‖/‖r∞‖ with the estimator (noise-free)",
                float(np.linalg.norm(ta.e[-1] - e_pred)) / max(float(np.linalg.norm(r_inf)), 1e-300),
                tol.STEADY_STATE_RTOL * max(1.0, tr.certificates.cond_F))
    # (iv) with noise: same noise realisation, two references -> identical estimation error; mean error
    if est.W is not None or est.V is not None:
        Kn = max(4000, 4 * K)
        ref_na = constant(Kn + 1, r_inf)
        ref_nb = constant(Kn + 1, 2 * r_inf + 1.0)
        na = simulate(p, tr, ref_na, variant.x0, estimator=est, xhat0=variant.x0, noise=True, seed=7)
        nb = simulate(p, tr, ref_nb, x0_b, estimator=est, xhat0=x0_b, noise=True, seed=7)
        d = np.max(np.linalg.norm(na.estimation_error - nb.estimation_error, axis=1))
        res.measure("noisy: max_k ‖x^e_k(ref a) − x^e_k(ref b)‖ / max‖x^e‖ (same noise)",
                    float(d) / max(float(np.max(np.linalg.norm(na.estimation_error, axis=1))), 1e-300),
                    tol.STEADY_STATE_RTOL)
        tail = na.e[Kn // 4:]
        t = _batch_t(tail, e_pred)
        te = _batch_t(na.estimation_error[Kn // 4:], np.zeros(n))
        from scipy.stats import t as student_t

        # Bonferroni over every tested component, two-sided, _N_BATCHES − 1 degrees of freedom
        t_limit = float(student_t.ppf(1 - tol.MEAN_TEST_ALPHA / (2 * (t.size + te.size)), _N_BATCHES - 1))
        res.measure("noisy: max |batch-means t| of the tracking error vs e∞", float(np.max(np.abs(t))), t_limit,
                    note=f"{_N_BATCHES} batches over k ≥ K/4 (K = {Kn}); family-wise α = {tol.MEAN_TEST_ALPHA:g}")
        res.measure("noisy: max |batch-means t| of the estimation error vs 0", float(np.max(np.abs(te))), t_limit)
        res.details["noise_std_tracking_error"] = tail.std(axis=0).tolist()
    res.reason = ("checked for linear estimators of the form (24); 'any type of state estimator' (e.g. nonlinear) "
                  "is beyond what (25) shows and is not tested")
    ok = res.all_passed()
    res.verdict = CONFIRMED if ok else REFUTED
    if not ok:
        res.reason = "separation failed: " + ", ".join(m.name for m in res.failed())
    return res


# ------------------------------------------------------------------ extrapolation and ramps
@check("extrapolation_constant", claim="(15) and (17) coincide for constant references (and whenever "
       "r_{k+2} = 2r_{k+1} − r_k, e.g. exact ramps).", equations="(15), (17)", needs="tracker")
def extrapolation_constant(variant, res, tr):
    p = variant.problem
    K = variant.horizon
    cases = {"constant": constant(K + 1, variant.r_const), "exact ramp": ramp(K + 1, variant.r_const / max(K, 1))}
    for name, ref in cases.items():
        a = simulate(p, tr, ref, variant.x0, law="preview")
        b = simulate(p, tr, ref, variant.x0, law="extrapolation")
        # the preview law holds r_{K+1} := r_K, which breaks the ramp at the very last step: compare k < K − 1
        last = K - 1 if name == "exact ramp" else K
        sc = tol.scale(a.u[:last]) + tol.scale(tr.KQ @ ref[-1])
        res.measure(f"[{name}] max_k ‖u_k(15) − u_k(17)‖ / scale", float(np.max(np.abs(a.u[:last] - b.u[:last]))) / sc,
                    tol.LAW_COINCIDENCE_RTOL)
    return _verdict_from_measurements(res, "(15) and (17) differ")


def ramp_error_prediction(tracker, a, b) -> tuple[np.ndarray, np.ndarray]:
    """Asymptotic error of law (15) for the ramp r_k = a + b·k: e_k → E0 + E1·k.

    With x_k → α + βk: β = (I − φ)^-1 B M b and
    (I − φ)α = B M a + B (K_Q − 2K_S) b − β, so that
    e_k − [(FM − I)(a + b k) + F(K_Q − 2K_S) b − C_r (I − φ)^-2 B M b] → 0.
    For r ≤ m (FM = I) this is the constant e∞ = [2I − F K_Q − C_r (I − φ)^-2 B M] b.
    On an exact ramp (17) equals (15), so the same formula holds for (17).
    """
    p = tracker.problem
    Imp = np.eye(p.n) - tracker.phi
    FM = tracker.F @ tracker.M
    beta = np.linalg.solve(Imp, p.B @ (tracker.M @ b))
    e0 = (FM - np.eye(p.r)) @ a + tracker.F @ ((tracker.KQ - 2 * tracker.KS) @ b) - p.Cr @ np.linalg.solve(Imp, beta)
    e1 = (FM - np.eye(p.r)) @ b
    return e0, e1


@check("ramp_error", claim="Ramp references are 'well tracked' (Sections VI–VII), read as: zero asymptotic "
       "tracking error for r_k = a + b·k under (15) and (17).", equations="(15), (16), (17)", needs="tracker")
def ramp_error(variant, res, tr):
    p = variant.problem
    K = max(variant.horizon, 50)
    b = variant.r_const / max(K, 1)
    a = np.zeros(p.r)
    ref = ramp(K + 1, b)
    e0, e1 = ramp_error_prediction(tr, a, b)
    kk = np.arange(K + 1)
    pred = e0[None, :] + kk[:, None] * e1[None, :]
    slope = max(float(np.linalg.norm(b)), np.finfo(float).tiny)
    tail = slice(int(0.8 * K), K)  # skip the held last sample of the preview law
    decay = float(np.linalg.norm(np.linalg.matrix_power(tr.phi, int(0.8 * K)), 2))
    if decay > tol.RAMP_FIT_RTOL:
        res.reason = (f"horizon K = {K} too short to decide: the transient factor ‖φ^(0.8K)‖ = {decay:.3g} has not "
                      f"decayed below {tol.RAMP_FIT_RTOL:g} on the compared tail; give the model a longer horizon")
        return res  # verdict stays error
    for law in LAWS:
        traj = simulate(p, tr, ref, variant.x0, law=law)
        dev = np.max(np.linalg.norm(traj.e[tail] - pred[tail], axis=1)) / (slope * (1 + np.linalg.norm(pred[tail]) / slope / K))
        res.measure(f"[{law}] closed form vs simulation: max ‖e_k − (E0 + E1 k)‖ / ‖b‖ (tail)", float(dev),
                    tol.RAMP_FIT_RTOL, note="the derivation is checked, not assumed")
    e_inf = float(np.linalg.norm(e0)) / slope
    res.measure("‖e∞‖ / ‖slope b‖ per sample (ramp error gain)", e_inf, tol.RAMP_FIT_RTOL,
                note="zero would mean exact ramp tracking (zero to the accuracy of the fit above)")
    res.measure("‖E1‖ (error growth per sample) / ‖b‖", float(np.linalg.norm(e1)) / slope, relation="info")
    res.details["ramp_error_gain"] = (2 * np.eye(p.r) - tr.F @ tr.KQ
                                      - p.Cr @ np.linalg.solve(np.eye(p.n) - tr.phi,
                                                               np.linalg.solve(np.eye(p.n) - tr.phi, p.B @ tr.M))).tolist()
    formula_ok = all(m.passed for m in res.measurements[:len(LAWS)])
    if not formula_ok:
        res.verdict = ERROR
        res.reason = "the closed-form ramp error disagrees with simulation: our derivation is wrong"
    elif e_inf <= tol.RAMP_FIT_RTOL and float(np.linalg.norm(e1)) / slope <= tol.RAMP_FIT_RTOL:
        res.verdict = CONFIRMED
    else:
        res.verdict = REFUTED
        growth = float(np.linalg.norm(e1)) / slope
        kind = "grows without bound (r > m)" if growth > tol.RAMP_FIT_RTOL else "tends to a nonzero constant"
        res.reason = (f"the ramp tracking error {kind}: e∞ = {np.array2string(e0, precision=4)} for slope "
                      f"b = {np.array2string(b, precision=4)} per sample (‖e∞‖/‖b‖ = {e_inf:.4g} samples); "
                      "law (15)/(17) has no internal model of a ramp, so 'well tracked' means bounded, not zero, error")
    return res


# ---------------------------------------------------------------------------------- Table I
@check("table1", claim="Table I / Section VI (quadrotor): the roll command and v error are at round-off level; "
       "extrapolation (17) uses at least as much input energy as preview (15); the tracking errors of the two "
       "laws agree.", equations="(15), (17), Table I")
def table1(variant, res):
    if "paper" not in variant.references:
        res.verdict = NOT_APPLICABLE
        res.reason = "Table I belongs to the paper's quadrotor example; this variant has no 'paper' reference"
        return res
    tr = tracker_or_na(variant, res)
    if tr is None:
        return res
    p = variant.problem
    ref = variant.references["paper"]
    dt = p.dt or 1.0
    norms = {}
    trajs = {}
    for law in LAWS:
        tj = simulate(p, tr, ref, variant.x0, law=law)
        trajs[law] = tj
        norms[law] = (two_norm_trapezoid(tj.u, dt), two_norm_trapezoid(tj.e, dt))
    if p.m != 4 or p.r != 4:
        res.verdict = NOT_APPLICABLE
        res.reason = "Table I needs the quadrotor's 4 inputs and 4 tracked outputs"
        return res
    ours = {law: np.concatenate(norms[law]) for law in LAWS}  # [4 inputs, 4 errors], Table I order
    rows = [[nm, pp, pe, float(ours["preview"][i]), float(ours["extrapolation"][i])]
            for i, (nm, (pp, pe)) in enumerate(PAPER_TABLE_I.items())]
    res.details["tables"] = [{"title": "Table I: two norms (trapezoid rule) — paper vs this stand-in model",
                              "columns": ["signal", "paper (15)", "paper (17)", "ours (15)", "ours (17)"],
                              "rows": rows}]
    u_scale = float(np.max(norms["preview"][0]))
    e_ref_scale = float(two_norm_trapezoid(ref, dt).max())
    for law in LAWS:
        # the stand-in's v reference is 0 because Table I implies it, and the hover model decouples the lateral
        # channel: these two numbers are round-off by construction, so they are reported, not graded
        res.measure(f"[{law}] ‖δroll‖₂ / max input norm", norms[law][0][1] / u_scale, relation="info",
                    note="paper: 3e-16 (round-off); by construction here (v_ref ≡ 0, decoupled lateral channel)")
        res.measure(f"[{law}] ‖v error‖₂ / max reference norm", norms[law][1][1] / e_ref_scale, relation="info",
                    note="paper: 1.12e-14 (round-off); by construction here")
    energy = {law: float(np.sum(norms[law][0] ** 2)) for law in LAWS}
    res.measure("Σ‖u‖² (17) / Σ‖u‖² (15)", energy["extrapolation"] / energy["preview"], 1.0, ">=",
                note="paper: extrapolation uses 'a bit more control energy'")
    for j, lab in enumerate(["u error", "v error", "z error", "ψ error"]):
        if j == 1:
            continue  # round-off level on both sides: relative difference meaningless
        a, b = norms["preview"][1][j], norms["extrapolation"][1][j]
        res.measure(f"|Δ‖{lab}‖| / ‖{lab}‖ between (15) and (17)", abs(a - b) / max(a, b, 1e-300), tol.AGREE_RTOL,
                    note="paper: 'the same good tracking errors'")
    tj = trajs["extrapolation"]
    step = max(1, tj.x.shape[0] // 400)
    res.details["plots"] = [{"title": f"Tracked outputs under (17): {lab}", "kind": "line",
                             "x": tj.t[::step].tolist(),
                             "series": {"reference": tj.reference[::step, j].tolist(),
                                        "output": tj.y_r[::step, j].tolist()},
                             "xlabel": "t [s]", "ylabel": lab} for j, lab in enumerate(p.output_labels)]
    return _verdict_from_measurements(res, "a Table I claim does not hold on this model")


#: sample at which the test step of extrapolation_energy jumps from 0 to r∞
_STEP_AT = 10


@check("extrapolation_energy", claim="Section IV: for smooth references (17) tracks as well as (15) without "
       "significant increase in input energy; for step-like references the input energy increases significantly.",
       equations="(17)", needs="tracker")
def extrapolation_energy(variant, res, tr):
    """Smooth/step is decided by the measured extrapolation error of the reference (``qp.extrapolation_error``,
    the criterion of ``preview_optimality_gap``), not by its name; "significant" is
    :data:`~lqt_verify.tolerances.SIGNIFICANT_INCREASE`."""
    from ..qp import extrapolation_error

    p = variant.problem
    dt = p.dt or 1.0
    rows = []
    smooth_ok, step_ok, seen_smooth, seen_step = True, True, False, False
    K = variant.horizon
    refs = dict(variant.references)
    if not any(np.isfinite(e := extrapolation_error(r)) and e >= 0.5 for r in refs.values()):
        refs["step at k = %d" % _STEP_AT] = step(K + 1, variant.r_const, start=_STEP_AT)  # a step-like test signal
    limit = 1 + tol.SIGNIFICANT_INCREASE
    for name, ref in refs.items():
        xerr = extrapolation_error(ref)
        if not np.isfinite(xerr) or np.max(np.abs(ref - ref[0])) == 0:
            continue  # a constant reference: (15) = (17) (check extrapolation_constant)
        smooth = xerr <= tol.SMOOTH_EXTRAPOLATION_RTOL
        steplike = xerr >= 0.5  # a jump: the second difference is of the size of the reference's range
        if not (smooth or steplike):
            continue
        a = simulate(p, tr, ref, variant.x0, law="preview")
        b = simulate(p, tr, ref, variant.x0, law="extrapolation")
        ea = float(np.sum(two_norm_trapezoid(a.u, dt) ** 2))
        eb = float(np.sum(two_norm_trapezoid(b.u, dt) ** 2))
        na = float(np.linalg.norm(two_norm_trapezoid(a.e, dt)))
        nb = float(np.linalg.norm(two_norm_trapezoid(b.e, dt)))
        ratio = eb / max(ea, 1e-300)
        rows.append([name, "smooth" if smooth else "step-like", xerr, ea, eb, ratio, na, nb])
        if smooth:
            seen_smooth = True
            m1 = res.measure(f"[{name}] input energy (17)/(15)", ratio, limit,
                             note=f"smooth (extrapolation error {xerr:.2g}): no significant increase claimed")
            m2 = res.measure(f"[{name}] tracking-error norm (17)/(15)", nb / max(na, 1e-300), limit,
                             note="smooth: 'the same good tracking performance' claimed")
            smooth_ok &= bool(m1.passed) and bool(m2.passed)
        else:
            seen_step = True
            m = res.measure(f"[{name}] input energy (17)/(15)", ratio, limit, ">",
                            note=f"step-like (extrapolation error {xerr:.2g}): significant increase claimed")
            step_ok &= bool(m.passed)
    res.details["tables"] = [{"title": "Input energy Σ‖u‖² and error norms, (15) vs (17)",
                              "columns": ["reference", "kind", "extrapolation error", "energy (15)", "energy (17)",
                                          "ratio", "‖e‖ (15)", "‖e‖ (17)"],
                              "rows": rows}]
    if not (seen_smooth or seen_step):
        res.verdict = NOT_APPLICABLE
        res.reason = "the variant has no step or smooth reference to compare"
        return res
    if smooth_ok and step_ok:
        res.verdict = CONFIRMED
    else:
        res.verdict = REFUTED
        res.reason = ("on a smooth reference (17) needs significantly more input energy or tracks worse than (15)"
                      if not smooth_ok else
                      "a step reference does not increase the input energy significantly under (17)")
    return res

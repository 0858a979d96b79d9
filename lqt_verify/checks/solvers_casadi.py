"""Checks against the CasADi finite-horizon OCP (:mod:`lqt_verify.ocp`): the recursion (7) and the structure (6)/(7)."""

from __future__ import annotations

import numpy as np

from .. import tolerances as tol
from ..errors import SolverError
from ..finite_horizon import finite_horizon
from ..ocp import RICCATI_SOLVERS, available_solvers, solve_finite_horizon_ocp, structure_test
from ..references import sinusoid
from ..results import CONFIRMED, ERROR, NOT_APPLICABLE, REFUTED, CheckResult
from . import CHECKS, check

__all__ = ["fh_recursion_vs_casadi", "fh_structure_6", "pick_reference", "CHECK_HORIZON", "STRUCTURE_HORIZON"]

#: horizon cap of the solver comparison (keeps each check well below 1 s on a 10-state model)
CHECK_HORIZON = 150
#: horizon cap of the structure test (two solves)
STRUCTURE_HORIZON = 100


def _result(check_id: str) -> CheckResult:
    _, claim, eqs = CHECKS[check_id]
    return CheckResult(id=check_id, claim=claim, equations=eqs, verdict=ERROR)


def pick_reference(variant, horizon: int) -> tuple[str, np.ndarray]:
    """A time-varying reference of the variant, cut to ``horizon + 1`` rows (name, array).

    The first non-constant entry of ``variant.references``; if there is none, a sinusoid of amplitude
    max(|r∞|, 1) and period 40 samples (named ``"sinusoid (built)"``).
    """
    for name, ref in variant.references.items():
        ref = np.asarray(ref, float)[: horizon + 1]
        if ref.shape[0] >= 4 and np.ptp(ref, axis=0).max() > 0:
            return name, ref
    p = variant.problem
    amp = max(float(np.max(np.abs(variant.r_const))) if variant.r_const is not None else 0.0, 1.0)
    return "sinusoid (built)", sinusoid(horizon + 1, amp * np.ones(p.r), period=40, r=p.r)


#: a verdict needs at least this many solvers that succeeded (each independent of (7) and of each other)
MIN_AGREEING_SOLVERS = 2


def _solvers_for_check() -> list[str]:
    avail = available_solvers()
    riccati = [s for s in RICCATI_SOLVERS if s in avail]
    return [s for s in ("osqp",) if s in avail] + riccati + [s for s in ("ipopt",) if s in avail]


@check("fh_recursion_vs_casadi", claim="The finite-horizon recursion (7) gives the exact optimum of the cost (3) "
       "over N steps (checked against CasADi solvers: OSQP, HPIPM/FATROP, Ipopt).", equations="(3), (5), (7)")
def fh_recursion_vs_casadi(variant) -> CheckResult:
    res = _result("fh_recursion_vs_casadi")
    p = variant.problem
    solvers = _solvers_for_check()
    if not solvers:
        res.verdict = NOT_APPLICABLE
        res.reason = "no CasADi solver plugin loads in this installation"
        return res
    ref_name, ref = pick_reference(variant, CHECK_HORIZON)
    N = ref.shape[0] - 1
    fh = finite_horizon(p, ref, variant.x0)
    u_scale = max(float(np.max(np.abs(fh.u))), np.finfo(float).tiny)
    rows, failed = [], []
    for s in solvers:
        try:
            sol = solve_finite_horizon_ocp(p, ref, variant.x0, solver=s)
        except SolverError as exc:
            failed.append(f"{s}: {exc}")
            rows.append([s, False, exc.status, None, None, None, None, None])
            continue
        du = float(np.max(np.abs(sol.u - fh.u))) / u_scale
        dj = abs(sol.cost - fh.cost) / max(abs(fh.cost), np.finfo(float).tiny)
        res.measure(f"{s}: max|Δu| / max|u|", du, sol.tolerance,
                    note=f"N = {N}, reference '{ref_name}'; status {sol.return_status!r}")
        res.measure(f"{s}: |J_ocp − J_(7)| / J_(7)", dj, sol.tolerance)
        res.measure(f"{s}: primal residual (ours)", sol.primal_residual, tol.OCP_PRIMAL_RTOL)
        rows.append([s, sol.success, str(sol.return_status), sol.iterations, sol.solve_time, du, sol.tolerance, dj])
    res.details["tables"] = [{
        "title": f"recursion (7) vs CasADi OCP of (3), N = {N}, reference '{ref_name}', J_(7) = {fh.cost:.10g}",
        "columns": ["solver", "success", "status", "iterations", "time [s]", "max|Δu| rel", "tol",
                    "cost rel diff"],
        "rows": rows}]
    n_ok = len(solvers) - len(failed)
    res.measure("independent solvers that solved the OCP", n_ok, MIN_AGREEING_SOLVERS, ">=",
                note="a solver failure is not evidence against (7); too few successes leave the check unable to decide")
    if n_ok < MIN_AGREEING_SOLVERS:
        res.verdict = ERROR
        res.reason = "solver failure: " + "; ".join(failed)
        return res
    ok = all(m.passed for m in res.measurements if m.passed is not None)
    res.verdict = CONFIRMED if ok else REFUTED
    worst = max((m for m in res.measurements if "Δu" in m.name), key=lambda m: m.value / m.tolerance)
    res.reason = (f"all {n_ok} solvers that succeeded agree with (7); worst {worst.name} = {worst.value:.2e} "
                  f"(tolerance {worst.tolerance:.0e})" if ok else
                  f"a solver's optimum differs from (7) beyond its tolerance: {worst.name} = {worst.value:.2e}")
    if failed:
        res.reason += "; solvers that failed on this model (reported, not counted): " + "; ".join(failed)
    return res


@check("fh_structure_6", claim="The finite-horizon optimal input has the form u_k = −K_{x_k} x_k + K_{Q_k} r_{k+1} "
       "− K_{S_k} r_{k+2} with reference-independent gains, i.e. it depends on the reference only through "
       "r_{k+1} and r_{k+2}.", equations="(6), (7)")
def fh_structure_6(variant) -> CheckResult:
    res = _result("fh_structure_6")
    p = variant.problem
    avail = available_solvers()
    order = [s for s in ("hpipm", "fatrop", "ipopt", "osqp") if s in avail]
    if not order:
        res.verdict = NOT_APPLICABLE
        res.reason = "no CasADi solver plugin loads in this installation"
        return res
    ref_name, ra = pick_reference(variant, STRUCTURE_HORIZON)
    N = ra.shape[0] - 1
    delta = max(float(np.max(np.abs(ra))), 1.0)
    failures: list[str] = []
    for solver in order:  # the first solver that solves every test is used; failures are reported
        results = []
        try:
            for k in sorted({0, N // 4}):
                rb = ra.copy()
                rb[k + 3:] += delta  # equal up to k + 2, shifted by δ afterwards
                results.append(structure_test(p, ra, rb, variant.x0, k=k, solver=solver))
            break
        except SolverError as exc:
            failures.append(f"{solver}: {exc}")
    else:
        res.verdict = ERROR
        res.reason = "every solver failed in the structure test: " + "; ".join(failures)
        return res
    if failures:
        res.details["solver_failures"] = failures
    rows = []
    for st in results:
        k = st.k
        res.measure(f"k = {k}: ‖Δu_k − (−K_xk Δx_k)‖∞ / max|u| (claim: 0)", st.violation, st.tolerance,
                    note=f"references equal up to index {k + 2}, +{delta:g} from index {st.first_difference}; "
                         f"solver {solver}")
        res.measure(f"k = {k}: ‖Δu_k(OCP) − Δu_k predicted by (7)‖∞ / max|u|", st.prediction_error, st.tolerance,
                    note="(7): Δu_k = −K_xk Δx_k + RB_k (SR^a_{k+1} − SR^b_{k+1})")
        rows.append([k, np.abs(st.du_ocp).max(), np.abs(st.claim_du).max(), np.abs(st.predicted_du).max(),
                     np.abs(st.feedforward_du).max(), st.violation, st.prediction_error, st.tolerance])
    res.details["tables"] = [{
        "title": f"structure test of (6)/(7), reference '{ref_name}' (N = {N}) vs the same shifted by {delta:g} "
                 f"after k + 2; solver {solver}",
        "columns": ["k", "max|Δu_k| OCP", "max|Δu_k| allowed by claim", "max|Δu_k| predicted by (7)",
                    "max|RB_k ΔSR_{k+1}|", "violation rel", "(7) prediction error rel", "tol"],
        "rows": rows}]
    refuted = [st for st in results if st.refuted]
    explained = all(st.prediction_error <= st.tolerance for st in results)
    if refuted:
        res.verdict = REFUTED
        st = refuted[0]
        res.reason = (f"two references equal up to r_{st.k + 2} give optimal inputs differing at k = {st.k} by "
                      f"{np.abs(st.du_ocp - st.claim_du).max():.3g} beyond −K_xk Δx_k (relative {st.violation:.2e} "
                      f"> tolerance {st.tolerance:.0e}); "
                      + ("the difference is exactly the time-varying feed-forward RB_k ΔSR_{k+1} of (7) "
                         f"(prediction error {st.prediction_error:.1e}): SR_{{k+1}} carries all later references, "
                         "so no reference-independent K_Sk exists" if explained else
                         "the OCP difference does not match (7)'s prediction either (see table)"))
    else:
        res.verdict = CONFIRMED
        res.reason = (f"(max|u| = {results[0].u_scale:.3g}) the optimal u_k did not change when references after k + 2 changed (violation "
                      + ", ".join(f"{st.violation:.1e}" for st in results) + ")"
                      + (f"; solvers that failed first: {failures}" if failures else ""))
    return res

"""Checks against the CasADi finite-horizon OCP (:mod:`lqt_verify.solvers.ocp`): the recursion (7) and the structure (6)/(7)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .. import tolerances as tol
from ..errors import SolverError
from ..finite_horizon import finite_horizon
from ..solvers.ocp import RICCATI_SOLVERS, available_solvers, solve_finite_horizon_ocp, structure_test
from ..references import sinusoid
from ..results import CONFIRMED, ERROR, NOT_APPLICABLE, REFUTED, CheckResult
from .registry import check

__all__ = ["fh_recursion_vs_casadi", "fh_structure_6", "pick_reference", "check_solvers", "compare_with_recursion",
           "recursion_verdict",
           "structure_verdict", "SolverComparison", "RecursionComparison", "CHECK_HORIZON", "STRUCTURE_HORIZON",
           "MIN_AGREEING_SOLVERS"]

#: horizon cap of the solver comparison (keeps each check well below 1 s on a 10-state model)
CHECK_HORIZON = 150
#: horizon cap of the structure test (two solves)
STRUCTURE_HORIZON = 100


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


def check_solvers() -> list[str]:
    """The CasADi solvers the check :func:`fh_recursion_vs_casadi` uses, in the order they are run: OSQP,
    the Riccati-structured plugins, Ipopt (those of them that load here)."""
    avail = available_solvers()
    riccati = [s for s in RICCATI_SOLVERS if s in avail]
    return [s for s in ("osqp",) if s in avail] + riccati + [s for s in ("ipopt",) if s in avail]



@dataclass(frozen=True)
class SolverComparison:
    """One solver's optimum of (3) against the recursion (7)."""

    solver: str
    du: float
    """max|u_solver − u_(7)| / max|u_(7)|"""
    dj: float
    """|J_solver − J_(7)| / |J_(7)|"""
    tolerance: float
    """the solver's relative tolerance (:func:`lqt_verify.solvers.ocp.solver_tolerance`)"""

    @property
    def agrees(self) -> bool:
        return bool(self.du <= self.tolerance and self.dj <= self.tolerance)


@dataclass(frozen=True)
class PairComparison:
    """Two solvers' optima against each other, on the scales of :class:`SolverComparison`."""

    a: str
    b: str
    du: float
    """max|u_a − u_b| / max|u_(7)|"""
    dj: float
    """|J_a − J_b| / |J_(7)|"""
    tolerance: float
    """tol_a + tol_b: if each solver is within its tolerance of the true optimum, their difference is within the
    sum (triangle inequality), so two accurate solvers never fail this test"""

    @property
    def agrees(self) -> bool:
        return bool(self.du <= self.tolerance and self.dj <= self.tolerance)


@dataclass(eq=False)
class RecursionComparison:
    """Outcome of :func:`compare_with_recursion`."""

    N: int
    fh: object
    """the :class:`lqt_verify.finite_horizon.FiniteHorizonSolution` of (7)"""
    u_scale: float
    solutions: dict
    """solver -> :class:`lqt_verify.solvers.ocp.OCPResult` of the solvers that succeeded"""
    failed: dict
    """solver -> the :class:`SolverError` of the solvers that failed"""
    per_solver: list
    """:class:`SolverComparison` of each successful solver"""
    pairs: list
    """:class:`PairComparison` of each pair of successful solvers"""
    verdict: str
    reason: str


def recursion_verdict(n_solutions: int, per, pairs, failed_txt: str = "", *,
                      min_solvers: int = MIN_AGREEING_SOLVERS) -> tuple[str, str]:
    """(verdict, reason) on (7) from the per-solver and pairwise comparisons (the rules of
    :func:`compare_with_recursion`). Called by the check with comparisons rebuilt from its graded measurements,
    so the verdict is a function of the numbers it reports."""
    if n_solutions < max(int(min_solvers), 1):
        verdict, reason = ERROR, (f"only {n_solutions} solver(s) succeeded (at least {max(int(min_solvers), 1)} "
                                  f"needed); solver failure: {failed_txt}")
    else:
        worst = max(per, key=lambda c: max(c.du, c.dj) / c.tolerance)
        if pairs:
            worst_pair = max(pairs, key=lambda c: max(c.du, c.dj) / c.tolerance)
            pair_txt = (f"worst pair {worst_pair.a}/{worst_pair.b}: max|Δu| {worst_pair.du:.2e}, "
                        f"cost {worst_pair.dj:.2e} (tolerance {worst_pair.tolerance:.0e})")
        if all(c.agrees for c in per):
            verdict = CONFIRMED
            who = f"the only solver that succeeded ({worst.solver}) agrees" if n_solutions == 1 else \
                f"all {n_solutions} solvers that succeeded agree"
            reason = (f"{who} with (7); worst {worst.solver}: max|Δu| / max|u| "
                      f"= {worst.du:.2e}, cost {worst.dj:.2e} (tolerance {worst.tolerance:.0e})")
        elif n_solutions < 2:
            verdict = ERROR
            reason = (f"the only solver {worst.solver} differs from (7): max|Δu| / max|u| = {worst.du:.2e}, cost "
                      f"{worst.dj:.2e} (tolerance {worst.tolerance:.0e}); one solver cannot tell its own inaccuracy "
                      "from a wrong (7)")
        elif all(c.agrees for c in pairs) and not any(c.agrees for c in per):
            verdict = REFUTED
            best = min(per, key=lambda c: max(c.du, c.dj) / c.tolerance)
            reason = (f"all {n_solutions} solvers that succeeded agree with each other ({pair_txt}) and every one "
                      f"differs from (7): closest {best.solver} max|Δu| / max|u| = {best.du:.2e}, cost {best.dj:.2e} "
                      f"(tolerance {best.tolerance:.0e})")
        elif not all(c.agrees for c in pairs):
            verdict = ERROR
            bad = [c.solver for c in per if not c.agrees]
            reason = (f"the solvers disagree among themselves ({pair_txt}): a solver that reported success is "
                      f"inaccurate, which is no evidence about (7); solvers off (7): {', '.join(bad)} (worst "
                      f"{worst.solver}: max|Δu| {worst.du:.2e}, cost {worst.dj:.2e}, tolerance {worst.tolerance:.0e})")
        else:
            verdict = ERROR
            good = [c.solver for c in per if c.agrees]
            bad = [c.solver for c in per if not c.agrees]
            reason = (f"inconclusive: the solvers agree with each other ({pair_txt}) but {', '.join(good)} agree(s) "
                      f"with (7) and {', '.join(bad)} do(es) not (worst {worst.solver}: max|Δu| {worst.du:.2e}, "
                      f"cost {worst.dj:.2e}, tolerance {worst.tolerance:.0e})")
        if failed_txt:
            reason += "; solvers that failed on this model (reported, not counted): " + failed_txt
    return verdict, reason


def compare_with_recursion(problem, reference, x0, *, solvers=None,
                           min_solvers: int = MIN_AGREEING_SOLVERS) -> RecursionComparison:
    """Solve the OCP (3) with several CasADi solvers and judge the recursion (7) by them.

    Parameters
    ----------
    problem : TrackingProblem
    reference : ndarray, shape (N + 1, r)
    x0 : ndarray, shape (n,)
    solvers : sequence of str, optional
        Default :func:`check_solvers`.
    min_solvers : int, optional
        Successful solvers needed for any verdict (default :data:`MIN_AGREEING_SOLVERS`; the proof script lowers
        it to 1 when a single solver is asked for). A refutation always needs at least two.

    Returns
    -------
    RecursionComparison
        ``verdict`` is

        * ``error`` when fewer than ``min_solvers`` solvers succeed (a solver failure is no evidence
          about (7));
        * ``confirmed`` when every successful solver agrees with (7) within its tolerance (u and cost (3));
        * ``refuted`` only when the successful solvers agree with *each other* (:class:`PairComparison`) and
          *every one* of them disagrees with (7): at least two independent solvers then point at one optimum
          that is not (7)'s;
        * ``error`` otherwise: the solvers disagree among themselves (one of them is inaccurate although it
          reported success, e.g. ADMM), or some agree with (7) and others do not — no verdict on (7) either way.
    """
    solvers = list(check_solvers() if solvers is None else solvers)
    fh = finite_horizon(problem, reference, x0)
    N = int(np.asarray(reference).shape[0] - 1)
    u_scale = max(float(np.max(np.abs(fh.u))), np.finfo(float).tiny)
    j_scale = max(abs(fh.cost), np.finfo(float).tiny)
    sols, failed, per = {}, {}, []
    for s in solvers:
        try:
            sol = solve_finite_horizon_ocp(problem, reference, x0, solver=s)
        except SolverError as exc:
            failed[s] = exc
            continue
        sols[s] = sol
        per.append(SolverComparison(s, float(np.max(np.abs(sol.u - fh.u))) / u_scale,
                                    abs(sol.cost - fh.cost) / j_scale, sol.tolerance))
    pairs = [PairComparison(a, b, float(np.max(np.abs(sols[a].u - sols[b].u))) / u_scale,
                            abs(sols[a].cost - sols[b].cost) / j_scale, sols[a].tolerance + sols[b].tolerance)
             for i, a in enumerate(sols) for b in list(sols)[i + 1:]]
    failed_txt = "; ".join(f"{s}: {e}" for s, e in failed.items())
    verdict, reason = recursion_verdict(len(sols), per, pairs, failed_txt, min_solvers=min_solvers)
    return RecursionComparison(N=N, fh=fh, u_scale=u_scale, solutions=sols, failed=failed, per_solver=per,
                               pairs=pairs, verdict=verdict, reason=reason)


@check("fh_recursion_vs_casadi", claim="The finite-horizon recursion (7) gives the exact optimum of the cost (3) "
       "over N steps (checked against CasADi solvers: OSQP, HPIPM/FATROP, Ipopt).", equations="(3), (5), (7)",
       kind="theorem")
def fh_recursion_vs_casadi(variant, res) -> CheckResult:
    p = variant.problem
    solvers = check_solvers()
    if not solvers:
        res.verdict = NOT_APPLICABLE
        res.reason = "no CasADi solver plugin loads in this installation"
        return res
    ref_name, ref = pick_reference(variant, CHECK_HORIZON)
    cmp_ = compare_with_recursion(p, ref, variant.x0, solvers=solvers)
    N, fh = cmp_.N, cmp_.fh
    rows = []
    for s in solvers:
        if s in cmp_.failed:
            rows.append([s, False, cmp_.failed[s].status, None, None, None, None, None])
            continue
        sol = cmp_.solutions[s]
        c = next(c for c in cmp_.per_solver if c.solver == s)
        res.measure(f"{s}: max|Δu| / max|u|", c.du, c.tolerance,
                    note=f"N = {N}, reference '{ref_name}'; status {sol.return_status!r}")
        res.measure(f"{s}: |J_ocp − J_(7)| / J_(7)", c.dj, c.tolerance)
        res.measure(f"{s}: primal residual (ours)", sol.primal_residual, tol.OCP_PRIMAL_RTOL, "info",
                    note="reported only: solve_finite_horizon_ocp already raises SolverError (counted as a "
                         "solver failure) when this exceeds the tolerance, so a returned solution always meets it")
        rows.append([s, sol.success, str(sol.return_status), sol.iterations, sol.solve_time, c.du, c.tolerance, c.dj])
    # the solvers against each other decide only when some solver is off (7): when every solver agrees with (7)
    # within its tolerance, each pair agrees within the sum by the triangle inequality — information, not evidence
    all_agree = all(m.passed for m in res.measurements if m.passed is not None)
    pair_rel = "info" if all_agree else "<="
    pair_note = ("not graded: every solver agrees with (7), so each pair agrees within tol_a + tol_b (triangle "
                 "inequality)" if all_agree else "the solvers against each other; tolerance = sum of theirs")
    for c in cmp_.pairs:
        res.measure(f"{c.a} vs {c.b}: max|Δu| / max|u|", c.du, c.tolerance, pair_rel, note=pair_note)
        res.measure(f"{c.a} vs {c.b}: |ΔJ| / J_(7)", c.dj, c.tolerance, pair_rel)
    res.details["tables"] = [{
        "title": f"recursion (7) vs CasADi OCP of (3), N = {N}, reference '{ref_name}', J_(7) = {fh.cost:.10g}",
        "columns": ["solver", "success", "status", "iterations", "time [s]", "max|Δu| rel", "tol",
                    "cost rel diff"],
        "rows": rows}]
    if cmp_.pairs:
        res.details["tables"].append({
            "title": "the successful solvers against each other (a refutation of (7) needs them to agree)",
            "columns": ["solver a", "solver b", "max|u_a − u_b| rel", "|J_a − J_b| rel", "tol_a + tol_b", "agree"],
            "rows": [[c.a, c.b, c.du, c.dj, c.tolerance, c.agrees] for c in cmp_.pairs]})
    m_n = res.measure("independent solvers that solved the OCP", len(cmp_.solutions), MIN_AGREEING_SOLVERS, ">=",
                      note="a solver failure is not evidence against (7); too few successes leave the check unable "
                           "to decide")
    # the verdict from the reported (graded) numbers: comparisons rebuilt from the measurements
    mv = {m.name: m.value for m in res.measurements}
    per = [SolverComparison(c.solver, mv[f"{c.solver}: max|Δu| / max|u|"], mv[f"{c.solver}: |J_ocp − J_(7)| / J_(7)"],
                            c.tolerance) for c in cmp_.per_solver]
    pairs = [PairComparison(c.a, c.b, mv[f"{c.a} vs {c.b}: max|Δu| / max|u|"], mv[f"{c.a} vs {c.b}: |ΔJ| / J_(7)"],
                            c.tolerance) for c in cmp_.pairs]
    n_ok = len(cmp_.solutions) if m_n.passed else 0
    failed_txt = "; ".join(f"{s}: {e}" for s, e in cmp_.failed.items())
    res.verdict, res.reason = recursion_verdict(n_ok, per, pairs, failed_txt)
    return res


def structure_verdict(results) -> tuple[str, str]:
    """Verdict on the claim of (6)/(7) from :class:`lqt_verify.solvers.ocp.StructureTestResult` objects.

    ``refuted`` when some test violates the claim beyond the solver tolerance *and* every difference is the one (7)
    predicts (``prediction_error`` within tolerance: the solver and (7) agree, so the violation is not a solver
    inaccuracy); ``confirmed`` when no test violates the claim and (7) predicts every difference (no graded number
    failed); ``error`` otherwise — the OCP solver and (7) disagree, so the numbers cannot be trusted either way.
    """
    results = list(results)
    refuted = [st for st in results if st.refuted]
    unexplained = [st for st in results if not st.prediction_error <= st.tolerance]
    if unexplained:
        st = unexplained[0]
        return ERROR, (f"the OCP solver {st.solver} and the recursion (7) disagree on u_k^a − u_k^b at k = {st.k}: "
                       f"prediction error {st.prediction_error:.2e} > tolerance {st.tolerance:.0e} (claim violation "
                       f"{st.violation:.2e}); with solver and (7) inconsistent, the structure test cannot decide")
    if refuted:
        st = refuted[0]
        return REFUTED, (f"two references equal up to r_{st.k + 2} give optimal inputs differing at k = {st.k} by "
                         f"{np.abs(st.du_ocp - st.claim_du).max():.3g} beyond −K_xk Δx_k (relative {st.violation:.2e} "
                         f"> tolerance {st.tolerance:.0e}); the difference is exactly the time-varying feed-forward "
                         f"RB_k ΔSR_{{k+1}} of (7) (prediction error {st.prediction_error:.1e}): SR_{{k+1}} carries all "
                         "later references, so no reference-independent K_Sk exists")
    return CONFIRMED, (f"(max|u| = {results[0].u_scale:.3g}) the optimal u_k did not change when references after "
                       "k + 2 changed (violation " + ", ".join(f"{st.violation:.1e}" for st in results)
                       + "), as (7) predicts")


@check("fh_structure_6", claim="The finite-horizon optimal input has the form u_k = −K_{x_k} x_k + K_{Q_k} r_{k+1} "
       "− K_{S_k} r_{k+2} with reference-independent gains, i.e. it depends on the reference only through "
       "r_{k+1} and r_{k+2}.", equations="(6), (7)", kind="notation")
def fh_structure_6(variant, res) -> CheckResult:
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
    graded = []  # the structure tests as the check reports them: the verdict is a function of these numbers
    for st in results:
        k = st.k
        m_v = res.measure(f"k = {k}: ‖Δu_k − (−K_xk Δx_k)‖∞ / max|u| (claim: 0)", st.violation, st.tolerance,
                          note=f"references equal up to index {k + 2}, +{delta:g} from index {st.first_difference}; "
                               f"solver {solver}")
        m_p = res.measure(f"k = {k}: ‖Δu_k(OCP) − Δu_k predicted by (7)‖∞ / max|u|", st.prediction_error,
                          st.tolerance, note="(7): Δu_k = −K_xk Δx_k + RB_k (SR^a_{k+1} − SR^b_{k+1})")
        graded.append(dataclasses.replace(st, violation=m_v.value, prediction_error=m_p.value,
                                          refuted=m_v.passed is False))
        rows.append([k, np.abs(st.du_ocp).max(), np.abs(st.claim_du).max(), np.abs(st.predicted_du).max(),
                     np.abs(st.feedforward_du).max(), st.violation, st.prediction_error, st.tolerance])
    res.details["tables"] = [{
        "title": f"structure test of (6)/(7), reference '{ref_name}' (N = {N}) vs the same shifted by {delta:g} "
                 f"after k + 2; solver {solver}",
        "columns": ["k", "max|Δu_k| OCP", "max|Δu_k| allowed by claim", "max|Δu_k| predicted by (7)",
                    "max|RB_k ΔSR_{k+1}|", "violation rel", "(7) prediction error rel", "tol"],
        "rows": rows}]
    res.verdict, res.reason = structure_verdict(graded)
    if failures:
        res.reason += f"; solvers that failed first: {failures}"
    return res

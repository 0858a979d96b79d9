"""Theorem 2 (asymptotically zero tracking error), walked through (22)–(23).

Run:  python proofs/thm2_zero_error.py --model quadrotor
      python proofs/thm2_zero_error.py --model cartpole-underactuated     (r > m: error (23))
      python proofs/thm2_zero_error.py --model washout-zero-at-1          (rank F < min(r, m))
"""

from __future__ import annotations

import sys

import numpy as np

from lqt_verify import simulate
from lqt_verify import tolerances as tol
from lqt_verify.checks._common import partial_design
from lqt_verify.proofsteps import ProofPrinter, load_variant_arg, model_argument_parser
from lqt_verify.references import constant


def main(argv=None) -> int:
    args = model_argument_parser(__doc__).parse_args(argv)
    var = load_variant_arg(args.model)
    p = var.problem
    pr = ProofPrinter(f"Theorem 2 on '{var.name}' (r={p.r}, m={p.m}, case {p.case})",
                      "Laws (15) and (17) give asymptotically zero tracking error for constant references if "
                      "r ≤ m; for r > m the error is (23).")
    d = partial_design(p)
    r_inf = var.r_const
    if d.F is None:
        return pr.verdict("not-applicable", f"F of (14) cannot be formed: {d.error}")
    rank, s, thresh = d.rank_F()
    pr.step("rank F = min(r, m) (needed for M with FM = I)", min(p.r, p.m), rank, abs(min(p.r, p.m) - rank), 0)
    if d.tracker is None:
        U = np.linalg.svd(d.F)[0][:, :rank]
        dist = float(np.linalg.norm(r_inf - U @ (U.T @ r_inf)) / np.linalg.norm(r_inf))
        held = pr.step("(22) e∞ = FMr∞ − r∞ can vanish only if r∞ ∈ range F: distance of r∞ from range F",
                       0.0, dist, dist, tol.STEADY_STATE_RTOL)
        if p.r <= p.m and not held:
            return pr.verdict("refuted", f"r ≤ m but F is rank deficient ({d.error}); no K_S can give zero error.")
        return pr.verdict("not-applicable", f"the tracker does not exist: {d.error}")
    tr = d.tracker
    K = var.horizon
    ref = constant(K + 1, r_inf)
    F, M = tr.F, tr.M
    if p.r <= p.m:
        FM = F @ M
        pr.step("(22) F M = I", np.eye(p.r), FM, float(np.linalg.norm(FM - np.eye(p.r), 2)),
                tol.FM_IDENTITY_RTOL * max(1.0, tr.certificates.cond_F))
        e_pred = np.zeros(p.r)
    else:
        e_pred = (F @ np.linalg.solve(F.T @ F, F.T) - np.eye(p.r)) @ r_inf
        pr.step("(23) e∞ = (F(FᵀF)^-1Fᵀ − I) r∞ is nonzero (tracking impossible)", e_pred, None, None, None)
    for law in ("preview", "extrapolation"):
        t = simulate(p, tr, ref, var.x0, law=law)
        pr.step(f"simulated e_K under ({'15' if law == 'preview' else '17'}) at K = {K} vs e∞",
                e_pred, t.e[-1], float(np.linalg.norm(t.e[-1] - e_pred)),
                tol.STEADY_STATE_RTOL * max(1.0, tr.certificates.cond_F) * max(1.0, float(np.linalg.norm(r_inf))))
    return pr.verdict("confirmed" if pr.failed == 0 else "refuted")


if __name__ == "__main__":
    sys.exit(main())

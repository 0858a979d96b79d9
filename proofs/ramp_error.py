"""Ramp tracking ('ramp-type reference signals are well tracked', Sections VI–VII).

For r_k = a + b·k the closed loop (16) has x_k → α + βk with β = (I − φ)^-1 B M b and
(I − φ)α = BMa + B(K_Q − 2K_S)b − β, hence for r ≤ m the error tends to the constant
e∞ = [2I − F K_Q − C_r (I − φ)^-2 B M] b — in general nonzero. On an exact ramp (17) equals (15).

Run:  python proofs/ramp_error.py --model quadrotor
"""

from __future__ import annotations

import sys

import numpy as np

from lqt_verify import design, simulate
from lqt_verify import tolerances as tol
from lqt_verify.checks.theorems import ramp_error_prediction
from lqt_verify.proofsteps import ProofPrinter, load_variant_arg, model_argument_parser
from lqt_verify.references import ramp


def main(argv=None) -> int:
    args = model_argument_parser(__doc__).parse_args(argv)
    var = load_variant_arg(args.model)
    p = var.problem
    pr = ProofPrinter(f"Ramp error on '{var.name}'", "Ramp references are tracked with zero asymptotic error.")
    tr = design(p)
    K = max(var.horizon, 50)
    b = var.r_const / K
    e0, e1 = ramp_error_prediction(tr, np.zeros(p.r), b)
    ref = ramp(K + 1, b)
    derivation_ok = True
    for law in ("preview", "extrapolation"):
        t = simulate(p, tr, ref, var.x0, law=law)
        k = K - 2
        pred = e0 + k * e1
        derivation_ok &= bool(pr.step(f"closed-form e_k vs simulated e_k at k = {k}, law ({'15' if law == 'preview' else '17'})",
                                      pred, t.e[k], float(np.linalg.norm(pred - t.e[k])),
                                      tol.STEADY_STATE_RTOL * 1e2 * np.linalg.norm(b)))
    if not derivation_ok:
        return pr.verdict("error", "the closed-form ramp error disagrees with simulation: the derivation is wrong")
    gain = np.linalg.norm(e0) / np.linalg.norm(b)
    zero = pr.step("‖e∞‖/‖b‖ (samples of lag): zero iff ramps are tracked exactly", 0.0, gain, gain,
                   tol.STEADY_STATE_RTOL * 1e2)
    if zero:
        return pr.verdict("confirmed", "the asymptotic ramp error is zero on this model")
    return pr.verdict("refuted", f"e∞ = {np.array2string(e0, precision=4)} for slope {np.array2string(b, precision=4)} "
                      "per sample: bounded but not zero — 'well tracked' cannot mean zero error.")


if __name__ == "__main__":
    sys.exit(main())

"""The claim of Section IV that the centralized cost (8) is finite along law (15) (for r ≤ m).

Along (15) with a constant reference the state converges geometrically to x∞ of (21), so the summand
ℓ_k = ½(ȳ_kᵀQ1ȳ_k + e_kᵀQ2e_k + u_kᵀRu_k − ȳ∞ᵀQ1ȳ∞ − u∞ᵀRu∞) of (8) tends to ½e∞ᵀQ2e∞. The sum is finite iff
that limit is zero (e∞ = 0, Theorem 2), and then the rest of the sum after step K is bounded by the geometric
tail |ℓ_K|·ρ/(1 − ρ). For r > m the paper calls the problem unsolvable (e∞ ≠ 0 by (23)): not-applicable.
Whether (15) also *minimizes* (8) is proofs/literal_cost_8.py.

Run:  python proofs/literal_cost_8_finite.py --model quadruple-tank
"""

from __future__ import annotations

import sys

from lqt_verify.checks import run_check
from lqt_verify.outputs.proofsteps import ProofPrinter, load_variant_arg, model_argument_parser


def main(argv=None) -> int:
    args = model_argument_parser(__doc__, default_model="quadruple-tank").parse_args(argv)
    var = load_variant_arg(args.model)
    p = var.problem
    res = run_check("literal_cost_8_finite", var)
    pr = ProofPrinter(f"(8) finite along (15) on '{var.name}' (n={p.n}, m={p.m}, r={p.r})", res.claim)
    pr.note("The summand of (8) along (15), simulated until ρ(φ)^K is far below round-off (no QP needed):")
    for m in res.measurements:
        pr.step(f"{m.name}  [{m.note}]" if m.note else m.name, None, m.value, m.value, m.tolerance, holds=m.passed)
    return pr.verdict(res.verdict, res.reason)


if __name__ == "__main__":
    sys.exit(main())

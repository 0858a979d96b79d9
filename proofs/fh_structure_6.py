"""Is the finite-horizon optimal input of the form (6)/(7) with reference-independent gains?

    python proofs/fh_structure_6.py --model quadrotor --horizon 100 --k 0 --solver hpipm

Claim (Section III, after (6), last line of (7)):
    u_k = −K_{x_k} x_k + K_{Q_k} r_{k+1} − K_{S_k} r_{k+2},
with gains that do not depend on the reference. Then u_k would depend on the reference only through r_{k+1} and
r_{k+2}: two references equal up to index k + 2 would give u_k^a − u_k^b = −K_{x_k}(x_k^a − x_k^b) (zero for k = 0).

The recursion (7) itself says
    SR_N = Q x̃_N,   SR_k = Q x̃_k + (A − B K_{x_k})ᵀ SR_{k+1},   u_k = −K_{x_k} x_k + RB_k SR_{k+1},
so SR_{k+1} = Q x̃_{k+1} + Φ_{k+1}ᵀ Q x̃_{k+2} + Φ_{k+1}ᵀ Φ_{k+2}ᵀ Q x̃_{k+3} + … carries ALL later references, and
    u_k^a − u_k^b = −K_{x_k}(x_k^a − x_k^b) + RB_k (SR_{k+1}^a − SR_{k+1}^b).

This script solves the OCP (3) for both references with a CasADi solver (independent of (7)) and prints the numbers.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from lqt_verify.checks.solvers_casadi import pick_reference
from lqt_verify.ocp import SOLVERS, available_solvers, structure_test
from lqt_verify.variants import get_variant, variant_names


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default="double-integrator", help=f"one of {variant_names()}")
    ap.add_argument("--horizon", type=int, default=100)
    ap.add_argument("--k", type=int, default=0)
    ap.add_argument("--solver", default="hpipm", choices=SOLVERS)
    ap.add_argument("--delta", type=float, default=None, help="shift of the reference after k + 2 (default max|r|, >= 1)")
    args = ap.parse_args(argv)
    if args.solver not in available_solvers():
        print(f"solver {args.solver} does not load here; available: {available_solvers()}")
        return 2
    v = get_variant(args.model)
    p = v.problem
    ref_name, ra = pick_reference(v, args.horizon)
    N = ra.shape[0] - 1
    k = args.k
    delta = args.delta if args.delta is not None else max(float(np.max(np.abs(ra))), 1.0)
    rb = ra.copy()
    rb[k + 3:] += delta
    print(f"model {v.name} (n={p.n}, m={p.m}, r={p.r}), N = {N}, k = {k}, solver casadi-{args.solver}")
    print(f"reference a: '{ref_name}'; reference b: a for indices 0 … {k + 2}, a + {delta:g} from index {k + 3}")
    print(__doc__.split("This script")[0].split("\n", 3)[3].rstrip() + "\n")
    st = structure_test(p, ra, rb, v.x0, k=k, solver=args.solver)
    fmt = lambda a: np.array2string(np.asarray(a), precision=6, max_line_width=120)  # noqa: E731
    print(f"\n{'quantity':58s} value")
    print(f"{'u_k^a − u_k^b (OCP solver)':58s} {fmt(st.du_ocp)}")
    print(f"{'u_k^a − u_k^b (recursion (7))':58s} {fmt(st.du_recursion)}")
    print(f"{'allowed by the claim: −K_xk (x_k^a − x_k^b)':58s} {fmt(st.claim_du)}")
    print(f"{'predicted by (7): −K_xk Δx_k + RB_k ΔSR_(k+1)':58s} {fmt(st.predicted_du)}")
    print(f"{'of which RB_k (SR^a_(k+1) − SR^b_(k+1))':58s} {fmt(st.feedforward_du)}")
    print(f"\n{'measure (relative to max|u| = %.4g)' % st.u_scale:58s} {'value':>10s} {'tolerance':>10s}  verdict")
    print(f"{'violation of the claim ‖Δu_k − (−K_xk Δx_k)‖∞':58s} {st.violation:10.3e} {st.tolerance:10.1e}  "
          f"{'claim REFUTED' if st.refuted else 'claim holds'}")
    print(f"{'error of the (7) prediction ‖Δu_k(OCP) − predicted‖∞':58s} {st.prediction_error:10.3e} "
          f"{st.tolerance:10.1e}  {'(7) explains it' if st.prediction_error <= st.tolerance else 'NOT explained'}")
    for tag, o in (("a", st.ocp_a), ("b", st.ocp_b)):
        print(f"solver ({tag}): success={o.success} status={o.return_status!r} iterations={o.iterations} "
              f"time={o.solve_time:.4f} s primal residual={o.primal_residual:.1e}")
    print("\nresult: " + ("the optimal u_k depends on references beyond r_(k+2): the reference-independent "
                          "form (6)/(7) with K_Sk does not exist; the time-varying feed-forward RB_k SR_(k+1) "
                          "is the exact law." if st.refuted else
                          "no dependence on references beyond r_(k+2) was found for this model."))
    return 0


if __name__ == "__main__":
    sys.exit(main())

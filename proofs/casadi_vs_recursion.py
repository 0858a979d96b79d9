"""The finite-horizon recursion (7) against a CasADi solver of the OCP (3).

    python proofs/casadi_vs_recursion.py --solver hpipm --model quadrotor --horizon 150

Prints, per quantity, the formula value (recursion (7)), the solver value, their difference, the tolerance and
the verdict, then the solver statistics. All logic lives in lqt_verify.ocp.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from lqt_verify.checks.solvers_casadi import pick_reference
from lqt_verify.finite_horizon import finite_horizon
from lqt_verify.ocp import SOLVERS, available_solvers, solve_finite_horizon_ocp
from lqt_verify.tolerances import OCP_PRIMAL_RTOL
from lqt_verify.variants import get_variant, variant_names


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--solver", default="hpipm", choices=SOLVERS)
    ap.add_argument("--model", default="double-integrator", help=f"one of {variant_names()}")
    ap.add_argument("--horizon", type=int, default=150, help="N (the reference is cut to N + 1 samples)")
    args = ap.parse_args(argv)
    if args.solver not in available_solvers():
        print(f"solver {args.solver} does not load here; available: {available_solvers()}")
        return 2
    v = get_variant(args.model)
    p = v.problem
    ref_name, ref = pick_reference(v, args.horizon)
    N = ref.shape[0] - 1
    fh = finite_horizon(p, ref, v.x0)
    sol = solve_finite_horizon_ocp(p, ref, v.x0, solver=args.solver)
    u_scale = float(np.max(np.abs(fh.u)))
    rows = [
        ("max|u| (scale)", u_scale, float(np.max(np.abs(sol.u))), None, None),
        ("max|Δu| / max|u|", 0.0, None, float(np.max(np.abs(sol.u - fh.u))) / u_scale, sol.tolerance),
        ("max|Δx| / max|x|", 0.0, None, float(np.max(np.abs(sol.x - fh.x))) / float(np.max(np.abs(fh.x))),
         sol.tolerance),
        ("cost (3), rel. diff", fh.cost, sol.cost, abs(sol.cost - fh.cost) / abs(fh.cost), sol.tolerance),
        ("solver objective, rel. diff", fh.cost, sol.solver_objective,
         abs(sol.solver_objective - fh.cost) / abs(fh.cost), sol.tolerance),
        ("primal residual (ours)", 0.0, sol.primal_residual, sol.primal_residual, OCP_PRIMAL_RTOL),
    ]
    print(f"model {v.name} (n={p.n}, m={p.m}, r={p.r}, case {p.case}), N = {N}, reference '{ref_name}', "
          f"solver casadi-{args.solver}")
    print(f"{'quantity':30s} {'formula (7)':>16s} {'solver':>16s} {'difference':>12s} {'tolerance':>10s}  verdict")
    ok_all = True
    for name, f, s, d, t in rows:
        fs = f"{f:16.10g}" if f is not None else " " * 16
        ss = f"{s:16.10g}" if s is not None else " " * 16
        ds = f"{d:12.3e}" if d is not None else " " * 12
        ts = f"{t:10.1e}" if t is not None else " " * 10
        verdict = "" if d is None else ("agree" if d <= t else "DISAGREE")
        ok_all &= d is None or d <= t
        print(f"{name:30s} {fs} {ss} {ds} {ts}  {verdict}")
    print(f"\nsolver statistics: success={sol.success} return_status={sol.return_status!r} "
          f"iterations={sol.iterations} solve_time={sol.solve_time:.4f} s")
    print(f"  stats: {sol.stats}")
    print("\nverdict: the recursion (7) is the optimum of (3)" if ok_all else "\nverdict: DISAGREEMENT")
    return 0 if ok_all else 1


if __name__ == "__main__":
    sys.exit(main())

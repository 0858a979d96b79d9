"""Table I of the paper (two norms of commands and errors) beside our quadrotor stand-in.

Run:  python proofs/table1.py
"""

from __future__ import annotations

import sys

from lqt_verify.checks import run_check
from lqt_verify.outputs.proofsteps import ProofPrinter, fmt, load_variant_arg, model_argument_parser


def main(argv=None) -> int:
    args = model_argument_parser(__doc__).parse_args(argv)
    var = load_variant_arg(args.model)
    res = run_check("table1", var)
    pr = ProofPrinter(f"Table I on '{var.name}'", res.claim)
    for tab in res.details.get("tables", []):
        print(tab["title"])
        print("  " + " | ".join(f"{c:>14}" for c in tab["columns"]))
        for row in tab["rows"]:
            print("  " + " | ".join(f"{fmt(c):>14}" for c in row))
    print()
    for m in res.measurements:
        pr.step(m.name, m.value, None, m.value, m.tolerance, holds=m.passed)
    pr.note("The paper's matrices are not public: our numbers come from a stand-in model (see the variant's "
            "description). A stand-in can neither refute nor confirm the paper's own simulation, so the verdict on "
            "Table I is not-reproducible; the stand-in's numbers are information beside the paper's.")
    return pr.verdict(res.verdict, res.reason)


if __name__ == "__main__":
    sys.exit(main())

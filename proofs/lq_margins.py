"""Whether the continuous-time LQR margins (gain margin [½, ∞), phase margin ≥ 60° per input channel) hold for
the discrete-time LQ loop L(z) = Kx(zI − A)⁻¹B, with the disk margin min_ω σ_min(I + L(e^{jωT})).

Independent computations: the gain interval of each channel from closed-loop eigenvalues on a gain grid; the
phase margin from python-control's ``stability_margins``; σ_min(I + L) on a 20000-point grid of python-control's
frequency response against the refined minimum and the analytic bound √(λmin(R)/λmax(R + BᵀPB)).

Run:  python proofs/lq_margins.py --model quadrotor
"""

from __future__ import annotations

import sys
import warnings

import numpy as np

from lqt_verify import robustness as rb
from lqt_verify.design import regulator
from lqt_verify.errors import NumericalError
from lqt_verify.outputs.proofsteps import ProofPrinter, load_variant_arg, model_argument_parser


def main(argv=None) -> int:
    import control

    args = model_argument_parser(__doc__, default_model="quadrotor").parse_args(argv)
    var = load_variant_arg(args.model)
    p = var.problem
    pr = ProofPrinter(f"LQ margins on '{var.name}'",
                      "the continuous-time LQR guarantees (GM [1/2, inf), PM >= 60 deg per input channel) hold "
                      "for this discrete-time LQ loop (the claim is ours: discrete-time LQR does not guarantee "
                      "them).")
    try:
        reg = regulator(p)
    except NumericalError as exc:
        return pr.verdict("error", f"no LQ regulator: {exc}")
    mg = rb.margins(p, reg.Kx, reg.P)
    A, B, Kx = p.A, p.B, reg.Kx
    fails = []
    for i in range(p.m):
        def rho(k):
            D = np.ones(p.m)
            D[i] = k
            return rb.spectral_radius(A - B @ (D[:, None] * Kx))
        grid = np.geomspace(1e-3, 1e6, 2000)
        stable = np.array([rho(k) < 1 for k in grid])
        up = grid[(grid > 1) & ~stable]
        k_hi = float(up.min()) if up.size else float("inf")
        down = grid[(grid < 1) & ~stable]
        k_lo = float(down.max()) if down.size else 0.0
        pr.step(f"[u{i + 1}] upward gain margin: bisection vs first unstable point of a 2000-point gain grid",
                mg.gm_high[i], k_hi, abs(mg.gm_high[i] - k_hi) if np.isfinite(k_hi) else None,
                None)
        pr.step(f"[u{i + 1}] downward gain margin: bisection vs grid", mg.gm_low[i], k_lo, None, None)
        o = [j for j in range(p.m) if j != i]
        Ai = A - B[:, o] @ Kx[o] if o else A
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            gm, pm, *_ = control.stability_margins(control.ss(Ai, B[:, [i]], Kx[[i]], np.zeros((1, 1)), p.dt))
        pr.step(f"[u{i + 1}] phase margin [deg] (python-control)", mg.pm_deg[i], pm, None, None)
        if mg.gm_low[i] > 0.5:
            fails.append(f"u{i + 1} k_min = {mg.gm_low[i]:.3g}")
        if np.isfinite(mg.gm_high[i]):
            fails.append(f"u{i + 1} k_max = {mg.gm_high[i]:.3g}")
        if np.isfinite(mg.pm_deg[i]) and mg.pm_deg[i] < 60:
            fails.append(f"u{i + 1} PM = {mg.pm_deg[i]:.3g} deg")
    L = control.ss(A, B, Kx, np.zeros((p.m, p.m)), p.dt)
    w = (np.arange(20000) + 0.5) * np.pi / 20000 / (p.dt or 1.0)
    resp = np.asarray(control.frequency_response(L, w).complex).reshape(p.m, p.m, -1)
    smin = np.linalg.svd(np.eye(p.m)[None] + np.moveaxis(resp, -1, 0), compute_uv=False)[:, -1]
    pr.step("disk margin α = min σ_min(I + L): refined minimum vs 20000-point python-control grid",
            mg.disk_alpha, float(smin.min()), float(abs(mg.disk_alpha - smin.min())), 1e-3 * smin.min())
    pr.step("analytic bound √(λmin(R)/λmax(R + BᵀPB)) ≤ α", mg.alpha_bound, mg.disk_alpha, None, None,
            holds=bool(mg.alpha_bound <= mg.disk_alpha * (1 + 1e-9)))
    pr.step("return-difference identity (I + L)ᴴ(R + BᵀPB)(I + L) = R + GᴴQG (relative residual)",
            mg.identity_residual, 0.0, mg.identity_residual, 1e-9)
    if fails:
        return pr.verdict("refuted", "the continuous-time margins do not carry over: " + ", ".join(fails)
                          + f"; disk margin α = {mg.disk_alpha:.3g} (CT LQR: >= 1)")
    return pr.verdict("confirmed", "every channel keeps GM [1/2, inf) and PM >= 60 deg")


if __name__ == "__main__":
    sys.exit(main())

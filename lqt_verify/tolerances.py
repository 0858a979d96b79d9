"""Every numerical tolerance of lqt_verify, in one place.

All tolerances are *relative*: a quantity is compared with a norm-based scale of
the data it was computed from. Helpers at the bottom build those scales so that
checks, tests and reports use the same definition.
"""

from __future__ import annotations

import numpy as np

EPS = float(np.finfo(float).eps)

# --- input validation ---------------------------------------------------------------
#: relative symmetry test ‖M − Mᵀ‖₁ <= SYMMETRY_RTOL·‖M‖₁ (scipy uses 100·eps in solve_discrete_are)
SYMMETRY_RTOL = 100 * EPS
#: eigenvalues >= −PSD_RTOL·‖M‖₂ count as non-negative
PSD_RTOL = 1e-10
#: singular values <= RANK_RTOL·σ_max·max(shape) count as zero (numpy.matrix_rank convention scaled up)
RANK_RTOL = 1e-10
#: a mode with | |λ| − 1 | <= UNIT_CIRCLE_ATOL is on the unit circle
UNIT_CIRCLE_ATOL = 1e-8
#: PBH rank test: σ_min([λI − A, B]) <= PBH_RTOL·‖[A, B]‖ means rank deficient
PBH_RTOL = 1e-9
#: a condition number above this is treated as singular ("near-singular matrix is an error")
MAX_CONDITION = 1e12

# --- certificates of the design ------------------------------------------------------
#: relative DARE residual ‖res‖_F / (‖Q‖ + ‖AᵀPA‖ + ‖P‖) accepted as solved
DARE_RESIDUAL_RTOL = 1e-9
#: closed loop counted as stable when ρ(A − B Kx) <= 1 − STABILITY_MARGIN
STABILITY_MARGIN = 1e-9
#: ‖F M − I‖ relative tolerance for zero steady-state error
FM_IDENTITY_RTOL = 1e-9

# --- comparisons -----------------------------------------------------------------------
#: closed form vs closed form (different algebraic forms of the same quantity)
FORMULA_RTOL = 1e-9
#: closed form vs dense least-squares / brute force solve
DENSE_RTOL = 1e-9
#: closed form vs interior-point QP (Clarabel default tol_gap_rel 1e-8)
QP_RTOL = 1e-6
#: simulated steady state vs analytic steady state
STEADY_STATE_RTOL = 1e-8
#: a quantity "at round-off level": ‖value‖ <= ROUNDOFF_RTOL·scale
ROUNDOFF_RTOL = 1e-10

# --- literal centralized cost (8) and preview optimality (lqt_verify.qp) ------------------
#: least-squares residual of [q; s] against the row space of [A − I, B], relative to
#: ‖Q‖(‖x∞‖ + ‖x̃∞‖) + ‖R‖‖u∞‖. A dense lstsq of a well-conditioned (n + m) × n system is
#: accurate to ~cond·eps; 1e-8 admits cond up to ~1e7 and is still far below any g that
#: changes the verdict (a relative g of 1e-8 gives a per-step gain of order 1e-16·scale).
ROWSPACE_RTOL = 1e-8
#: measured slope of J_c(N) vs N against the slope predicted by the best steady state,
#: relative to |predicted| + (cost tolerance)/ΔN. The transient parts of J_c(N) converge
#: geometrically (turnpike), so at N = 400…800 the slope is exact to far better than 1e-4.
SLOPE_RTOL = 1e-4
#: a reference counts as "smooth" (Section VI) when the one-step linear-extrapolation error
#: max‖r_{k+2} − 2r_{k+1} + r_k‖ of (17) is at most this fraction of its range max‖r_k − r_0‖
#: (a step: 1; a ramp held after 50 samples: 0.02; a sinusoid of period 100 samples: 0.004)
SMOOTH_EXTRAPOLATION_RTOL = 0.05
#: "(17) gives the same good tracking performance as (15)" (Section VI), read as: cost (5) of
#: law (17) at most 10 % above that of law (15). Fixed before any run, not fitted to results.
EXTRAPOLATION_COST_FACTOR = 1.10


def scale(*arrays) -> float:
    """Sum of 2-norms of the given arrays, floored at the smallest normal float.

    Used as the denominator of every relative tolerance.
    """
    s = 0.0
    for a in arrays:
        a = np.asarray(a, dtype=float)
        if a.size:
            s += float(np.linalg.norm(a, 2 if a.ndim == 2 else None))
    return max(s, np.finfo(float).tiny)


def rel_diff(a, b) -> float:
    """‖a − b‖ / max(‖a‖, ‖b‖, tiny) (Frobenius / 2-norm of the flattened arrays)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    den = max(float(np.linalg.norm(a)), float(np.linalg.norm(b)), np.finfo(float).tiny)
    return float(np.linalg.norm(a - b)) / den

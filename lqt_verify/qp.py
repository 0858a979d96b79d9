"""The cvxpy + Clarabel QPs under the module name of earlier releases.

The QP families now live in :mod:`lqt_verify.solvers` (one module per family:
:mod:`~lqt_verify.solvers.centered`, :mod:`~lqt_verify.solvers.literal`,
:mod:`~lqt_verify.solvers.preview`); this module re-exports their public names so that
``from lqt_verify import qp; qp.centered_qp(...)`` keeps working.
"""

from .references import extrapolation_error
from .solvers import (
    BACKEND,
    CenteredAgreement,
    LiteralCondition,
    LiteralLadder,
    PreviewGap,
    QPResult,
    centered_agreement,
    centered_cost,
    centered_qp,
    clear_cache,
    full_preview_qp,
    literal_cost_condition,
    literal_cost_ladder,
    literal_cost_qp,
    optimality_gap,
    primal_residual,
)

__all__ = ["BACKEND", "QPResult", "CenteredAgreement", "LiteralCondition", "LiteralLadder", "PreviewGap",
           "centered_qp", "centered_cost", "centered_agreement", "literal_cost_qp", "literal_cost_condition",
           "literal_cost_ladder", "full_preview_qp", "optimality_gap", "extrapolation_error", "clear_cache",
           "primal_residual"]

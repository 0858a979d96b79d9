"""Helpers shared by the check modules."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..design import Tracker, _closed_loop_at_one, _rank_F, design, solve_dare, state_feedback_gain
from ..errors import NumericalError
from ..results import ERROR, NOT_APPLICABLE, CheckResult
from . import CHECKS

__all__ = ["new_result", "PartialDesign", "partial_design", "partial_design_or_error", "tracker_or_na"]


def new_result(check_id: str) -> CheckResult:
    """A result for ``check_id`` with the registered claim/equations; verdict to be set by the check."""
    _, claim, eqs = CHECKS[check_id]
    return CheckResult(id=check_id, claim=claim, equations=eqs, verdict=ERROR)


@dataclass(frozen=True, eq=False)
class PartialDesign:
    """P, Kx, F of a problem computed step by step, so that checks can inspect F even when (14) fails."""

    P: np.ndarray
    Kx: np.ndarray
    phi: np.ndarray
    F: np.ndarray | None
    """None when I − φ is numerically singular (then ``error`` says so)"""
    F_scale: float
    """‖C_r‖·‖(I − φ)^-1 B‖: the size F would have without cancellation (reference of the rank test)"""
    tracker: Tracker | None
    error: Exception | None

    def rank_F(self) -> tuple[int, np.ndarray, float]:
        """(rank, singular values, threshold) of F, with the same test as :func:`lqt_verify.design.design`."""
        return _rank_F(self.F, self.F_scale)


def partial_design(problem) -> PartialDesign:
    P = solve_dare(problem.A, problem.B, problem.Q, problem.R)
    Kx = state_feedback_gain(problem.A, problem.B, problem.R, P)
    phi = problem.A - problem.B @ Kx
    try:
        X = np.linalg.solve(_closed_loop_at_one(problem, Kx), problem.B)
    except NumericalError as exc:  # (12) numerically violated: F of (14) cannot be formed
        return PartialDesign(P=P, Kx=Kx, phi=phi, F=None, F_scale=float("nan"), tracker=None, error=exc)
    F = problem.Cr @ X
    F_scale = float(np.linalg.norm(problem.Cr, 2) * np.linalg.norm(X, 2))
    try:
        tr, err = design(problem), None
    except NumericalError as exc:
        tr, err = None, exc
    return PartialDesign(P=P, Kx=Kx, phi=phi, F=F, F_scale=F_scale, tracker=tr, error=err)


def partial_design_or_error(problem, res: CheckResult) -> PartialDesign | None:
    """:func:`partial_design`, or None after writing the numerical failure (the DARE) into ``res.reason``
    (the verdict stays ``error``: the check could not run)."""
    try:
        return partial_design(problem)
    except NumericalError as exc:
        res.reason = f"{type(exc).__name__}: {exc}"
        return None


def tracker_or_na(variant, res: CheckResult) -> Tracker | None:
    """``design(problem)``, or None after marking ``res`` not-applicable with the reason."""
    try:
        return design(variant.problem)
    except NumericalError as exc:
        res.verdict = NOT_APPLICABLE
        res.reason = (f"the tracker of (9)/(14) does not exist for this model: {type(exc).__name__}: {exc}")
        return None

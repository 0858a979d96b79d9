"""Helpers shared by the check modules."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..design import Regulator, Tracker
from ..errors import NumericalError
from ..results import NOT_APPLICABLE, CheckResult

__all__ = ["PartialDesign", "partial_design", "partial_design_or_error", "tracker_or_na"]


@dataclass(frozen=True, eq=False)
class PartialDesign:
    """The regulator stage (P, Kx, φ, F) with the tracker of (14) or its error, so that checks can inspect
    F even when (14) fails. Built from one :class:`~lqt_verify.evaluation.Evaluation` (nothing recomputed)."""

    regulator: Regulator
    tracker: Tracker | None
    error: Exception | None
    """why there is no tracker (rank-deficient F, singular I − φ), else None"""

    @property
    def P(self) -> np.ndarray:
        return self.regulator.P

    @property
    def Kx(self) -> np.ndarray:
        return self.regulator.Kx

    @property
    def phi(self) -> np.ndarray:
        return self.regulator.phi

    @property
    def F(self) -> np.ndarray | None:
        """None when I − φ is numerically singular (then ``error`` says so)"""
        return self.regulator.F

    @property
    def F_scale(self) -> float:
        """‖|C_r|·|(I − φ)^-1|·|B|‖₂ (entrywise absolute values, :attr:`lqt_verify.design.Regulator.F_scale`): the size
        F would have without cancellation (reference of the rank test); invariant under a change of state units"""
        return self.regulator.F_scale

    def rank_F(self) -> tuple[int, np.ndarray, float]:
        """(rank, singular values, threshold) of F, with the same test as :func:`lqt_verify.design.design`."""
        return self.regulator.rank_F()


def partial_design(model) -> PartialDesign:
    """The :class:`PartialDesign` of ``model`` (a TrackingProblem, Variant or Evaluation).

    Raises the regulator's :class:`~lqt_verify.errors.NumericalError` (the DARE failed).
    """
    from ..evaluation import Evaluation
    from ..problem import TrackingProblem
    from ..models import Variant

    if isinstance(model, TrackingProblem):
        from ..design import design, regulator

        reg = regulator(model)
        try:
            return PartialDesign(regulator=reg, tracker=design(model, regulator_stage=reg), error=None)
        except NumericalError as exc:
            return PartialDesign(regulator=reg, tracker=None, error=exc)
    ev = model if isinstance(model, Evaluation) else Evaluation(model) if isinstance(model, Variant) else None
    if ev is None:
        from ..errors import InputError

        raise InputError(f"model: expected a TrackingProblem, Variant or Evaluation, found {type(model).__name__}")
    reg = ev.regulator
    return PartialDesign(regulator=reg, tracker=None if ev.tracker_error else ev.tracker, error=ev.tracker_error)


def partial_design_or_error(model, res: CheckResult) -> PartialDesign | None:
    """:func:`partial_design`, or None after writing the numerical failure (the DARE) into ``res.reason``
    (the verdict stays ``error``: the check could not run)."""
    try:
        return partial_design(model)
    except NumericalError as exc:
        res.reason = f"{type(exc).__name__}: {exc}"
        return None


def tracker_or_na(model, res: CheckResult) -> Tracker | None:
    """The tracker of ``model`` (Variant or Evaluation, taken from its evaluation), or None after marking
    ``res`` not-applicable with the reason."""
    from ..evaluation import evaluation_of

    ev = evaluation_of(model)
    err = ev.tracker_error
    if err is None:
        return ev.tracker
    res.verdict = NOT_APPLICABLE
    res.reason = f"the tracker of (9)/(14) does not exist for this model: {type(err).__name__}: {err}"
    return None

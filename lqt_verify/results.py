"""Check results: a verdict on one claim of the paper, for one model, backed by measured numbers."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["CONFIRMED", "REFUTED", "CONDITIONAL", "NOT_APPLICABLE", "ERROR", "VERDICTS", "Measurement",
           "CheckResult", "to_jsonable"]

CONFIRMED = "confirmed"
REFUTED = "refuted"
#: the claim holds only under a condition the paper does not state (the condition is in ``reason``)
CONDITIONAL = "conditional"
NOT_APPLICABLE = "not-applicable"
ERROR = "error"
VERDICTS = (CONFIRMED, REFUTED, CONDITIONAL, NOT_APPLICABLE, ERROR)


@dataclass(frozen=True)
class Measurement:
    """One measured number beside its tolerance.

    ``relation`` reads ``value <relation> tolerance``: ``"<="`` (a residual below its tolerance),
    ``">="``, or ``"info"`` (a reported number with no pass/fail meaning).
    """

    name: str
    value: float
    tolerance: float | None = None
    relation: str = "<="
    note: str = ""

    @property
    def passed(self) -> bool | None:
        if self.relation == "info" or self.tolerance is None:
            return None
        if self.relation == "<=":
            return bool(self.value <= self.tolerance)
        if self.relation == ">=":
            return bool(self.value >= self.tolerance)
        if self.relation == "<":
            return bool(self.value < self.tolerance)
        if self.relation == ">":
            return bool(self.value > self.tolerance)
        raise ValueError(f"relation: expected <=, >=, <, > or info, found {self.relation!r}")

    def as_dict(self) -> dict:
        return {"name": self.name, "value": to_jsonable(self.value), "tolerance": to_jsonable(self.tolerance),
                "relation": self.relation, "passed": self.passed, "note": self.note}


@dataclass
class CheckResult:
    """The verdict of one check on one model."""

    id: str
    claim: str
    equations: str
    verdict: str
    variant: str = ""
    reason: str = ""
    measurements: list[Measurement] = field(default_factory=list)
    details: dict[str, Any] = field(default_factory=dict)
    """extra data for reports (tables, series for plots); JSON-serializable after :func:`to_jsonable`"""
    seconds: float = 0.0

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict: expected one of {VERDICTS}, found {self.verdict!r}")

    def measure(self, name, value, tolerance=None, relation="<=", note="") -> Measurement:
        m = Measurement(name, float(value) if np.isscalar(value) else value, tolerance, relation, note)
        self.measurements.append(m)
        return m

    def failed(self) -> list[Measurement]:
        """The graded measurements that fail their tolerance (``passed is False``)."""
        return [m for m in self.measurements if m.passed is False]

    def all_passed(self) -> bool:
        """True when no graded measurement fails (``info`` measurements are not graded)."""
        return not self.failed()

    def as_dict(self) -> dict:
        return {"id": self.id, "claim": self.claim, "equations": self.equations, "verdict": self.verdict,
                "variant": self.variant, "reason": self.reason,
                "measurements": [m.as_dict() for m in self.measurements],
                "details": to_jsonable(self.details), "seconds": self.seconds}


def to_jsonable(obj):
    """Convert numpy scalars/arrays (and nested containers) to JSON-safe Python; non-finite → string."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else str(f)
    if isinstance(obj, complex) or isinstance(obj, np.complexfloating):
        return {"re": to_jsonable(obj.real), "im": to_jsonable(obj.imag)}
    return obj

"""Paper-level findings: model-independent wording, notation and typo findings, reported once per paper.

A claim whose check is registered with a kind in :data:`lqt_verify.results.PAPER_LEVEL_KINDS` (``notation``)
is about how the paper writes something ("φ is nilpotent", C for C_r in (9), the gains K_{S_k} of (6)/(7)),
not about a model. Such a finding is shown once, with evidence measured on one model — by default the paper's
own example — and never counts as a per-model refutation (``lqt-verify check`` does not exit 1 for it).
"""

from __future__ import annotations

from typing import Iterable

from ..results import PAPER_LEVEL_KINDS, CheckResult
from . import check_ids, run_checks

__all__ = ["paper_level_ids", "paper_level_findings", "EVIDENCE_VARIANT"]

#: the built-in variant on which paper-level findings are measured by default: the paper's example (Section VI)
EVIDENCE_VARIANT = "quadrotor"


def paper_level_ids() -> list[str]:
    """Ids of the registered checks whose kind is paper-level, in registration order."""
    from ..results import CLAIM_KINDS

    return [c for c in check_ids() if CLAIM_KINDS.get(c, "") in PAPER_LEVEL_KINDS]


def paper_level_findings(model=None, *, results: Iterable[CheckResult] | None = None) -> list[CheckResult]:
    """The paper-level findings, each a :class:`~lqt_verify.results.CheckResult` with its measured evidence.

    Parameters
    ----------
    model : Variant or Evaluation, optional
        Where the evidence is measured (default: the built-in variant :data:`EVIDENCE_VARIANT`, the paper's
        quadrotor example).
    results : iterable of CheckResult, optional
        An existing run (e.g. of :func:`~lqt_verify.checks.run_checks` on ``model``): its paper-level results
        are returned instead of running the checks again.

    Returns
    -------
    list of CheckResult
        One per paper-level check: verdict ``refuted`` where the paper's wording is wrong (with the measured
        evidence in ``measurements`` and ``reason``), ``confirmed`` where it holds on the evidence model.
    """
    ids = paper_level_ids()
    if results is not None:
        return [r for r in results if r.id in ids]
    if model is None:
        from ..models import get_variant

        model = get_variant(EVIDENCE_VARIANT)
    return run_checks(model, only=ids)

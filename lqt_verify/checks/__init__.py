"""Checks: one verdict per claim of the paper and per model variant.

Each check is a function ``check(variant) -> CheckResult`` registered under a stable id with
:func:`check`. :func:`run_checks` runs them (all, or the ids given) and turns an unexpected
exception into an ``error`` verdict so that one failure never hides the other results.

Report conventions for ``CheckResult.details`` (rendered generically by the HTML report):

* ``details["tables"]``: list of ``{"title": str, "columns": [str], "rows": [[value, …]]}``
* ``details["plots"]``: list of ``{"title": str, "kind": "line" | "semilogy" | "loglog",
  "x": [float], "series": {label: [float]}, "xlabel": str, "ylabel": str}``
"""

from __future__ import annotations

import functools
import time
import traceback
from typing import Callable, Iterable

from ..results import ERROR, CheckResult

__all__ = ["check", "CHECKS", "check_ids", "run_check", "run_checks"]

#: id -> (function, claim in words, equations)
CHECKS: dict[str, tuple[Callable, str, str]] = {}


def check(check_id: str, *, claim: str, equations: str, needs: str | None = None):
    """Decorator registering a check under ``check_id``; the registered callable takes ``(variant)``.

    The decorated function receives a fresh result for ``check_id`` (verdict ``error`` until it sets one) and,
    with ``needs``, what it depends on — computed here once, for every check alike:

    * ``needs=None``: ``fn(variant, res)``;
    * ``needs="tracker"``: ``fn(variant, res, tracker)`` with ``design(variant.problem)``; when the tracker of
      (9)/(14) does not exist the result is ``not-applicable`` with the reason and ``fn`` is not called;
    * ``needs="partial"``: ``fn(variant, res, partial)`` with
      :func:`~lqt_verify.checks._common.partial_design` (P, Kx, φ, F even where (14) fails); when the DARE
      itself fails the result stays ``error`` with the reason.
    """
    if needs not in (None, "tracker", "partial"):
        raise ValueError(f"needs: expected None, 'tracker' or 'partial', found {needs!r}")

    def deco(fn):
        if check_id in CHECKS:
            raise ValueError(f"check {check_id!r} registered twice")

        @functools.wraps(fn)
        def run(variant):
            from ._common import new_result, partial_design_or_error, tracker_or_na

            res = new_result(check_id)
            if needs is None:
                return fn(variant, res)
            dep = tracker_or_na(variant, res) if needs == "tracker" else partial_design_or_error(variant.problem, res)
            return res if dep is None else fn(variant, res, dep)

        CHECKS[check_id] = (run, claim, equations)
        return run

    return deco


def _load() -> None:
    # import the modules that register checks (order = report order)
    # registration order = report order: certificates, theorems, then the solver cross-checks
    from . import certificates  # noqa: F401
    from . import theorems  # noqa: F401
    from . import solvers_qp  # noqa: F401
    from . import solvers_casadi  # noqa: F401


def check_ids() -> list[str]:
    _load()
    return list(CHECKS)


def run_check(check_id: str, variant) -> CheckResult:
    """Run one check; an unexpected exception becomes verdict ``error`` with the traceback's last line."""
    _load()
    fn, claim, eqs = CHECKS[check_id]
    t0 = time.perf_counter()
    try:
        res = fn(variant)
    except Exception as exc:  # noqa: BLE001 - a check must never take the run down
        tb = traceback.format_exc(limit=3)
        res = CheckResult(id=check_id, claim=claim, equations=eqs, verdict=ERROR,
                          reason=f"{type(exc).__name__}: {exc}", details={"traceback": tb})
    res.variant = variant.name
    res.seconds = time.perf_counter() - t0
    return res


def run_checks(variant, only: Iterable[str] | None = None, *, progress: Callable[[str], None] | None = None
               ) -> list[CheckResult]:
    """Run the checks ``only`` (default: all) on ``variant``, in registration order."""
    ids = check_ids()
    if only is not None:
        wanted = list(only)
        unknown = [c for c in wanted if c not in CHECKS]
        if unknown:
            from ..errors import InputError

            raise InputError(f"check id: expected one of {ids}, found {unknown}")
        ids = [c for c in ids if c in wanted]
    out = []
    for cid in ids:
        if progress is not None:
            progress(cid)
        out.append(run_check(cid, variant))
    return out

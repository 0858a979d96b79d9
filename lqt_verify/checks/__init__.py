"""Checks: one verdict per claim of the paper and per model variant.

Each check is a function registered under a stable id with :func:`check`; the registered callable takes
a model — a :class:`~lqt_verify.models.Variant` or its :class:`~lqt_verify.evaluation.Evaluation` — and
returns a :class:`~lqt_verify.results.CheckResult`. :func:`run_checks` builds **one** evaluation per model
and hands it to every check, so the DARE, the tracker, the steady states and the simulations are computed
once and shared (and the report renders from the same evaluation). A check declares what it needs
(``needs=``) and when it applies (``applies=``, a tuple of :class:`Precondition`); an unmet precondition
gives ``not-applicable`` with the precondition's reason, uniformly. An unexpected exception becomes an
``error`` verdict so that one failure never hides the other results.

Adding a check means writing one decorated function in one module of this package::

    @check("my_claim", claim="…the paper's sentence…", equations="(15)", needs="tracker",
           applies=(R_LE_M,))
    def my_claim(ev, res, tracker):
        res.measure("…", value, tolerance)
        ...
        return res

Report conventions for ``CheckResult.details`` (rendered generically by the HTML report):

* ``details["tables"]``: list of ``{"title": str, "columns": [str], "rows": [[value, …]]}``
* ``details["plots"]``: list of ``{"title": str, "kind": "line" | "semilogy" | "loglog",
  "x": [float], "series": {label: [float]}, "xlabel": str, "ylabel": str}``
"""

from __future__ import annotations

import time
import traceback
from typing import Callable, Iterable

from ..results import ERROR, CheckResult
from .preconditions import Precondition
from .registry import CHECKS, PRECONDITIONS, check

__all__ = ["check", "CHECKS", "PRECONDITIONS", "check_ids", "run_check", "run_checks", "Precondition"]


def _load() -> None:
    # import the modules that register checks (order = report order)
    # registration order = report order: certificates, theorems, then the solver cross-checks
    from . import certificates  # noqa: F401
    from . import theorems  # noqa: F401
    from . import solvers_qp  # noqa: F401
    from . import solvers_casadi  # noqa: F401
    from . import beyond  # noqa: F401  (issue 13: beyond the paper, after the paper's claims)


def check_ids() -> list[str]:
    _load()
    return list(CHECKS)


def run_check(check_id: str, model) -> CheckResult:
    """Run one check on ``model`` (a Variant or an Evaluation); an unexpected exception becomes verdict
    ``error`` with the traceback's last line."""
    from ..evaluation import evaluation_of

    _load()
    fn, claim, eqs = CHECKS[check_id]
    ev = evaluation_of(model)
    t0 = time.perf_counter()
    try:
        res = fn(ev)
    except Exception as exc:  # noqa: BLE001 - a check must never take the run down
        tb = traceback.format_exc(limit=3)
        res = CheckResult(id=check_id, claim=claim, equations=eqs, verdict=ERROR,
                          reason=f"{type(exc).__name__}: {exc}", details={"traceback": tb})
    res.variant = ev.name
    res.seconds = time.perf_counter() - t0
    return res


def run_checks(model, only: Iterable[str] | None = None, *, progress: Callable[[str], None] | None = None
               ) -> list[CheckResult]:
    """Run the checks ``only`` (default: all) on ``model``, in registration order.

    ``model`` is a Variant (a fresh :class:`~lqt_verify.evaluation.Evaluation` is built for it) or an
    Evaluation (whose cached design and simulations are reused, e.g. by the report afterwards).
    """
    from ..evaluation import evaluation_of

    ids = check_ids()
    if only is not None:
        wanted = list(only)
        unknown = [c for c in wanted if c not in CHECKS]
        if unknown:
            from ..errors import InputError

            raise InputError(f"check id: expected one of {ids}, found {unknown}")
        ids = [c for c in ids if c in wanted]
    ev = evaluation_of(model)
    out = []
    for cid in ids:
        if progress is not None:
            progress(cid)
        out.append(run_check(cid, ev))
    return out

"""Check results computed once per test session and shared by the test modules that need them."""

from __future__ import annotations

import functools
from pathlib import Path

from lqt_verify.checks import run_checks
from lqt_verify.evaluation import Evaluation
from lqt_verify.models.modelfile import load_model
from lqt_verify.models import get_variant, variant_names

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def model_names() -> list[str]:
    """Every built-in variant, then the shipped example model files (as ``examples/<file>``)."""
    return variant_names() + [f"examples/{p.name}" for p in sorted(EXAMPLES.glob("*.toml"))]


@functools.cache
def variant(name: str):
    if name.startswith("examples/"):
        return load_model(EXAMPLES / name.split("/", 1)[1])
    return get_variant(name)


@functools.cache
def evaluated(name: str):
    """(evaluation, {check id: CheckResult}, DARE solves) of every registered check on the model ``name``.

    The DARE solves are counted at scipy's solver (``scipy.linalg.solve_discrete_are``) and at SLICOT's
    (``slycot.sb02od``, ``control.dare``) while the checks run, for the one-evaluation-per-model test.
    """
    from unittest import mock

    import scipy.linalg

    counts = {"dare": 0}

    def counting(real):
        def wrapped(*args, **kwargs):
            counts["dare"] += 1
            return real(*args, **kwargs)
        return wrapped

    ev = Evaluation(variant(name))
    patches = [mock.patch("scipy.linalg.solve_discrete_are", counting(scipy.linalg.solve_discrete_are))]
    import control

    patches.append(mock.patch("control.dare", counting(control.dare)))
    try:
        import slycot

        patches.append(mock.patch("slycot.sb02od", counting(slycot.sb02od)))
    except ImportError:  # slycot absent: design() then has no SLICOT solve to count
        pass
    for pt in patches:
        pt.start()
    try:
        res = {r.id: r for r in run_checks(ev)}
    finally:
        for pt in patches:
            pt.stop()
    return ev, res, counts["dare"]


def results(name: str) -> dict:
    """{check id: CheckResult} of every registered check on the model ``name`` (computed once)."""
    return evaluated(name)[1]

"""Check results computed once per test session and shared by the test modules that need them."""

from __future__ import annotations

import functools
from pathlib import Path

from lqt_verify.checks import run_checks
from lqt_verify.modelfile import load_model
from lqt_verify.variants import get_variant, variant_names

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
def results(name: str) -> dict:
    """{check id: CheckResult} of every registered check on the built-in variant ``name``."""
    return {r.id: r for r in run_checks(variant(name))}

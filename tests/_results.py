"""Check results computed once per test session and shared by the test modules that need them."""

from __future__ import annotations

import functools

from lqt_verify.checks import run_checks
from lqt_verify.variants import get_variant


@functools.cache
def variant(name: str):
    return get_variant(name)


@functools.cache
def results(name: str) -> dict:
    """{check id: CheckResult} of every registered check on the built-in variant ``name``."""
    return {r.id: r for r in run_checks(variant(name))}

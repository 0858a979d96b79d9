"""Model variants: a registry of factories returning frozen :class:`Variant` dataclasses.

Each variant carries its problem, initial state, a constant reference for the theorems,
named time-varying references, an optional estimator, and its source/citation. The built-in
catalogue lives in :mod:`lqt_verify.catalogue`; user model files (:mod:`lqt_verify.modelfile`)
produce the same dataclass.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

from .errors import InputError
from .estimation import Estimator
from .problem import TrackingProblem

__all__ = ["Variant", "register", "get_variant", "variant_names", "all_variants"]


@dataclass(frozen=True, eq=False)
class Variant:
    """A model variant on which every check is run."""

    name: str
    description: str
    """one line: what the model is and why it is in the catalogue"""
    source: str
    """citation of the model (or 'constructed for this suite: …')"""
    problem: TrackingProblem
    x0: np.ndarray
    """initial state (n,)"""
    r_const: np.ndarray
    """constant reference r∞ (r,) used by Theorems 1–3 and the centered/literal QPs"""
    horizon: int
    """number of steps K for constant-reference simulations (long enough to settle)"""
    references: Mapping[str, np.ndarray] = field(default_factory=dict)
    """named time-varying references, each of shape (K + 1, r) (rows r_0 … r_K)"""
    estimator: Estimator | None = None
    """estimator (24) for Theorem 3 (requires problem.C)"""
    tags: tuple[str, ...] = ()
    """e.g. 'square', 'over', 'under', 'unstable', 'nmp', 'degenerate', 'paper'"""
    notes: str = ""
    """longer explanation (assumptions, observability statement, …)"""


_REGISTRY: dict[str, Callable[[], Variant]] = {}


def register(name: str):
    """Decorator: register a zero-argument factory returning a :class:`Variant` called ``name``."""

    def deco(fn: Callable[[], Variant]) -> Callable[[], Variant]:
        if name in _REGISTRY:
            raise ValueError(f"variant {name!r} registered twice")
        _REGISTRY[name] = fn
        return fn

    return deco


def _load_catalogue() -> None:
    from . import catalogue  # noqa: F401  (registers the built-in variants)


def variant_names() -> list[str]:
    """Names of the built-in variants, in registration order."""
    _load_catalogue()
    return list(_REGISTRY)


def get_variant(name: str) -> Variant:
    """Build the built-in variant ``name``.

    Raises
    ------
    InputError
        No variant of that name.
    """
    _load_catalogue()
    try:
        factory = _REGISTRY[name]
    except KeyError:
        raise InputError(f"variant: expected one of {sorted(_REGISTRY)}, found {name!r}") from None
    return factory()


def all_variants() -> list[Variant]:
    return [get_variant(n) for n in variant_names()]

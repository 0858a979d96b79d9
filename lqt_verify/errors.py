"""Exceptions raised by lqt_verify.

Input errors subclass :class:`ValueError` (the caller handed us something that is
not a valid tracking problem); numerical failures subclass :class:`RuntimeError`
(the input was valid but a computation could not be certified). Every message
names the matrix involved and states what was expected and what was found.
"""

from __future__ import annotations

__all__ = [
    "LQTError",
    "InputError",
    "ShapeError",
    "NotFiniteError",
    "NotSymmetricError",
    "NotDefiniteError",
    "RankError",
    "NotStabilizableError",
    "NotDetectableError",
    "UnitCircleUnobservableError",
    "NumericalError",
    "DAREError",
    "NotStabilizingError",
    "SingularSteadyStateError",
    "RankDeficientFError",
    "SolverError",
    "ModelFileError",
]


class LQTError(Exception):
    """Base class of every exception raised by lqt_verify."""


# --------------------------------------------------------------------- input errors
class InputError(LQTError, ValueError):
    """Invalid input: a matrix, signal or option that does not describe a valid problem."""


class ShapeError(InputError):
    """A matrix or signal has the wrong shape, is empty, or is not numeric."""


class NotFiniteError(InputError):
    """A matrix contains NaN or infinity."""


class NotSymmetricError(InputError):
    """A weight matrix is not symmetric (relative test)."""


class NotDefiniteError(InputError):
    """A weight matrix is not positive (semi-)definite as required."""


class RankError(InputError):
    """A matrix does not have the required rank (e.g. C_r not of full row rank)."""


class NotStabilizableError(InputError):
    """(A, B) has an uncontrollable mode with |λ| >= 1 (PBH test)."""


class NotDetectableError(InputError):
    """(C, A) has an unobservable mode with |λ| >= 1 (PBH test)."""


class UnitCircleUnobservableError(InputError):
    """(Q^½, A) has an unobservable mode on the unit circle: the DARE has no stabilizing solution."""


class ModelFileError(InputError):
    """A model file is missing, unreadable, or has a missing/malformed key."""


# ----------------------------------------------------------------- numerical errors
class NumericalError(LQTError, RuntimeError):
    """A computation on valid input failed or could not be certified."""


class DAREError(NumericalError):
    """The DARE solver failed or returned a solution with a large residual."""


class NotStabilizingError(NumericalError):
    """The returned DARE solution does not stabilize A − B·Kx (ρ >= 1)."""


class SingularSteadyStateError(NumericalError):
    """I − A + B·Kx is singular to working precision, so (11)/(12) cannot be evaluated."""


class RankDeficientFError(NumericalError):
    """F = C_r (I − A + B Kx)^{-1} B of (14) is rank deficient.

    This happens exactly when (A, B, C_r) has an invariant (transmission) zero at
    z = 1; no feedforward gain can then give zero steady-state error.
    """

    def __init__(self, message: str, *, rank: int, expected_rank: int, singular_values=None):
        super().__init__(message)
        self.rank = rank
        self.expected_rank = expected_rank
        self.singular_values = singular_values


class SolverError(NumericalError):
    """An optimization backend (cvxpy/Clarabel, CasADi) failed or was inaccurate."""

    def __init__(self, message: str, *, backend: str, status: str | None = None):
        super().__init__(message)
        self.backend = backend
        self.status = status

"""Input validation helpers: turn user data into checked float arrays or raise a typed error."""

from __future__ import annotations

import numbers

import numpy as np

from . import tolerances as tol
from .errors import (
    NotDefiniteError,
    NotFiniteError,
    NotRealError,
    NotSymmetricError,
    RankError,
    ShapeError,
)


def _describe(value) -> str:
    if isinstance(value, np.ndarray):
        return f"array of shape {value.shape} and dtype {value.dtype}"
    return f"{type(value).__name__}"


def _reject_complex(name: str, value) -> None:
    """Raise :class:`NotRealError` if ``value`` is (or holds) complex numbers."""
    if isinstance(value, numbers.Complex) and not isinstance(value, numbers.Real):
        raise NotRealError(f"{name}: expected a real number, found complex {value!r}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        return  # not an array at all: the float conversion reports it
    if raw.dtype.kind == "c":
        imag = np.abs(raw.imag)
        big = float(np.max(imag)) if imag.size else 0.0
        raise NotRealError(f"{name}: expected a real numeric array, found complex dtype {raw.dtype} "
                           f"(largest |imaginary part| {big:.3g}); pass .real explicitly if that is meant")
    if raw.dtype.kind == "O" and any(isinstance(x, numbers.Complex) and not isinstance(x, numbers.Real)
                                     for x in raw.reshape(-1)):
        raise NotRealError(f"{name}: expected a real numeric array, found complex entries")


def as_array(name: str, value, *, ndim: int | tuple[int, ...]) -> np.ndarray:
    """Convert ``value`` to a finite float array with ``ndim`` dimensions (or raise).

    Scalars are accepted where ``ndim`` allows 0, 1 or 2 (they become 1-element arrays).

    Raises
    ------
    ShapeError
        None, a string, a non-numeric or ragged value, the wrong number of dimensions, or no entries.
    NotRealError
        A complex value (complex dtype, even with a zero imaginary part): numpy would silently drop the
        imaginary part, so it is rejected and the caller takes ``.real`` deliberately.
    NotFiniteError
        NaN or infinite entries.
    """
    if value is None:
        raise ShapeError(f"{name}: expected a numeric array, found None")
    if isinstance(value, (str, bytes)):
        raise ShapeError(f"{name}: expected a numeric array, found {type(value).__name__} {value!r}")
    _reject_complex(name, value)
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name}: expected a numeric array, found {_describe(value)} ({exc})") from None
    allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
    if arr.ndim == 0 and 0 not in allowed:
        arr = arr.reshape((1,) if 1 in allowed else (1, 1))
    if arr.ndim not in allowed:
        raise ShapeError(f"{name}: expected an array with {' or '.join(map(str, allowed))} dimension(s), "
                         f"found {arr.ndim} (shape {arr.shape})")
    if arr.size == 0:
        raise ShapeError(f"{name}: expected a non-empty array, found shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise NotFiniteError(f"{name}: expected finite entries, found {bad} NaN/inf entr{'y' if bad == 1 else 'ies'}")
    return arr


def as_matrix(name: str, value, *, rows: int | None = None, cols: int | None = None) -> np.ndarray:
    """A finite 2-D float array with the given number of rows/columns (``None`` = any)."""
    arr = as_array(name, value, ndim=(1, 2))
    if arr.ndim == 1:
        # a 1-D input is a row when cols is known to match, a column when rows matches
        if cols is not None and arr.shape[0] == cols and rows in (None, 1):
            arr = arr.reshape(1, -1)
        elif rows is not None and arr.shape[0] == rows and cols in (None, 1):
            arr = arr.reshape(-1, 1)
        else:
            arr = arr.reshape(1, -1)
    exp_r = "any" if rows is None else rows
    exp_c = "any" if cols is None else cols
    if (rows is not None and arr.shape[0] != rows) or (cols is not None and arr.shape[1] != cols):
        raise ShapeError(f"{name}: expected shape ({exp_r}, {exp_c}), found {arr.shape}")
    return arr


def as_weight(name: str, value, size: int, *, definite: bool) -> np.ndarray:
    """A symmetric weight matrix of order ``size``; a vector (or scalar) means a diagonal.

    ``definite=True`` requires positive definiteness, otherwise positive semidefiniteness.
    """
    arr = as_array(name, value, ndim=(1, 2))
    if arr.ndim == 1:
        if arr.shape[0] != size:
            raise ShapeError(f"{name}: expected a diagonal of length {size} or a ({size}, {size}) matrix, "
                             f"found a vector of length {arr.shape[0]}")
        arr = np.diag(arr)
    if arr.shape != (size, size):
        raise ShapeError(f"{name}: expected shape ({size}, {size}), found {arr.shape}")
    norm1 = float(np.linalg.norm(arr, 1))
    asym = float(np.linalg.norm(arr - arr.T, 1))
    if asym > tol.WEIGHT_SYMMETRY_RTOL * max(norm1, np.finfo(float).tiny):
        raise NotSymmetricError(f"{name}: expected a symmetric matrix, found ‖{name} − {name}ᵀ‖₁/‖{name}‖₁ = "
                                f"{asym / norm1:.3g} > {tol.WEIGHT_SYMMETRY_RTOL:.3g}")
    arr = 0.5 * arr + 0.5 * arr.T  # = 0.5(M + Mᵀ) exactly (halving is exact), without overflow near 1e308
    eig = np.linalg.eigvalsh(arr)
    lo = float(eig[0])
    top = max(float(np.max(np.abs(eig))), np.finfo(float).tiny)
    if definite:
        # definiteness, not conditioning: Cholesky of the equilibrated E·M·E, E = diag(M)^-½ (unit diagonal), so
        # that R = diag(1, 1e-10) passes (cond 1e10, issue 10); only a failed factorization or a smallest
        # eigenvalue of E·M·E at round-off, ≤ size·eps·‖E·M·E‖₂, means "not positive definite"
        dg = np.diag(arr)
        ok = bool(np.all(dg > 0) and np.all(np.isfinite(dg)))
        lo_eq = float("nan")
        if ok:
            e = 1.0 / np.sqrt(dg)
            Me = arr * e[:, None] * e[None, :]
            try:
                np.linalg.cholesky(Me)
                w = np.linalg.eigvalsh(0.5 * (Me + Me.T))
                lo_eq = float(w[0])
                ok = lo_eq > size * tol.EPS * max(float(w[-1]), 1.0)
            except np.linalg.LinAlgError:
                ok = False
        if not ok:
            raise NotDefiniteError(f"{name}: expected a positive definite matrix, found smallest eigenvalue "
                                   f"{lo:.3g} (largest |eigenvalue| {top:.3g}"
                                   + (f"; smallest eigenvalue of the equilibrated diag^-½·{name}·diag^-½ {lo_eq:.3g}"
                                      if np.isfinite(lo_eq) else
                                      "; Cholesky of the equilibrated matrix failed" if np.all(dg > 0) else
                                      f"; a diagonal entry of {name} is ≤ 0") + ")")
    elif lo < -tol.PSD_RTOL * top:
        raise NotDefiniteError(f"{name}: expected a positive semidefinite matrix, found smallest eigenvalue "
                               f"{lo:.3g} (largest |eigenvalue| {top:.3g})")
    return arr


def full_row_rank(name: str, M: np.ndarray) -> None:
    """Raise :class:`RankError` unless ``M`` has full row rank (relative SVD test)."""
    s = np.linalg.svd(M, compute_uv=False)
    thresh = tol.RANK_RTOL * max(M.shape) * s[0]
    rank = int(np.count_nonzero(s > thresh))
    if rank < M.shape[0]:
        raise RankError(f"{name}: expected full row rank {M.shape[0]}, found rank {rank} "
                        f"(singular values {np.array2string(s, precision=3)})")


def positive_scalar(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ShapeError(f"{name}: expected a positive real number, found {_describe(value)}")
    v = float(value)
    if not np.isfinite(v) or v <= 0:
        raise ShapeError(f"{name}: expected a positive finite number, found {v!r}")
    return v


def labels(name: str, value, size: int, default_prefix: str) -> tuple[str, ...]:
    """``size`` labels from a sequence of strings (``None``: ``default_prefix`` + 1 … size).

    Raises
    ------
    ShapeError
        ``value`` is a single string (``"ab"`` is not the two labels ``a``, ``b``), not a sequence, holds
        something other than strings, or has the wrong length.
    """
    if value is None:
        return tuple(f"{default_prefix}{i + 1}" for i in range(size))
    if isinstance(value, (str, bytes)):
        raise ShapeError(f"{name}: expected a sequence of {size} label strings, found the single string {value!r} "
                         f"(write [{value!r}] for one label)")
    if isinstance(value, np.ndarray) and value.ndim != 1:
        raise ShapeError(f"{name}: expected a sequence of {size} label strings, found an array of shape {value.shape}")
    try:
        items = list(value)
    except TypeError:
        raise ShapeError(f"{name}: expected a sequence of {size} label strings, found {_describe(value)}") from None
    bad = [x for x in items if not isinstance(x, str)]
    if bad:
        raise ShapeError(f"{name}: expected label strings, found {_describe(bad[0])} {bad[0]!r}")
    labs = tuple(str(x) for x in items)
    if len(labs) != size:
        raise ShapeError(f"{name}: expected {size} labels, found {len(labs)}")
    return labs


def as_vector(name: str, value, size: int) -> np.ndarray:
    """``value`` as a finite real vector of shape (size,) (a state x0, a constant reference r∞, …).

    Raises ShapeError (wrong shape), NotRealError (complex) or NotFiniteError (NaN/inf), naming ``name``.
    """
    a = as_array(name, value, ndim=(0, 1, 2)).reshape(-1)  # a row or column vector is accepted too
    if a.shape != (size,):
        raise ShapeError(f"{name}: expected shape ({size},), found {np.shape(value)}")
    return a


def as_horizon(name: str, value, *, minimum: int = 1) -> int:
    """``value`` as an integer horizon (number of steps) ≥ ``minimum``; raises ShapeError otherwise."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Integral, np.integer)):
        raise ShapeError(f"{name}: expected an integer >= {minimum} (a horizon), found {_describe(value)}")
    if int(value) < minimum:
        raise ShapeError(f"{name}: expected an integer >= {minimum} (a horizon), found {int(value)}")
    return int(value)

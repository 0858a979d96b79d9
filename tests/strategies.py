"""Hypothesis strategies that build valid tracking problems directly.

Every system is built so that it satisfies the paper's standing assumptions by construction
(generic random data, then a *quantitative* filter that rejects the measure-zero bad draws and
the badly conditioned ones, so that a failing example is a real counterexample and not an
ill-posed draw):

* (A, B) stabilizable — A is a random matrix scaled to a drawn spectral radius (stable or
  unstable, never within 0.05 of the unit circle); B random; the controllability matrix must
  have a relative smallest singular value above 1e-8.
* C_r of full row rank — random, relative σ_min above 1e-3.
* Q1 PSD (possibly singular, random rank), Q2 and R positive definite with a spread of scales.
* optional measured outputs C with (C, A) observable (same quantitative filter).

The randomness of the matrices comes from a numpy Generator seeded by a drawn integer, so that
the strategy is cheap and, under the derandomized ``ci`` profile, fully reproducible.
"""

from __future__ import annotations

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st

from lqt_verify import TrackingProblem

CASES = ("square", "over", "under")


def _dims(draw, case: str, max_n: int) -> tuple[int, int, int]:
    """(n, m, r) for the requested case of Section IV."""
    if case == "square":
        m = draw(st.integers(1, 3))
        r = m
    elif case == "over":  # r > m
        m = draw(st.integers(1, 2))
        r = draw(st.integers(m + 1, m + 2))
    else:  # under: r < m
        r = draw(st.integers(1, 2))
        m = draw(st.integers(r + 1, r + 2))
    n = draw(st.integers(max(2, r), max(max(2, r), max_n)))
    return n, m, r


def _psd(rng: np.random.Generator, size: int, rank: int, scale: float) -> np.ndarray:
    L = rng.standard_normal((size, rank))
    return scale * (L @ L.T) / max(rank, 1)


def _pd(rng: np.random.Generator, size: int, scale: float) -> np.ndarray:
    L = rng.standard_normal((size, size))
    return scale * (L @ L.T / size + 0.1 * np.eye(size))


def _rel_smin(M: np.ndarray) -> float:
    s = np.linalg.svd(M, compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def ctrb(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Kalman controllability matrix [B, AB, …, A^{n−1}B] (independent of lqt_verify's PBH test)."""
    n = A.shape[0]
    blocks = [B]
    for _ in range(n - 1):
        blocks.append(A @ blocks[-1])
    return np.hstack(blocks)


@st.composite
def tracking_problems(draw, case: str | None = None, *, max_n: int = 5, measured: bool = False,
                      stable: bool | None = None) -> TrackingProblem:
    """A valid :class:`TrackingProblem` of the given case (``None`` = any of the three).

    Parameters
    ----------
    case : {"square", "over", "under"}, optional
        r = m, r > m or r < m (Section IV).
    max_n : int
        Largest state dimension.
    measured : bool
        Also draw measured outputs C with (C, A) observable (for the estimator (24)).
    stable : bool, optional
        Force an open-loop stable (True) or unstable (False) A; ``None`` draws either.
    """
    case = draw(st.sampled_from(CASES)) if case is None else case
    n, m, r = _dims(draw, case, max_n)
    seed = draw(st.integers(0, 2**32 - 1))
    if stable is None:
        stable = draw(st.booleans())
    rho = draw(st.floats(0.3, 0.95) if stable else st.floats(1.05, 1.5))
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A *= rho / max(np.abs(np.linalg.eigvals(A)))
    # keep every eigenvalue clear of the unit circle so that no mode is "on" it by accident
    assume(np.min(np.abs(np.abs(np.linalg.eigvals(A)) - 1.0)) > 0.02)
    B = rng.standard_normal((n, m))
    assume(_rel_smin(ctrb(A, B)) > 1e-8)
    Cr = rng.standard_normal((r, n))
    assume(_rel_smin(Cr) > 1e-3)
    q1_rank = draw(st.integers(0, n))
    Q1 = _psd(rng, n, q1_rank, 10.0 ** draw(st.floats(-1, 1)))
    Q2 = _pd(rng, r, 10.0 ** draw(st.floats(0, 2)))
    R = _pd(rng, m, 10.0 ** draw(st.floats(-2, 1)))
    C = None
    if measured:
        p = draw(st.integers(1, n))
        C = rng.standard_normal((p, n))
        assume(_rel_smin(ctrb(A.T, C.T)) > 1e-8)
    return TrackingProblem(A=A, B=B, Cr=Cr, Q1=Q1, Q2=Q2, R=R, C=C, name=f"random-{case}-{seed}")


@st.composite
def separated_poles(draw, n: int, *, gap: float = 0.1, radius: float = 0.85) -> np.ndarray:
    """n real poles in [−radius, radius], pairwise at least ``gap`` apart (well conditioned)."""
    grid = np.arange(-radius, radius + 1e-12, gap)
    assume(len(grid) >= n)
    idx = draw(st.lists(st.integers(0, len(grid) - 1), min_size=n, max_size=n, unique=True))
    return np.sort(grid[idx])


def vectors(size: int, *, bound: float = 5.0):
    """A finite float vector of the given size with entries in [−bound, bound]."""
    return st.lists(st.floats(-bound, bound, allow_nan=False, allow_infinity=False),
                    min_size=size, max_size=size).map(np.array)

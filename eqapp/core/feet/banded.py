"""Banded least squares: smoothing over frames with pentadiagonal normal equations.

x minimises Σ w|x − y|² + second·Σ|Δ²x|² + first·Σ|Δx|² (plus optional first-difference
targets and a ridge); the normal matrix is banded (two frames either side), so one solve is
O(F) and a system factored once serves many right-hand sides.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solveh_banded
from scipy.linalg.lapack import dpbtrf, dpbtrs


def banded_smooth(
    w: np.ndarray,
    y: np.ndarray,
    second: float,
    first: float = 0.0,
    ridge: float = 1e-9,
    c: np.ndarray | None = None,
    g: np.ndarray | None = None,
) -> np.ndarray:
    """argmin_x Σ w|x − y|² + second·Σ|Δ²x|² + first·Σ|Δx|² + Σ c|Δx − g|² + ridge·Σ|x|².

    x, y: (n, k) — k independent columns sharing one pentadiagonal system (solveh_banded).
    """
    n = len(w)
    y = y.reshape(n, -1)
    rhs = w[:, None] * y
    if c is not None and g is not None:
        cg = c[:, None] * g.reshape(n - 1, -1)
        rhs[:-1] -= cg
        rhs[1:] += cg
    return solveh_banded(banded_matrix(w, second, first, ridge, c), rhs, check_finite=False)


def banded_matrix(w, second, first=0.0, ridge=1e-9, c=None) -> np.ndarray:
    """The upper banded form (3, n) of banded_smooth's pentadiagonal normal matrix."""
    diag, off1, off2 = _bands(w, second, first, ridge, c)
    return np.vstack([off2, off1, diag])


def _bands(w, second, first, ridge, c) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """banded_matrix's diagonal and its first and second off-diagonals, (n,) each:
    off1[j] couples (j − 1, j), off2[j] couples (j − 2, j)."""
    n = len(w)
    diag = w + ridge
    off1 = np.zeros(n)
    off2 = np.zeros(n)
    cc = np.full(n - 1, first) + (0.0 if c is None else c)
    diag[:-1] += cc
    diag[1:] += cc
    off1[1:] -= cc
    if n >= 3 and second > 0:
        diag[:-2] += second
        diag[1:-1] += 4 * second
        diag[2:] += second
        off1[1:-1] -= 2 * second
        off1[2:] -= 2 * second
        off2[2:] += second
    return diag, off1, off2


def seconds_to_weight(seconds: float, fps: float, order: int) -> float:
    # A smoothness weight per frame that means the same time constant at any frame rate.
    return (seconds * fps) ** (2 * order)


class Banded:
    """One banded_smooth system, Cholesky-factored once, for many right-hand sides."""

    def __init__(self, w, second, first=0.0, ridge=1e-9, c=None):
        self.w = w
        self.bands = _bands(w, second, first, ridge, c)  # diagonal, off-diagonals (n,)
        self.factor = _cholesky(*self.bands)

    @property
    def matrix(self) -> np.ndarray:
        """The upper banded form (3, n) (banded_matrix's)."""
        diag, off1, off2 = self.bands
        return np.vstack([off2, off1, diag])

    def solve(self, y: np.ndarray, cg: np.ndarray | None = None) -> np.ndarray:
        """x for data y (n, k); ``cg``: c·g of the first-difference targets (n − 1, k)."""
        rhs = np.asfortranarray(self.w[:, None] * y)
        if cg is not None:
            rhs[:-1] -= cg
            rhs[1:] += cg
        return _solve(self.factor, rhs)

    def solve_reweighted(self, w: np.ndarray, y: np.ndarray) -> np.ndarray:
        """x of the same system with data weights ``w`` instead, for y (n, k)."""
        diag, off1, off2 = self.bands
        # = dpbsv (which is dpbtrf then dpbtrs), to the bit, with the faster factorisation
        factor = _cholesky(diag + (w - self.w), off1, off2)
        return _solve(factor, np.asfortranarray(w[:, None] * y))


def _solve(factor: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    x, info = dpbtrs(factor, rhs, overwrite_b=1)
    if info != 0:
        raise ValueError(f"dpbtrs: illegal argument {-info}")
    return x


def _cholesky(diag: np.ndarray, off1: np.ndarray, off2: np.ndarray) -> np.ndarray:
    """The Cholesky factor of a pentadiagonal matrix (_bands), in LAPACK's upper band form
    (3, n), Fortran order.

    dpbtrf's lower-form loop runs ~2.5× faster than its upper one (OpenBLAS), and gives the
    same factor to the bit (U = Lᵀ, the same operations); it is moved to the upper form for
    dpbtrs, whose upper solve keeps the results what they were. (An (n, 3) array is the
    Fortran-ordered (3, n) band form, transposed.)
    """
    n = len(diag)
    lower = np.empty((n, 3))
    lower[:, 0] = diag
    lower[:-1, 1] = off1[1:]
    lower[:-2, 2] = off2[2:]
    lower[-2:, 2] = lower[-1:, 1] = 0.0
    factor, info = dpbtrf(lower.T, lower=1, overwrite_ab=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"smoothing system not positive definite ({info})")
    upper = np.empty((n, 3))
    upper[:, 2] = factor[0]
    upper[1:, 1] = factor[1, :-1]
    upper[2:, 0] = factor[2, :-2]
    upper[:2, 0] = upper[:1, 1] = 0.0
    return upper.T

"""Banded least squares: smoothing over frames with pentadiagonal normal equations.

x minimises Σ w|x − y|² + second·Σ|Δ²x|² + first·Σ|Δx|² (plus optional first-difference
targets and a ridge); the normal matrix is banded (two frames either side), so one solve is
O(F) and a system factored once serves many right-hand sides.
"""

from __future__ import annotations

import struct
import threading
from collections import OrderedDict
from collections.abc import Hashable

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
    # (first + 0.0: the values of adding a zero array, without the array)
    cc = np.full(n - 1, first + 0.0) if c is None else np.full(n - 1, first) + c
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
        key = _inputs_key(w, second, first, ridge, c)
        held: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None
        held = None if key is None else SYSTEMS.get(key)
        if held is None:
            bands = _bands(w, second, first, ridge, c)  # diagonal, off-diagonals (n,)
            for b in bands:
                b.setflags(write=False)  # may be shared (SYSTEMS)
            held = (bands, _cholesky(*bands))
            if key is not None:
                SYSTEMS.put(key, held, 7 * len(w))
        self.bands: tuple[np.ndarray, np.ndarray, np.ndarray] = held[0]
        self.factor: np.ndarray = held[1]

    @property
    def matrix(self) -> np.ndarray:
        """The upper banded form (3, n) (banded_matrix's)."""
        diag, off1, off2 = self.bands
        return np.vstack([off2, off1, diag])

    def solve(self, y: np.ndarray, cg: np.ndarray | None = None) -> np.ndarray:
        """x for data y (n, k); ``cg``: c·g of the first-difference targets (n − 1, k)."""
        rhs = _weighted(self.w, y)
        if cg is not None:
            rhs[:-1] -= cg
            rhs[1:] += cg
        return _solve(self.factor, rhs)

    def solve_column(self, y: np.ndarray) -> np.ndarray:
        """(n,) x for one column of data y (n,): ``solve(y[:, None]).ravel()``'s values."""
        rhs = np.multiply(self.w, y)[:, None]  # (n, 1): both C and Fortran ordered
        return _solve(self.factor, rhs).ravel()

    def solve_reweighted(self, w: np.ndarray, y: np.ndarray) -> np.ndarray:
        """x of the same system with data weights ``w`` instead, for y (n, k)."""
        diag, off1, off2 = self.bands
        # = dpbsv (which is dpbtrf then dpbtrs), to the bit, with the faster factorisation
        factor = _cholesky(diag + (w - self.w), off1, off2)
        return _solve(factor, _weighted(w, y))


def _weighted(w: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(n, k) w·y written straight into the Fortran order dpbtrs reads (no C-order copy)."""
    shape = np.shape(y)
    assert len(shape) == 2 and shape[0] == len(w), shape  # (n, k), as every solve passes
    rhs = np.empty(shape, order="F")
    # a column at a time: broadcast against a C-ordered (n, 3), numpy multiplied three
    # elements per inner loop (8x slower); the same products
    for c in range(shape[1]):
        np.multiply(w, y[:, c], out=rhs[:, c])
    return rhs


def _solve(factor: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    x, info = dpbtrs(factor, rhs, overwrite_b=1)
    if info != 0:
        raise ValueError(f"dpbtrs: illegal argument {-info}")
    return x


SHORT = 2048  # systems up to this long are looked up by their inputs before being built


def _inputs_key(w, second, first, ridge, c) -> bytes | None:
    """The exact bytes of a short system's inputs (its data weights, smoothness weights and
    first-difference weights), or None for a long one (its matrix is looked up instead: the
    bytes of a whole clip's weights cost more to hash than the bands to build)."""
    if len(w) > SHORT or np.asarray(w).dtype != np.float64:
        return None
    scalars = _SCALARS.pack(second, first, ridge)  # np.float64's bytes, native order
    extra = b"" if c is None else np.asarray(c, dtype=np.float64).tobytes()
    return b"%d|%d|" % (len(w), len(extra)) + scalars + np.asarray(w).tobytes() + extra


_SCALARS = struct.Struct("=3d")


class Held:
    """A bounded store of values by exact key, newest last: at most ``budget`` floats."""

    def __init__(self, budget: int):
        self.budget = budget
        self._held: OrderedDict[Hashable, tuple] = OrderedDict()
        self._size = 0
        self._lock = threading.Lock()  # the window's worker and the UI thread both solve

    def get(self, key: Hashable):
        with self._lock:
            held = self._held.get(key)
            if held is None:
                return None
            self._held.move_to_end(key)
            return held[0]

    def put(self, key: Hashable, value, size: int) -> None:
        if size > self.budget:
            return
        with self._lock:
            if key in self._held:
                return
            self._held[key] = (value, size)
            self._size += size
            while self._size > self.budget:
                _, (_, old) = self._held.popitem(last=False)
                self._size -= old

    def clear(self) -> None:
        with self._lock:
            self._held.clear()
            self._size = 0

    def __len__(self) -> int:
        return len(self._held)

    def rekey(self, old: Hashable, new: Hashable) -> None:
        """Hold ``old``'s value under ``new`` (tests: a fingerprint collision)."""
        with self._lock:
            self._held[new] = self._held.pop(old)


# short systems (the foot roll's windows, a few hundred frames): their bands and factor
SYSTEMS = Held(1_000_000)


class _Factors:
    """Cholesky factors already made, looked up by the matrix itself (exact: the same matrix
    gives the same factor), newest last; at most ``budget`` floats of factors held.

    Most of a solve's factorisations recur between calls: the foot roll's windows start from
    the reference's weights, and a slider step re-pins mostly the frames the last one did
    (cmu_01_01, steps of 0.001 in a gain: 172 of 206 factorisations seen before)."""

    def __init__(self, budget: int):
        # fingerprint → (the matrix's band form, its factor); hashing the bytes cost more
        self._held = Held(budget)
        self._probe = np.zeros(0)

    def _key(self, lower: np.ndarray) -> tuple:
        """A cheap fingerprint of a band form (n, 3): its length and a pseudo-random
        weighted sum of its entries (the held matrix is compared in full on a match)."""
        flat = lower.reshape(-1)
        probe = self._probe  # one set of weights for every length, grown as needed
        if len(probe) < len(flat):
            probe = np.random.default_rng(0).random(max(len(flat), 2 * len(probe), 4096))
            self._probe = probe
        return len(flat), float(flat @ probe[: len(flat)])

    def get(self, lower: np.ndarray) -> np.ndarray | None:
        held = self._held.get(self._key(lower))
        # the whole matrix, not just its fingerprint (np.array_equal's checks cost more)
        if held is None or held[0].shape != lower.shape or not (held[0] == lower).all():
            return None
        return held[1]

    def put(self, lower: np.ndarray, factor: np.ndarray) -> None:
        """Hold ``factor`` of the band form ``lower`` (a copy the caller will not write);
        not one of more than :data:`LONGEST_HELD` floats with its matrix: a long clip's
        whole-clip factors (0.06x its channels each) stayed alive through its rectify's and
        its save's peaks, and making one again costs a millisecond beside a solve of
        seconds."""
        if 2 * factor.size <= LONGEST_HELD:
            self._held.put(self._key(lower), (lower, factor), 2 * factor.size)

    def clear(self) -> None:
        self._held.clear()

    def __len__(self) -> int:
        return len(self._held)


#: The most floats a factor and its matrix may take to be held: a clip of up to ~40,000
#: frames keeps its whole-clip ones (the window's moves find them again).
LONGEST_HELD = 250_000
# ~16 MB of factors and their matrices: every system of a 2,752-frame clip's solve several
# times over
FACTORS = _Factors(2_000_000)


def _cholesky(diag: np.ndarray, off1: np.ndarray, off2: np.ndarray) -> np.ndarray:
    """The Cholesky factor of a pentadiagonal matrix (_bands), in LAPACK's upper band form
    (3, n), Fortran order; read-only (it may be shared: ``FACTORS``).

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
    factor = FACTORS.get(lower)
    if factor is not None:
        return factor
    matrix = lower.copy()  # dpbtrf writes over ``lower``
    factor, info = dpbtrf(lower.T, lower=1, overwrite_ab=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"smoothing system not positive definite ({info})")
    upper = np.empty((n, 3))
    upper[:, 2] = factor[0]
    upper[1:, 1] = factor[1, :-1]
    upper[2:, 0] = factor[2, :-2]
    upper[:2, 0] = upper[:1, 1] = 0.0
    upper.setflags(write=False)
    FACTORS.put(matrix, upper.T)
    return upper.T

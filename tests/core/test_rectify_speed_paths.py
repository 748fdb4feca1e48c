"""The faster paths of rectify's maths give the old maths' values to the bit: optimize mode
accepts or rejects its steps on a cost comparison, so a last-bit change moves its output."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg.lapack import dpbtrf, dpbtrs

from eqapp.core.feet import banded
from eqapp.core.feet.banded import Banded, _bands
from eqapp.core.feet.ik import _two_bone_ik_fl, soft_limit
from eqapp.core.feet.rows import _stacked, _stacked_moved
from eqapp.core.motion.rotations import rotate_about


def _old_soft_limit(x, low, high, width):
    x, low, high, width = np.broadcast_arrays(np.asarray(x, dtype=float), low, high, width)
    hi0, lo0 = high - width, low + width
    over, under = x > hi0, x < lo0
    out = np.array(x, dtype=float, copy=True)
    if over.any():
        h, w = hi0[over], width[over]
        out[over] = h + w * (1 - np.exp(-(x[over] - h) / w))
    if under.any():
        lo, w = lo0[under], width[under]
        out[under] = lo - w * (1 - np.exp(-(lo - x[under]) / w))
    return out


def _old_solve(w, bands, y, cg=None):
    # Banded.solve / solve_reweighted before: a C-order product copied to Fortran order, a
    # fresh factorisation of the bands
    rhs = np.asfortranarray(w[:, None] * y)
    if cg is not None:
        rhs[:-1] -= cg
        rhs[1:] += cg
    diag, off1, off2 = bands
    n = len(diag)
    lower = np.empty((n, 3))
    lower[:, 0], lower[:-1, 1], lower[:-2, 2] = diag, off1[1:], off2[2:]
    lower[-2:, 2] = lower[-1:, 1] = 0.0
    factor, _ = dpbtrf(lower.T, lower=1, overwrite_ab=1)
    upper = np.empty((n, 3))
    upper[:, 2], upper[1:, 1], upper[2:, 0] = factor[0], factor[1, :-1], factor[2, :-2]
    upper[:2, 0] = upper[:1, 1] = 0.0
    return dpbtrs(upper.T, rhs, overwrite_b=1)[0]


@pytest.mark.parametrize(
    "shapes",
    [
        ((2, 50), (2, 50), (2, 50), (2, 50)),  # the IK's reach: one bound per leg and frame
        ((2, 50), (), (2, 1), (2, 1)),  # limit_flexions: a bound per leg
        ((2, 50), (2, 1), (), (2, 1)),
        ((50,), (3, 1), (3, 1), ()),  # bounds broadcasting x up
    ],
)
def test_soft_limit_is_the_old_one(shapes):
    rng = np.random.default_rng(3)
    x, low, high, width = (rng.normal(size=s) for s in shapes)
    low, high = np.minimum(low, high) - 0.5, np.maximum(low, high) + 0.5
    width = np.abs(width) * 0.5 + 0.05
    for lo, hi in ((low, high), (np.float64(-np.inf), high), (low, np.float64(np.inf))):
        new, old = soft_limit(x, lo, hi, width), _old_soft_limit(x, lo, hi, width)
        assert new.shape == old.shape
        assert np.array_equal(new, old)
        assert (np.abs(new - x) > 0).any()  # the shoulders were exercised


def test_rotate_about_is_rodrigues_with_np_cross():
    rng = np.random.default_rng(4)
    k = rng.normal(size=(40, 3))
    k /= np.linalg.norm(k, axis=-1, keepdims=True)
    v = rng.normal(size=(40, 3))
    for angle in (rng.normal(size=40), rng.normal(size=(7, 40))):
        c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
        kv = (k[..., 0] * v[..., 0] + k[..., 1] * v[..., 1] + k[..., 2] * v[..., 2])[..., None]
        old = v * c + np.cross(k, v) * s + k * kv * (1 - c)
        assert np.array_equal(rotate_about(v, k, angle), old)


def test_stacked_moved_is_stack_plus_shift():
    rng = np.random.default_rng(5)
    pieces = [rng.normal(size=(3, 30)) for _ in range(5)]
    shift = rng.normal(size=(30, 3))
    old = _stacked(pieces, [3, 1]) + shift.T[:, None, :]
    assert np.array_equal(_stacked_moved(pieces, [3, 1], shift), old)


def test_banded_solves_are_the_old_ones_cached_or_not():
    rng = np.random.default_rng(6)
    n = 200
    w = np.where(rng.random(n) > 0.6, 1e6, 0.0)
    c = rng.random(n - 1)
    y, cg = rng.normal(size=(n, 3)), rng.normal(size=(n - 1, 3))
    banded.FACTORS.clear()
    banded.SYSTEMS.clear()
    for _ in range(2):  # the second time from the cache (the same weights drawn again)
        rng = np.random.default_rng(7)
        system = Banded(w, 30.0, 2.0, 1e-9, c)
        assert np.array_equal(system.solve(y, cg), _old_solve(w, system.bands, y, cg))
        w2 = w + (rng.random(n) > 0.9) * 5.0
        diag, off1, off2 = _bands(w, 30.0, 2.0, 1e-9, c)
        old = _old_solve(w2, (diag + (w2 - w), off1, off2), y)
        assert np.array_equal(system.solve_reweighted(w2, y), old)
    assert len(banded.FACTORS) == 2  # the second round's two factors were found
    assert not system.factor.flags.writeable  # shared between systems: never written


def test_factor_cache_keeps_to_its_budget():
    cache = banded._Factors(budget=12)
    mats = [np.full((1, 3), float(i)) for i in range(6)]
    for m in mats:
        cache.put(m, np.zeros(3))
    assert cache.get(mats[0]) is None and cache.get(mats[5]) is not None
    assert cache.get(np.full((1, 3), 7.0)) is None  # never held
    cache.put(np.ones((4, 3)), np.zeros(12))  # bigger than the whole budget: not held
    assert cache.get(np.ones((4, 3))) is None


def test_short_systems_are_looked_up_by_their_exact_inputs():
    rng = np.random.default_rng(8)
    w = np.where(rng.random(60) > 0.5, 1e6, 1.0)
    y = rng.normal(size=(60, 2))
    banded.SYSTEMS.clear()
    banded.FACTORS.clear()
    first = Banded(w, 4.0, 2.0, 1e-9)
    assert Banded(w.copy(), 4.0, 2.0, 1e-9).factor is first.factor  # found
    w2 = w.copy()
    w2[7] = np.nextafter(w2[7], 2e6)  # one bit off
    cases = [
        (w2, (4.0, 2.0, 1e-9, None)),
        (w, (np.nextafter(4.0, 5.0), 2.0, 1e-9, None)),
        (w, (4.0, 2.0, 0.0, None)),
        (w, (4.0, 2.0, 1e-9, np.ones(59))),
    ]
    for weights, args in cases:
        other = Banded(weights, *args)
        assert other.factor is not first.factor
        fresh = _bands(weights, *args)
        assert all(np.array_equal(a, b) for a, b in zip(other.bands, fresh, strict=True))
        assert np.array_equal(other.solve(y), _old_solve(weights, fresh, y))


def test_factor_cache_compares_the_whole_matrix():
    cache = banded._Factors(budget=100)
    a = np.arange(9.0).reshape(3, 3)
    cache.put(a, np.ones(9))
    b = a.copy()
    b[2, 1] = np.nextafter(b[2, 1], 10)  # one bit off
    key = cache._key(b)
    cache._held.rekey(cache._key(a), key)  # force a fingerprint collision
    assert cache.get(b) is None


def test_ik_with_limits_unchanged_by_soft_limit_shapes():
    # the IK's reach clamp and a per-leg limit through the new soft_limit, against the old one
    rng = np.random.default_rng(7)
    F = 64
    hip = rng.normal(size=(3, 2, F)) * 0.1 + np.array([0, 1.0, 0])[:, None, None]
    knee = hip + np.array([0, -0.45, 0.05])[:, None, None]
    ankle = knee + np.array([0, -0.45, -0.05])[:, None, None]
    target = ankle + rng.normal(size=(3, 2, F)) * 0.2
    axis = np.broadcast_to(np.array([1.0, 0, 0])[:, None, None], (3, 2, F))
    lows, highs = np.array([[0.1], [0.05]]), np.array([[1.2], [1.4]])

    def limit(bend):
        return soft_limit(bend, lows, highs, np.full((2, 1), 0.1))

    def old_limit(bend):
        return _old_soft_limit(bend, lows, highs, np.full((2, 1), 0.1))

    new = _two_bone_ik_fl(hip, knee, ankle, target, axis, limit=limit)
    import eqapp.core.feet.ik as ik

    saved = ik.soft_limit
    ik.soft_limit = _old_soft_limit
    try:
        old = _two_bone_ik_fl(hip, knee, ankle, target, axis, limit=old_limit)
    finally:
        ik.soft_limit = saved
    for a, b in zip(new, old, strict=True):
        assert np.array_equal(a, b)

"""Time warping (paper eq. 2), frame-rate conversion, and warps suggested by dynamic time warping.

f(t) = g(h(t)): output frame t is the other clip at time h(t), h piecewise linear through
(t_ref, t_other) frame pairs. Rotations are slerped between the two nearest frames, translations
interpolated linearly. Where h' > 1 (the other clip is compressed, samples are dropped) the
signals are first low-passed by a Gaussian of σ = (h' − 1)/2 frames, so nothing aliases.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from ..motion.motion import Motion
from ..motion.units import guess_units
from .signals import SignalMap, body_root, build_motion, facing_axis, heading, turned

Pairs = Sequence[tuple[float, float]] | np.ndarray


def check_pairs(pairs: Pairs) -> np.ndarray:
    """(k, 2) float array of pairs, strictly increasing in both columns, or ValueError."""
    arr = np.asarray(pairs, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) == 0:
        raise ValueError(
            f"warp pairs must be a list of (t_ref, t_other) frame pairs; got {pairs!r}"
        )
    if not np.isfinite(arr).all():
        raise ValueError("warp pairs must be finite numbers")
    for k in range(1, len(arr)):
        if not (arr[k, 0] > arr[k - 1, 0] and arr[k, 1] > arr[k - 1, 1]):
            raise ValueError(
                f"warp pairs must increase in both times; pair {k} {tuple(arr[k])} does not "
                f"follow {tuple(arr[k - 1])}"
            )
    return arr


def warp_function(pairs: Pairs, n_frames: int) -> np.ndarray:
    """h(t) for t = 0 … n_frames−1, piecewise linear, extended linearly past the end pairs
    (slope 1 for a single pair)."""
    arr = check_pairs(pairs)
    t = np.arange(n_frames, dtype=np.float64)
    if len(arr) == 1:
        return t - arr[0, 0] + arr[0, 1]
    h = np.interp(t, arr[:, 0], arr[:, 1])
    lo, hi = t < arr[0, 0], t > arr[-1, 0]
    s0 = (arr[1, 1] - arr[0, 1]) / (arr[1, 0] - arr[0, 0])
    s1 = (arr[-1, 1] - arr[-2, 1]) / (arr[-1, 0] - arr[-2, 0])
    h[lo] = arr[0, 1] + s0 * (t[lo] - arr[0, 0])
    h[hi] = arr[-1, 1] + s1 * (t[hi] - arr[-1, 0])
    return h


def time_warp(
    motion: Motion, pairs: Pairs, target_frames: int | None = None, fps: float | None = None
) -> Motion:
    """The clip re-timed: output frame t is ``motion`` at h(t), h through ``pairs``.

    Units: each pair is (t_ref, t_other) with t_ref in OUTPUT frames (the reference's, at
    ``fps``) and t_other in ``motion``'s own frames — what :func:`suggest_warp` returns, so
    ``time_warp(other, suggest_warp(ref, other), fps=ref.fps)`` lasts as long as ``ref``
    whatever the two frame rates. ``fps``: the output's frame rate (default ``motion``'s,
    right only when both clips share it). ``target_frames``: output length; by default up
    to the last pair's t_ref. Times past either end of ``motion`` hold its first or last
    frame.
    """
    arr = check_pairs(pairs)
    if target_frames is None:
        target_frames = int(np.floor(arr[-1, 0] + 1e-9)) + 1
    if target_frames < 1:
        raise ValueError(f"target_frames must be at least 1, got {target_frames}")
    if fps is not None and not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    frame_time = motion.frame_time if fps is None else 1.0 / fps
    return sample(motion, warp_function(arr, target_frames), frame_time)


def resample(motion: Motion, fps: float) -> Motion:
    """The clip at another frame rate (same duration), low-passed when the rate drops."""
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    ratio = motion.fps / fps  # source frames per output frame
    n_out = int(np.floor((motion.n_frames - 1) / ratio + 1e-9)) + 1
    return sample(motion, np.arange(n_out) * ratio, 1.0 / fps)


def sample(motion: Motion, h: np.ndarray, frame_time: float) -> Motion:
    """Frames of ``motion`` at fractional times ``h`` (one per output frame)."""
    n = motion.n_frames
    h = np.clip(np.asarray(h, dtype=np.float64), 0.0, n - 1)
    i0 = np.floor(h).astype(np.intp)
    i1 = np.minimum(i0 + 1, n - 1)
    frac = h - i0
    slope = np.abs(np.gradient(h)) if len(h) > 1 else np.ones(1)
    reference = motion.channels[np.rint(h).astype(np.intp)]
    if not (frac > 1e-9).any() and not (slope > 1.0 + 1e-9).any():
        return motion.with_channels(reference, frame_time=frame_time)  # whole frames: exact
    R, t = _filtered_transforms(motion, slope)
    q = R  # (F_out, J, 4) quaternion pairs below
    r0 = Rotation.from_quat(q[i0].reshape(-1, 4))
    r1 = Rotation.from_quat(q[i1].reshape(-1, 4))
    delta = (r0.inv() * r1).as_rotvec()
    w = np.repeat(frac, q.shape[1])[:, None]
    rot = (r0 * Rotation.from_rotvec(delta * w)).as_matrix().reshape(len(h), q.shape[1], 3, 3)
    trans = t[i0] + (t[i1] - t[i0]) * frac[:, None, None]
    return build_motion(motion, rot, trans, reference, frame_time)


def _filtered_transforms(motion: Motion, slope: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per source frame: quaternions (F, J, 4) and translations (F, J, 3), low-passed for the
    steepest compression the warp applies (one σ per warp; a no-op when h' ≤ 1)."""
    smap = SignalMap(motion, "rotvec")
    S = smap.signals
    sigma = (float(slope.max()) - 1.0) / 2.0
    if sigma > 0.05 and motion.n_frames > 1:
        S = gaussian_filter1d(S, sigma, axis=0, mode="nearest")
    R = smap.local_rotations(S)
    n_frames, n_joints = R.shape[:2]
    q = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat().reshape(n_frames, n_joints, 4)
    return q, smap.local_translations(S)


# -- a short clip played on -------------------------------------------------------------------

#: seconds either side of a candidate seam whose poses are compared (its motion, not a pose)
SEAM_SECONDS = 0.05
#: a cycle spans at least this fraction of the clip
SHORTEST_CYCLE = 0.5


def looped(motion: Motion, n_frames: int) -> tuple[Motion, np.ndarray]:
    """``motion`` played on to ``n_frames``: its frames up to b, then its cycle a … b−1 over
    and over, a and b the frames whose poses and motions come nearest over a cycle of at
    least half the clip (a walk's steps; the best seam a clip that is no cycle has). Each
    lap starts where and as the body would at frame b of the lap before: moved on and
    turned about the up axis by the cycle's own turn (a walk round a bend keeps bending).
    Also (n_frames,) each frame's frame in ``motion``."""
    n = motion.n_frames
    if n_frames <= n or n < 4:
        return motion, np.minimum(np.arange(n_frames), n - 1)
    a, b = seam(motion)
    t = np.arange(n_frames)
    own = np.where(t < b, t, a + (t - b) % (b - a))
    up_axis = guess_units(motion).up_axis
    up = "xyz".index(up_axis)
    j = body_root(motion)
    yaw = heading(motion, up, facing_axis(motion, up, j), j)
    turn = float(yaw[b] - yaw[a])
    body = motion.world_fl()[1][:, j, :]  # (3, F) the body root's world positions
    cycle = motion.with_channels(motion.channels[a:b])
    laps, angle, end = [motion.channels[:b]], 0.0, body[:, b]
    for _ in range(-(-(n_frames - b) // (b - a))):
        angle += turn
        shift = end - _yawed(body[:, a], angle, up)
        shift[up] = 0.0
        laps.append(turned(cycle, (j, angle, shift), up_axis).channels)
        end = _yawed(body[:, b], angle, up) + shift  # where the next lap starts
    return motion.with_channels(np.concatenate(laps)[:n_frames]), own


def _yawed(point: np.ndarray, angle: float, up: int) -> np.ndarray:
    """(3,) ``point`` turned by ``angle`` about the up axis through the origin (as
    :func:`~.signals.turned` turns a clip)."""
    h1, h2 = (k for k in range(3) if k != up)
    out = np.array(point, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    out[h1], out[h2] = c * point[h1] - s * point[h2], s * point[h1] + c * point[h2]
    return out


def seam(motion: Motion) -> tuple[int, int]:
    """(a, b), b − a at least SHORTEST_CYCLE of the clip: frame b's pose and motion (the
    frames about it) nearest frame a's, so playing a after b − 1 is one more step."""
    n = motion.n_frames
    f = _features(motion, motion)[0]
    step = max(1, n // 1500)  # a cost matrix of at most 1,500² samples
    f = f[::step]
    m, w = len(f), max(1, round(SEAM_SECONDS * motion.fps / step))
    if m <= 2 * w + 1:
        return 0, n - 1
    sq = (f * f).sum(1)
    cost = np.maximum(sq[:, None] + sq[None, :] - 2.0 * f @ f.T, 0.0)
    around = np.zeros((m - 2 * w, m - 2 * w))  # cost summed along each diagonal's window
    for d in range(2 * w + 1):
        around += cost[d : m - 2 * w + d, d : m - 2 * w + d]
    i, j = np.meshgrid(np.arange(w, m - w), np.arange(w, m - w), indexing="ij")
    apart = (j - i) * step >= SHORTEST_CYCLE * n
    if not apart.any():
        return 0, n - 1
    k = np.argmin(np.where(apart, around, np.inf))
    return int(i.flat[k]) * step, int(j.flat[k]) * step


def _matching_stretch(reference: Motion, other: Motion) -> tuple[Motion, int]:
    """``other``'s :func:`best_stretch` as a clip as long as ``reference``, and its first
    frame (both at the reference's rate)."""
    start = best_stretch(reference, other)
    return other.with_channels(other.channels[start : start + reference.n_frames]), start


def best_stretch(reference: Motion, other: Motion) -> int:
    """The first frame of ``other``'s stretch as long as ``reference`` (same frame rate, and
    longer) whose poses come nearest the reference's, frame for frame."""
    fa, fb = _features(reference, other)
    n, last = len(fa), len(fb) - len(fa)
    step = max(1, n // 500)  # a few hundred frames compare a stretch as well as all of them
    fa = fa[::step]

    def cost(s: int) -> float:
        return float(((fb[s : s + n : step] - fa) ** 2).sum())

    stride = max(1, last // 2000)  # every stride-th start, then the frames about the best
    best = min(range(0, last + 1, stride), key=cost)
    return min(range(max(0, best - stride), min(last, best + stride) + 1), key=cost)


# -- dynamic time warping ----------------------------------------------------------------------


def suggest_warp(
    reference: Motion, other: Motion, max_pairs: int = 32
) -> list[tuple[float, float]]:
    """(t_ref, t_other) frame pairs aligning ``other`` to ``reference`` (for :func:`time_warp`):
    t_ref in ``reference``'s frames, t_other in ``other``'s own frames (any two frame rates;
    pass ``fps=reference.fps`` to time_warp).

    Slope-limited dynamic time warping (local slope between 1/2 and 2) on pose features (local
    joint rotations of the joints the clips share, except the root's heading), both ends
    matched; the path is reduced to a few editable pairs (Douglas–Peucker, 1 frame tolerance).
    """
    fa, fb = _features(reference, other)
    ratio = other.fps / reference.fps
    if abs(ratio - 1.0) > 1e-6:  # compare at the reference's rate
        src = np.arange(other.n_frames) / ratio
        grid = np.arange(int(np.floor(src[-1] + 1e-9)) + 1)
        fb = np.stack([np.interp(grid, src, col) for col in fb.T], axis=1)
    step = max(1, int(np.ceil(np.sqrt(len(fa) * len(fb) / 4e6))))
    path = _dtw(fa[::step], fb[::step]) * step
    path = np.minimum(path, [len(fa) - 1, len(fb) - 1])
    path[-1] = (len(fa) - 1, len(fb) - 1)
    ref_t, other_t = _mean_path(path)
    keep = _simplify(ref_t, other_t, 1.0, max_pairs)
    pairs = [(float(ref_t[k]), float(other_t[k] * ratio)) for k in keep]
    return _strictly_increasing(pairs)


def suggest_pins(reference: Motion, other: Motion) -> list[tuple[float, float]]:
    """:func:`suggest_warp`'s pairs for a clip of any length that pins can hold: a clip over
    twice the reference's length is matched on its best stretch (:func:`best_stretch`), the
    pairs in its own frames; one under half its length cannot be pinned (pins cannot loop a
    clip: warp "auto" plays it on in its cycles), and says so."""
    ratio = reference.fps / other.fps  # other's frames at the reference's rate, per own frame
    at_rate = other if abs(ratio - 1.0) <= 1e-6 else resample(other, reference.fps)
    n_ref, n_other = reference.n_frames, at_rate.n_frames
    if 2 * n_other < n_ref:
        raise ValueError(
            f"the other clip ({n_other} frames at this clip's rate) is under half this clip's "
            f"{n_ref}: pins cannot loop it; use warp auto, which plays it on in its cycles"
        )
    if n_other <= 2 * n_ref:
        return suggest_warp(reference, other)
    stretch, start = _matching_stretch(reference, at_rate)
    return [(a, (b + start) / ratio) for a, b in suggest_warp(reference, stretch)]


def _features(a: Motion, b: Motion) -> tuple[np.ndarray, np.ndarray]:
    shared = [n for n in a.skeleton.names if n in b.skeleton.names]
    ia = [a.skeleton.index(n) for n in shared if a.skeleton.parents[a.skeleton.index(n)] >= 0]
    ib = [b.skeleton.index(a.skeleton.names[j]) for j in ia]
    if not ia:
        raise ValueError("the clips share no joint names below the root; give warp pairs")
    fa = a.local_matrices()[:, ia].reshape(a.n_frames, -1)  # gathered: a copy
    mean = fa.mean(axis=0)
    if b is a:  # one clip's own features (a seam within it)
        fa -= mean
        return fa, fa
    fb = b.local_matrices()[:, ib].reshape(b.n_frames, -1)
    return fa - mean, fb - mean


def _dtw(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Path (k, 2) of slope-limited DTW (steps (1,1), (1,2), (2,1)) from (0,0) to the end."""
    n, m = len(a), len(b)
    cost = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    np.maximum(cost, 0.0, out=cost)
    D = np.full((n, m), np.inf)
    move = np.zeros((n, m), dtype=np.int8)
    D[0, 0] = cost[0, 0]
    for i in range(1, n):
        diag = np.full(m, np.inf)
        diag[1:] = D[i - 1, :-1]
        skip_b = np.full(m, np.inf)  # (i-1, j-2) then (i, j-1)
        skip_b[2:] = D[i - 1, :-2] + cost[i, 1:-1]
        skip_a = np.full(m, np.inf)  # (i-2, j-1) then (i-1, j)
        if i >= 2:
            skip_a[1:] = D[i - 2, :-1] + cost[i - 1, 1:]
        choices = np.stack([diag, skip_b, skip_a])
        move[i] = np.argmin(choices, axis=0)
        D[i] = cost[i] + choices[move[i], np.arange(m)]
    if not np.isfinite(D[-1, -1]):
        raise ValueError(
            f"the clips' lengths ({n} and {m} frames at the compared rate) differ by more than "
            "2×; dynamic time warping cannot match them end to end — give warp pairs"
        )
    path = [(n - 1, m - 1)]
    i, j = n - 1, m - 1
    while (i, j) != (0, 0):
        k = move[i, j]
        if k == 0:
            i, j = i - 1, j - 1
        elif k == 1:
            path.append((i, j - 1))
            i, j = i - 1, j - 2
        else:
            path.append((i - 1, j))
            i, j = i - 2, j - 1
        path.append((i, j))
    return np.array(path[::-1], dtype=np.float64)


def _mean_path(path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ref = np.unique(path[:, 0])
    other = np.array([path[path[:, 0] == r, 1].mean() for r in ref])
    return ref, other


def _simplify(x: np.ndarray, y: np.ndarray, tol: float, max_points: int) -> list[int]:
    """Indices kept by Douglas–Peucker on y(x), tolerance raised until ≤ max_points remain."""
    while True:
        keep = sorted(_dp(x, y, 0, len(x) - 1, tol) | {0, len(x) - 1})
        if len(keep) <= max_points:
            return keep
        tol *= 1.5


def _dp(x, y, a: int, b: int, tol: float) -> set[int]:
    if b <= a + 1:
        return set()
    line = y[a] + (y[b] - y[a]) * (x[a + 1 : b] - x[a]) / (x[b] - x[a])
    err = np.abs(y[a + 1 : b] - line)
    k = int(np.argmax(err))
    if err[k] <= tol:
        return set()
    mid = a + 1 + k
    return {mid} | _dp(x, y, a, mid, tol) | _dp(x, y, mid, b, tol)


def _strictly_increasing(pairs: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out = [pairs[0]]
    for p in pairs[1:]:
        if p[0] > out[-1][0] and p[1] > out[-1][1]:
            out.append(p)
    if len(out) == 1 and len(pairs) > 1:
        out.append(pairs[-1])
    return out


def align_to(reference: Motion, other: Motion, warp="auto") -> Motion:
    """``other`` at ``reference``'s frame rate and length, frame t matching reference frame t.

    ``warp``: "auto" (:func:`suggest_warp`; a clip under half the reference's length is
    :func:`looped` first, one over twice its length cut to its :func:`best_stretch`), a list of
    (t_ref, t_other) pairs in the two clips' own frames, or None for clips already in phase
    (frame t at the same time t; past the end of a shorter clip its last frame is held).
    """
    return alignment(reference, other, warp)[0]


def alignment(reference: Motion, other: Motion, warp="auto") -> tuple[Motion, np.ndarray]:
    """:func:`align_to`'s clip, and the times it took: (F_ref,) for each reference frame the
    time in ``other``'s own frames that aligned frame shows (what a ghost of ``other`` plays)."""
    if isinstance(warp, str) and warp != "auto":
        raise ValueError(f"warp must be 'auto', a list of frame pairs or None; got {warp!r}")
    ratio = reference.fps / other.fps
    own = other
    if abs(ratio - 1.0) > 1e-6:
        other = resample(other, reference.fps)
    n_ref = reference.n_frames
    own_frames = None  # each frame of a looped or cut ``other``: its frame in the clip
    if warp is None:
        pairs = [(0.0, 0.0)]
    elif isinstance(warp, str):
        # beyond the warp's slopes of 1/2 and 2: a short clip played on in its cycles, a long
        # one's stretch that best matches the reference
        if 2 * other.n_frames < n_ref:
            other, own_frames = looped(other, n_ref)
        elif other.n_frames > 2 * n_ref:
            other, start = _matching_stretch(reference, other)
            own_frames = np.arange(start, start + n_ref)
        pairs = suggest_warp(reference, other)
    else:
        pairs = [(a, b * ratio) for a, b in check_pairs(warp)]
    h = np.clip(warp_function(pairs, n_ref), 0.0, other.n_frames - 1)
    if own_frames is not None:
        whole = np.floor(h).astype(np.intp)
        h = own_frames[whole] + (h - whole)
    h = np.minimum(h / ratio, own.n_frames - 1)
    if warp is None and other.n_frames == n_ref:
        return other, h
    return time_warp(other, pairs, target_frames=n_ref, fps=reference.fps), h

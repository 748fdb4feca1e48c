"""Foot metrics: how well a clip keeps its feet planted, measured at a fixed 30 fps in cm/mm.

Measuring at one rate makes clips of any frame rate comparable (slide per frame at 120 fps
is a quarter of slide per frame at 30 fps). Positions are resampled linearly in time; a
planted point's, for its slide and float, within its own contact's frames (see
_held_within).
"""

from __future__ import annotations

import numpy as np

from ..motion.roles import find_feet, find_roles, leg_joints, leg_length
from ..motion.units import guess_units
from .contacts import Contacts, JointPaths, detect_contacts
from .posture import (
    knee_past_range,
    knee_swing,
    pelvis_drop,
    stride_swing_ratio,
    travel_direction,
)

METRIC_FPS = 30.0
# In leg lengths (thigh + shin), so a child's rig and one in mm are judged alike; the cm
# figures are for an 80 cm leg.
SKATE_HEIGHT = 0.0625  # legs (5 cm)
SKATE_SPEED = 0.625  # legs/s (50 cm/s)
# frames per block where the metrics read a reference's translations whole (a 31-joint
# block is 6 MB)
METRIC_BLOCK = 8192


def foot_metrics(motion, reference=None, contacts: Contacts | None = None, feet=None) -> dict:
    """Foot-contact quality of ``motion``; contacts and ground from ``reference`` when given.

    Keys (all at 30 fps):

    - ``slide_mean_cm``, ``slide_p95_cm``: horizontal travel of the planted point (the heel
      while the heel is planted, else the toe) per frame between planted frames, cm/frame.
    - ``penetration_max_mm``, ``penetration_mean_mm``: depth of heel and toe points below
      their planted height above the ground, on every frame (mean over all point-frames).
    - ``float_mean_mm``: height of the planted point above its planted height during contact.
    - ``skate_ratio``: fraction of foot-frame pairs with the toe below 1/16 of a leg length
      (5 cm) in both frames and moving horizontally faster than 0.625 legs/s (0.5 m/s).
    - ``jitter_cm``: mean magnitude of the third difference of joint positions, cm/frame³.
    - ``deviation_cm``, ``deviation_upper_cm``, ``deviation_legs_cm`` (with a reference of
      the same length): mean distance per joint from the reference with each clip's root
      translation removed (the pose, not where it walked), all / upper body / legs;
      ``root_height_change_cm``: mean absolute change of the root height.
    - ``bone_length_change``: largest relative change of a bone's length from the rest
      skeleton's (or the reference's) — IK must not stretch bones.
    - ``root_travel_cm`` (and ``reference_root_travel_cm``): horizontal path of the root.
    - ``contact_frames``, ``frames``: counts at 30 fps.
    """
    if reference is not None and contacts is None and reference.n_frames != motion.n_frames:
        raise ValueError(
            f"the reference has {reference.n_frames} frames and the clip "
            f"{motion.n_frames}: contacts from the reference cannot label it"
        )
    base = reference if reference is not None else motion
    units = guess_units(base)
    if feet is None or isinstance(feet, dict):
        feet = find_feet(base, feet)
    if contacts is None:
        contacts = detect_contacts(base, feet, units)
    if contacts.n_frames != motion.n_frames:
        raise ValueError(
            f"contacts cover {contacts.n_frames} frames, the clip has {motion.n_frames}"
        )
    cm = units.scale_to_cm
    paths = JointPaths(motion)
    toes = [paths.toe(f) for f in feet]
    times, x, at = _sample_times(motion)
    index = np.clip(np.round(x).astype(int), 0, motion.n_frames - 1)
    legs_cm = (leg_length(base, feet) or units.body_length) * cm
    out = _foot_terms(contacts, feet, (paths, toes, x, at), index, cm, legs_cm)
    out["jitter_cm"] = _jitter(paths, at, cm)
    # The pelvis is the "root" measured: a static helper root above it (Reference,
    # RL_BoneRoot) never travels.
    root = find_roles(base).pelvis or 0
    out["root_travel_cm"] = _travel(_at(paths(root), at) * cm, contacts.up_index)
    out["bone_length_change"] = _bone_change(motion, base, paths)
    if reference is not None:
        ref_paths = JointPaths(reference)
        at_r = _sample_times(reference)[2]
        root_r = _at(ref_paths(root), at_r) * cm
        out["reference_root_travel_cm"] = _travel(root_r, contacts.up_index)
        if reference.n_frames == motion.n_frames:
            clips = (paths, at, ref_paths, at_r, cm)
            out.update(_deviation(motion, clips, feet, contacts.up_index, root))
    out["frames"] = len(times)
    return out


def _sample_times(motion) -> tuple[np.ndarray, np.ndarray, _Places | None]:
    """(times of the METRIC_FPS samples, their places in the clip's own frames, those places
    where the positions are resampled: None where the samples are the frames, a 30 fps clip
    or one frame)."""
    if abs(motion.fps - METRIC_FPS) < 1e-6 or motion.n_frames < 2:
        times = np.arange(motion.n_frames) / motion.fps
        return times, times * motion.fps, None
    times = np.arange(0.0, (motion.n_frames - 1) / motion.fps + 1e-9, 1.0 / METRIC_FPS)
    return times, times * motion.fps, _Places(times * motion.fps)


def _at(P: np.ndarray, x) -> np.ndarray:
    """(T, ...) P (F, ...) linearly interpolated at the frame coordinates x (T,) (or their
    _Places); P itself where x is None (the samples are the frames)."""
    if x is None:
        return P
    return (x if isinstance(x, _Places) else _Places(x))(P)


class _Places:
    """Frame coordinates (T,) and their interpolation weights, made once for the many joints
    resampled at them (the same values as made for each)."""

    def __init__(self, x: np.ndarray):
        self.x, self._weights = x, dict[tuple[int, int], tuple]()

    def __len__(self) -> int:
        return len(self.x)

    def __call__(self, P: np.ndarray) -> np.ndarray:
        if len(P) < 2:
            return P[np.zeros(len(self.x), dtype=int)]
        key = (len(P), P.ndim)
        if key not in self._weights:
            i0 = np.clip(np.floor(self.x).astype(int), 0, len(P) - 2)
            a = (self.x - i0).reshape(-1, *([1] * (P.ndim - 1)))
            self._weights[key] = (i0, i0 + 1, 1 - a, a)
        i0, i1, b, a = self._weights[key]
        return b * P[i0] + a * P[i1]


def _held_within(x: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(T,) the samples' frame coordinates x, each sample whose nearest frame is planted
    (``mask`` (F,)) held within that contact's frames.

    Resampled between frames, a sample half a frame before a contact's first frame or after
    its last is labelled planted (its nearest frame is) but blends in the frame where the
    foot still moves: at 24 fps, whose samples fall between frames, a foot kept exactly
    still on every planted frame slid 0.05 cm/frame (at 30, 60 and 120 fps the samples are
    frames). Held within the contact, the planted point's path is its planted frames'."""
    n = len(mask)
    k = np.clip(np.round(x).astype(int), 0, n - 1)
    frames = np.arange(n)
    starts = mask & ~np.concatenate([[False], mask[:-1]])
    ends = mask & ~np.concatenate([mask[1:], [False]])
    first = np.maximum.accumulate(np.where(starts, frames, 0))
    last = np.minimum.accumulate(np.where(ends, frames, n - 1)[::-1])[::-1]
    return np.where(mask[k], np.clip(x, first[k], last[k]), x)


def _foot_terms(contacts, feet, points, index, cm, legs_cm) -> dict:
    """``points``: the clip's joint paths (JointPaths), its toe points (F, 3) per foot, the
    samples' frame coordinates and those the positions are resampled at (_sample_times)."""
    paths, toes, x, at = points
    up = contacts.up_index
    horiz = [a for a in range(3) if a != up]
    slides, depths, floats, skate = [], [], [], []
    n_contact = 0
    for i, f in enumerate(feet):
        heel_m = contacts.mask(f.name, "heel")[index]
        toe_m = contacts.mask(f.name, "toe")[index]
        clear, held = {}, {}
        for part, native in (("heel", paths(f.ankle)), ("toe", toes[i])):
            p = _at(native, at)
            if part == "toe":
                toe_p = p
            floor = contacts.ground_height(p) + contacts.heights[(f.name, part)]
            clear[part] = (p[:, up] - floor) * cm
            depths.append(np.maximum(0.0, -clear[part]))
            # the planted point as it is on its contact's frames (_held_within)
            q = _at(native, _held_within(x, contacts.mask(f.name, part)))
            floor = contacts.ground_height(q) + contacts.heights[(f.name, part)]
            held[part] = (q, (q[:, up] - floor) * cm)
        point = np.where(heel_m[:, None], held["heel"][0], held["toe"][0])
        planted = heel_m | toe_m
        n_contact += int(planted.sum())
        same = (heel_m[1:] & heel_m[:-1]) | (~heel_m[1:] & ~heel_m[:-1] & toe_m[1:] & toe_m[:-1])
        step = np.linalg.norm(np.diff(point[:, horiz], axis=0), axis=-1) * cm
        slides.append(step[same])
        height = np.where(heel_m, held["heel"][1], held["toe"][1])
        floats.append(np.maximum(0.0, height[planted]))
        toe_speed = np.linalg.norm(np.diff(toe_p[:, horiz], axis=0), axis=-1) * cm * METRIC_FPS
        high = SKATE_HEIGHT * legs_cm
        low = (clear["toe"][1:] < high) & (clear["toe"][:-1] < high)
        skate.append(low & (toe_speed > SKATE_SPEED * legs_cm))
    slide = np.concatenate(slides)
    depth = np.concatenate(depths)
    flt = np.concatenate(floats)
    sk = np.concatenate(skate)
    return {
        "slide_mean_cm": float(slide.mean()) if len(slide) else 0.0,
        "slide_p95_cm": float(np.percentile(slide, 95)) if len(slide) else 0.0,
        "penetration_max_mm": float(depth.max() * 10) if len(depth) else 0.0,
        "penetration_mean_mm": float(depth.mean() * 10) if len(depth) else 0.0,
        "float_mean_mm": float(flt.mean() * 10) if len(flt) else 0.0,
        "skate_ratio": float(sk.mean()) if len(sk) else 0.0,
        "contact_frames": n_contact,
    }


def _jitter(paths: JointPaths, at: _Places | None, cm: float) -> float:
    """Mean magnitude of the positions' third difference, cm/frame³ (at the samples)."""
    n = paths.n_frames if at is None else len(at)
    if n < 4:
        return 0.0
    # each (sample, joint)'s magnitude, made a joint at a time: the same array, so the same
    # mean, as from the whole (T, J, 3) positions (and the passes over them: several times
    # the channels on a long clip)
    dist = np.empty((n - 3, paths.n_joints))
    for j in range(paths.n_joints):
        dist[:, j] = np.linalg.norm(np.diff(_at(paths(j), at) * cm, n=3, axis=0), axis=-1)
    return float(dist.mean())


def _travel(root_cm: np.ndarray, up: int) -> float:
    horiz = [a for a in range(3) if a != up]
    return float(np.linalg.norm(np.diff(root_cm[:, horiz], axis=0), axis=-1).sum())


def _bone_change(motion, base, paths: JointPaths | None = None) -> float:
    sk = motion.skeleton
    child = np.flatnonzero(sk.parents >= 0)
    # the base's rest lengths a block of frames at a time, then a bone at a time: the (F, J,
    # 3) positions and translations and the (F, k, 3) bones were made whole for a max (5x
    # the channels); the (3, J, F) translations are made for this and let go:
    # base.local_translations() kept them on the reference (the window's clip)
    pieces = base.joint_pieces("local_translations_fl")
    # frames contiguous, as the norms of the (F, k, 3) view of the (3, J, F) translations
    # were: their mean over frames is the same pairwise sum
    norms = np.empty((len(child), pieces[0].shape[-1])).T
    for first in range(0, len(norms), METRIC_BLOCK):
        f = slice(first, first + METRIC_BLOCK)
        local_t = np.stack([p[:, f] for p in pieces], axis=1)
        norms[f] = np.linalg.norm(local_t.transpose(2, 1, 0)[:, child], axis=-1)
    rest = norms.mean(axis=0)  # the whole (F, k) array's mean: as it was computed
    del norms
    ok = rest > 1e-6
    if not ok.any():
        return 0.0
    paths = JointPaths(motion) if paths is None else paths
    worst = []
    for i in np.flatnonzero(ok):  # a bone at a time
        c = int(child[i])
        length = np.linalg.norm(paths(c) - paths(int(sk.parents[c])), axis=-1)
        worst.append(np.max(np.abs(length / rest[i] - 1.0)))
    return float(np.max(worst))


def _deviation(motion, clips, feet, up, root: int = 0) -> dict:
    """``clips``: the clip's JointPaths and where they are resampled (_sample_times), the
    reference's, and cm per file unit."""
    paths, at, ref_paths, at_r, cm = clips
    legs = leg_joints(motion.skeleton, feet)
    n = paths.n_frames if at is None else len(at)
    dist = np.empty((n, paths.n_joints))  # (T, J); the root itself is 0
    root_p = _at(paths(root), at) * cm
    root_r = _at(ref_paths(root), at_r) * cm
    for j in range(paths.n_joints):  # a joint at a time: the (T, J, 3) arrays were 5x
        rel = _at(paths(j), at) * cm - root_p
        rel_r = _at(ref_paths(j), at_r) * cm - root_r
        dist[:, j] = np.linalg.norm(rel - rel_r, axis=-1)
    body = _below(motion.skeleton.parents, root)  # not the root, nor helpers above it
    upper = ~legs & body
    height, ref_height = root_p[:, up], root_r[:, up]
    return {
        "deviation_cm": float(dist[:, body].mean()) if body.any() else 0.0,
        "deviation_upper_cm": float(dist[:, upper].mean()) if upper.any() else 0.0,
        "deviation_legs_cm": float(dist[:, legs].mean()) if legs.any() else 0.0,
        "root_height_change_cm": float(np.abs(height - ref_height).mean()),
    }


def _below(parents: np.ndarray, root: int) -> np.ndarray:
    """(J,) mask of the joints strictly below ``root``."""
    mask = np.zeros(len(parents), dtype=bool)
    for j, p in enumerate(parents):
        if p >= 0 and (p == root or mask[p]):
            mask[j] = True
    return mask


def posture_metrics(motion, reference) -> dict:
    """How the body's posture changed from ``reference`` (same skeleton and length), with
    :mod:`.posture`'s measures:

    - ``pelvis_drop_cm``: mean of how much lower the pelvis is than the reference's;
    - ``knee_past_range_deg``: the most a knee bends past the reference's own flexion range
      (about the reference's hinge: backwards past straight, or further than it ever bent);
    - ``knee_swing_ratio``: the knees' fore-aft swing relative to the pelvis, along the
      reference's travel, over the reference's;
    - ``stride_swing_ratio``: the same per stride along the body's heading, median over
      the reference's strides (NaN without one): a crouch, a stop or a turn, which the
      whole-clip range also sees, left out;
    - ``stride_step_ratio``: the same for the ankles (the steps themselves).
    """
    feet = find_feet(reference)
    contacts = detect_contacts(reference, feet)
    direction = travel_direction(reference, guess_units(reference).up_index)
    swing = knee_swing(motion, feet, direction) / max(knee_swing(reference, feet, direction), 1e-9)
    return {
        "pelvis_drop_cm": pelvis_drop(reference, motion),
        "knee_past_range_deg": float(knee_past_range(motion, reference, feet).max(initial=0.0)),
        "knee_swing_ratio": float(swing),
        "stride_swing_ratio": stride_swing_ratio(motion, reference, feet, contacts),
        "stride_step_ratio": stride_swing_ratio(motion, reference, feet, contacts, part=2),
    }

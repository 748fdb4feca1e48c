"""Another rig's clip re-expressed on the reference's skeleton, for mixing (blend, texture).

Exporters disagree on what a joint's zero rotation means: CMU's rest pose stands in a T,
Mixamo's lies along +X, Blender's and Character Creator's bones point along their local +Y
(the rest pose a straight line), Unreal and Xsens stand Z-up. Local rotations of two such rigs
are not comparable, so mixing them band by band (or adding one's details to the other) turned
a walk into a figure lying on the ground. The mixes compare *world* poses instead: the other
clip's world rotations are carried onto the reference's joints by one constant change of frame
per joint, G_ref_j(t) = W · G_other_k(t) · Q_j, and its body's path is carried along.

``W`` turns the other clip's up axis onto the reference's (the heading is the mixes' own
alignment). ``Q_j`` is found from the motions themselves, never from the rest poses (a rest
pose may be a vertical stick): the directions towards the joints nearby, each averaged over the
clip in the joint's own frame, must agree in both clips. The first matched joints below
(``aim``: rigid in the joint's frame, so they fix where its bones point) count fully; the joints
around it within a few bones (``around``: parent, siblings, grandchildren) settle only what the
aim leaves free, the turn about a single bone (a thigh's from where its knee bends). The same
motion in two conventions gives back exactly the change between them (the rig zoo's tests).

A joint of the reference the other clip lacks keeps the reference's mean local rotation here;
the mixes give it the reference's own signals afterwards, and once the clips are in phase what
hangs below such a joint (a twist joint inside a leg) is rehung on the reference's own
(:func:`rehung`), so it stays where the other clip put it.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise

import numpy as np

from ..motion.motion import Motion, motion_from_local
from ..motion.rotations import mean_quaternions, rotation_between
from ..motion.units import guess_units
from .matching import check_shared, joint_matches, matched

#: what the joints around a joint weigh against its aim (only the freedom the aim leaves counts)
AROUND_WEIGHT = 1e-3
#: tree distance of the joints around a joint that settle its turn about its bone
AROUND_BONES = 3
#: frames read for the joints' average directions (spread over the clip)
SAMPLE_FRAMES = 600
#: rest poses whose matched bones agree this well (degrees) mix their rotations as they are
REST_AGREEMENT_DEG = 25.0


def on_reference(
    reference: Motion,
    other: Motion,
    what: str = "blend",
    needed: Sequence[int] | None = None,
    carried_from: Motion | None = None,
) -> Motion:
    """``other`` ready to mix with ``reference``: on the reference's joint names and unit
    (:func:`~.matching.matched`) when the two rigs' rotations mean the same
    (:func:`one_convention`), else re-expressed on the reference's skeleton, its frames and
    timing its own. Raises ValueError naming both clips when they share too little.

    ``carried_from``: a clip on the reference's skeleton (the unedited clip an edit of it
    started from) whose motion the change of frames is read from instead, so the carried
    clip stays the same while earlier operations edit the reference."""
    source = reference if carried_from is None else carried_from
    if source.skeleton.names != reference.skeleton.names:
        raise ValueError("carried_from must be on the reference's skeleton")
    matches = joint_matches(source, other)
    empty = not source.n_frames or not other.n_frames  # no motion to read frames from
    if empty or one_convention(source, other, matches):
        return matched(reference, other, what, needed)
    check_shared(source, other, matches, what, needed)
    return _carried(source, other, matches)


def lacking(reference: Motion, other: Motion) -> list[int]:
    """The reference's joints ``other`` has nothing to give (no joint of that name or role)."""
    found = joint_matches(reference, other)
    return [j for j in range(reference.skeleton.n_joints) if j not in found]


def one_convention(reference: Motion, other: Motion, matches: dict[int, int] | None = None) -> bool:
    """Whether the two clips' local rotations mean the same: one tree, the same up axis, rest poses
    (all rotations zero) whose matched bones point the same ways, within REST_AGREEMENT_DEG
    (different performers' clips from one exporter: up to 13° on the free clips; a T- and an
    A-pose differ by 45°, a rest pose lying down or along local +Y by 90° and more)."""
    if matches is None:
        matches = joint_matches(reference, other)
    if not _same_tree(reference.skeleton.parents, other.skeleton.parents, matches):
        return False
    if not np.array_equal(guess_units(reference).up_vector, guess_units(other).up_vector):
        return False
    ours, theirs = rest_positions(reference.skeleton), rest_positions(other.skeleton)
    parents = reference.skeleton.parents
    cos_limit = np.cos(np.radians(REST_AGREEMENT_DEG))
    for j, k in matches.items():
        for m in _first_matched_below(parents, j, matches):
            a, b = ours[m] - ours[j], theirs[matches[m]] - theirs[k]
            na, nb = np.linalg.norm(a), np.linalg.norm(b)
            if na > 0 and nb > 0 and a @ b < cos_limit * na * nb:
                return False
    return True


def _same_tree(ours: np.ndarray, theirs: np.ndarray, matches: dict[int, int]) -> bool:
    """Whether each matched joint hangs on the match of its parent (a local rotation is
    relative to the parent: a twist joint or a helper root between them changes it)."""
    for j, k in matches.items():
        p, q = int(ours[j]), int(theirs[k])
        if (p < 0) != (q < 0) or (p >= 0 and matches.get(p) != q):
            return False
    return True


def rest_positions(skeleton) -> np.ndarray:
    """(J, 3) where the joints stand with every rotation zero (every frame the world's)."""
    out = np.zeros((skeleton.n_joints, 3))
    for j, p in enumerate(skeleton.parents):
        out[j] = skeleton.offsets[j] + (out[p] if p >= 0 else 0.0)
    return out


# -- the change of frame per joint ----------------------------------------------------------------


class _Views:
    """A clip's world transforms on a spread of frames, and its joints' average directions
    towards others, each in its own frame."""

    def __init__(self, motion: Motion, n_sample: int):
        frames = np.unique(np.linspace(0, motion.n_frames - 1, n_sample).round().astype(int))
        self.R = np.asarray(motion.global_matrices())[frames]  # (S, J, 3, 3)
        self.p = np.asarray(motion.global_positions())[frames]  # (S, J, 3)

    def direction(self, j: int, m: int) -> np.ndarray:
        """(3,) the mean over the frames of the unit direction from joint j to joint m, in
        j's frame; its length says how steady it is (1: rigid)."""
        d = np.einsum("sji,sj->si", self.R[:, j], self.p[:, m] - self.p[:, j])
        n = np.linalg.norm(d, axis=1)
        keep = n > 1e-9 * max(float(n.max(initial=0.0)), 1e-300)
        if not keep.any():
            return np.zeros(3)
        return (d[keep] / n[keep, None]).sum(axis=0) / len(n)


def _frame_changes(reference: Motion, other: Motion, matches: dict[int, int]) -> dict:
    """Q_j (3, 3) for each matched reference joint j: reference frame → other's frame."""
    sk = reference.skeleton
    n = min(SAMPLE_FRAMES, max(reference.n_frames, 1), max(other.n_frames, 1))
    ref, oth = _Views(reference, n), _Views(other, n)
    tree = _neighbours(sk.parents)
    out: dict[int, np.ndarray] = {}
    for j in range(sk.n_joints):
        if j not in matches:
            continue
        aim = _first_matched_below(sk.parents, j, matches)
        around = [m for m in tree[j] if m in matches and m not in aim and m != j]
        pairs = []
        for m, weight in [(m, 1.0) for m in aim] + [(m, AROUND_WEIGHT) for m in around]:
            a = ref.direction(j, m)
            b = oth.direction(matches[j], matches[m])
            w = weight * np.linalg.norm(a) * np.linalg.norm(b)
            if w > 0:
                pairs.append((a, b, w))
        if not aim:  # a joint whose children match nothing (toes, a head): where its bone points
            a, b = _bones(sk, j, other.skeleton, matches[j])
            if a is not None and b is not None:
                pairs.append((a, b, 1.0))
        p = int(sk.parents[j])
        out[j] = _wahba(pairs) if pairs else out.get(p, np.eye(3))
    return out


def _bones(ours, j: int, theirs, k: int) -> tuple:
    """(3,) where joint ``j``'s bone points in its frame, and where ``k``'s does in the other
    skeleton's: their End Sites' directions when both have some (a head's top: what else
    hangs on it, a face, differs between rigs), else their children's and End Sites' (None
    for a joint with neither)."""
    both_ends = all(any(e.parent == i for e in s.end_sites) for s, i in ((ours, j), (theirs, k)))
    return _bone(ours, j, both_ends), _bone(theirs, k, both_ends)


def _bone(skeleton, j: int, ends_only: bool) -> np.ndarray | None:
    tips = [np.asarray(e.offset, dtype=float) for e in skeleton.end_sites if e.parent == j]
    if not ends_only:
        tips += [skeleton.offsets[c] for c in range(skeleton.n_joints) if skeleton.parents[c] == j]
    units = [t / np.linalg.norm(t) for t in tips if np.linalg.norm(t) > 0]
    if not units:
        return None
    total = np.sum(units, axis=0)
    return total if np.linalg.norm(total) > 1e-9 else None


def _wahba(pairs: list) -> np.ndarray:
    """The rotation Q taking each a onto its b best, by weight (Kabsch)."""
    H = sum(w * np.outer(b / np.linalg.norm(b), a / np.linalg.norm(a)) for a, b, w in pairs)
    U, _s, Vt = np.linalg.svd(np.asarray(H))
    d = np.sign(np.linalg.det(U @ Vt)) or 1.0
    return U @ np.diag([1.0, 1.0, d]) @ Vt


def _first_matched_below(parents: np.ndarray, j: int, matches) -> list[int]:
    """The matched joints below ``j`` reached through unmatched ones only."""
    out, todo = [], [k for k in range(len(parents)) if parents[k] == j]
    while todo:
        k = todo.pop()
        if k in matches:
            out.append(k)
        else:
            todo.extend(c for c in range(len(parents)) if parents[c] == k)
    return out


def _neighbours(parents: np.ndarray) -> list[set[int]]:
    """Per joint, the joints within AROUND_BONES bones of it (itself included)."""
    links: list[list[int]] = [[] for _ in parents]
    for k, p in enumerate(parents):
        if p >= 0:
            links[k].append(int(p))
            links[int(p)].append(k)
    out = []
    for j in range(len(parents)):
        near, edge = {j}, [j]
        for _ in range(AROUND_BONES):
            edge = [m for k in edge for m in links[k] if m not in near]
            near.update(edge)
        out.append(near)
    return out


# -- the other clip carried over ------------------------------------------------------------------


def _carried(reference: Motion, other: Motion, matches: dict[int, int]) -> Motion:
    """``other``'s motion on ``reference``'s skeleton (see the module's docstring)."""
    sk = reference.skeleton
    ours, theirs = guess_units(reference), guess_units(other)
    W = _up_turn(theirs.up_vector, ours.up_vector)
    Q = _frame_changes(reference, other, matches)
    G_other = np.asarray(other.global_matrices())
    F = other.n_frames
    mean_local = _mean_local_rotations(reference)
    G = np.empty((F, sk.n_joints, 3, 3))
    L = np.empty_like(G)
    for j in range(sk.n_joints):
        p = int(sk.parents[j])
        if j in matches:
            G[:, j] = W @ G_other[:, matches[j]] @ Q[j]
            L[:, j] = G[:, j] if p < 0 else np.swapaxes(G[:, p], 1, 2) @ G[:, j]
        else:
            L[:, j] = mean_local[j]
            G[:, j] = L[:, j] if p < 0 else G[:, p] @ L[:, j]
    T = np.repeat(reference.local_translations().mean(axis=0)[None], F, axis=0)
    _carry_body(reference, other, matches, G, T, W * (theirs.scale_to_cm / ours.scale_to_cm))
    out = motion_from_local(reference, L, T, frame_time=other.frame_time)
    return Motion.from_arrays(sk, out.frame_time, out.channels, copy=False, source=other.source)


def _up_turn(theirs: np.ndarray, ours: np.ndarray) -> np.ndarray:
    """(3, 3) the shortest turn of up vector ``theirs`` onto ``ours`` (a half turn about a
    level axis for opposite ones: the mixes turn the heading afterwards)."""
    if float(theirs @ ours) < -0.5:
        level = np.roll(np.abs(ours), 1)  # an axis perpendicular to the unit axis ``ours``
        return 2.0 * np.outer(level, level) - np.eye(3)
    return rotation_between(theirs[None], ours[None])[0]


def _mean_local_rotations(motion: Motion) -> np.ndarray:
    """(J, 3, 3) each joint's mean local rotation over the clip."""
    from scipy.spatial.transform import Rotation

    q = motion.local_quaternions(keep=False)
    return Rotation.from_quat(mean_quaternions(q)).as_matrix()


def _carry_body(reference, other, matches, G: np.ndarray, T: np.ndarray, M: np.ndarray) -> None:
    """Set the translation of the reference's body root in ``T`` (F, J, 3) so it goes where
    the other clip's goes (its world position by ``M``: the up turn and the unit ratio), under
    whatever still helpers the reference has above it."""
    from .signals import body_root

    j = body_root(reference)
    if j not in matches:
        return
    target = np.asarray(other.global_positions())[:, matches[j]] @ M.T  # (F, 3)
    parents = reference.skeleton.parents
    chain = [int(parents[j])]  # the body root's parent up to the skeleton's root
    while chain[-1] >= 0:
        chain.append(int(parents[chain[-1]]))
    chain = chain[-2::-1]
    if not chain:
        T[:, j] = target
        return
    place = T[:, chain[0]].copy()  # the parent's world position, down the chain
    for parent, k in pairwise(chain):
        place += np.einsum("fij,fj->fi", G[:, parent], T[:, k])
    T[:, j] = np.einsum("fji,fj->fi", G[:, chain[-1]], target - place)


# -- joints the other clip lacks between joints it has --------------------------------------------


def hanging(reference: Motion, missing: Sequence[int]) -> list[int]:
    """The joints of ``missing`` (the reference's, :func:`lacking`) that others the other clip
    has hang below: a twist joint between a thigh and a knee, a helper above the pelvis."""
    parents = reference.skeleton.parents
    gone = set(int(j) for j in missing)
    out = set()
    for k in range(len(parents)):
        if k in gone:
            continue
        p = int(parents[k])
        while p >= 0 and p in gone:  # every missing joint between k and its nearest given one
            out.add(p)
            p = int(parents[p])
    return sorted(out)


def rehung(reference: Motion, carried: Motion, joints: Sequence[int]) -> Motion:
    """``carried`` (on the reference's skeleton, in phase with it: one frame each) with the
    reference's own local rotations on ``joints`` (:func:`hanging`), each child's rotation
    (and its translation channels) turned back so its world pose is the carried one: the
    mixes give such joints the reference's own motion, and what hangs below stays where the
    other clip put it (a twist joint's child whose bone runs along the twist axis, exactly)."""
    if not len(joints):
        return carried
    sk = reference.skeleton
    L, T = np.array(carried.local_matrices()), np.array(carried.local_translations())
    own = reference.local_matrices()
    for t in sorted(joints):
        back = np.swapaxes(own[:, t], 1, 2) @ L[:, t]  # from the carried turn to the own one
        for c in (c for c in range(sk.n_joints) if sk.parents[c] == t):
            L[:, c] = back @ L[:, c]
            if sk.position_columns[c]:
                T[:, c] = np.einsum("fij,fj->fi", back, T[:, c])
        L[:, t] = own[:, t]
    return motion_from_local(carried, L, T)

"""Find the legs of a skeleton: hip → knee → ankle → toe for each side.

Names first (LeftFoot/LeftToeBase, LeftAnkle/LeftToe, l_ankle, Foot_L, …), structure second
(the lowest End Sites of the rest pose and the chains above them). The toe is a *point*: a
toe joint where the skeleton has one (the ball of the foot, where the foot pivots), else the
ankle's End Site (OptiTrack, Perception Neuron).
"""

from __future__ import annotations

import contextlib
import re
import weakref
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .skeleton import Skeleton

SIDES = ("left", "right")


class FeetError(ValueError):
    """The skeleton's feet could not be found (or the names given do not make legs)."""


@dataclass(frozen=True)
class Foot:
    """One leg. ``toe_joint`` carries the toe point at ``toe_offset`` in its own frame."""

    name: str  # "left" or "right"
    hip: int
    knee: int
    ankle: int
    toe_joint: int  # the toe joint, or the ankle when the toe is an End Site
    toe_offset: tuple[float, float, float]  # (0, 0, 0) for a toe joint

    @property
    def chain(self) -> tuple[int, int, int]:
        return self.hip, self.knee, self.ankle

    def toe_position(self, positions: np.ndarray, matrices: np.ndarray) -> np.ndarray:
        """(F, 3) toe point from global positions (F, J, 3) and matrices (F, J, 3, 3)."""
        offset = np.asarray(self.toe_offset)
        return positions[:, self.toe_joint] + matrices[:, self.toe_joint] @ offset


_ANKLE = ("foot", "ankle")
_TOE = ("toebase", "toe", "toes", "ball", "toe_base")
_SEP = r"[_.\-\s]?"
_PATTERNS = (
    re.compile(rf"^(?P<side>left|right){_SEP}(?P<stem>.+)$", re.IGNORECASE),
    re.compile(rf"^(?P<stem>.+?){_SEP}(?P<side>left|right)$", re.IGNORECASE),
    re.compile(r"^(?P<side>[lr])[_.\-\s](?P<stem>.+)$", re.IGNORECASE),
    re.compile(r"^(?P<stem>.+)[_.\-\s](?P<side>[lr])$", re.IGNORECASE),
    re.compile(r"^(?P<side>[LR])(?P<stem>[A-Z].*)$"),  # LFoot, RToeBase
    re.compile(r"^(?P<side>[lr])(?P<stem>foot|ankle|toes?|toebase)$", re.IGNORECASE),  # lfoot
)


def parse_name(name: str) -> tuple[str | None, str]:
    """(side, stem) of a joint name: "Foot_L" → ("left", "foot"); no side → (None, name)."""
    name = re.split(r"[:|]", name)[-1]  # "mixamorig:LeftFoot", Maya "|root|LeftFoot"
    for pattern in _PATTERNS:
        m = pattern.match(name)
        if m:
            side = m["side"].lower()
            return ("left" if side.startswith("l") else "right"), m["stem"].lower().strip("_.- ")
    return None, name.lower()


def find_feet(skeleton: Skeleton, names: Mapping | None = None) -> tuple[Foot, ...]:
    """The two legs as (left, right) Foot records.

    ``names`` overrides the guess: {"left": "LeftFoot", ...} names each ankle, or
    {"left": {"ankle": "LeftFoot", "toe": "LeftToeBase", "knee": ..., "hip": ...}}.
    Raises FeetError naming what is missing.
    """
    if names is not None:
        return tuple(_foot_from_names(skeleton, side, names.get(side)) for side in SIDES)
    found = _GUESSED.get(skeleton)  # skeletons are immutable: guess once per skeleton
    if found is None:
        found = _feet_by_name(skeleton)
        if found is None:
            found = _feet_by_structure(skeleton)
        _GUESSED[skeleton] = found
    return found


_GUESSED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _foot_from_names(skeleton: Skeleton, side: str, spec) -> Foot:
    if spec is None:
        raise FeetError(f"feet override names no {side!r} foot; give both 'left' and 'right'")
    spec = {"ankle": spec} if isinstance(spec, str) else dict(spec)
    unknown = set(spec) - {"hip", "knee", "ankle", "toe"}
    if unknown or "ankle" not in spec:
        raise FeetError(
            f"{side} foot override: expected keys ankle[, toe, knee, hip], got {sorted(spec)}"
        )
    try:
        idx = {k: skeleton.index(v) for k, v in spec.items()}
    except KeyError as exc:
        raise FeetError(f"{side} foot override: {exc.args[0]}") from None
    toe = idx.get("toe")
    if toe is None:  # the ankle's child joint, else its End Site
        children = skeleton.children(idx["ankle"])
        toe = children[0] if len(children) == 1 else None
    return _build(skeleton, side, idx["ankle"], toe, idx.get("knee"), idx.get("hip"))


def _feet_by_name(skeleton: Skeleton) -> tuple[Foot, ...] | None:
    found = {}
    parsed = [parse_name(n) for n in skeleton.names]
    for side in SIDES:
        ankles = [j for j, (s, stem) in enumerate(parsed) if s == side and stem in _ANKLE]
        if len(ankles) != 1:
            return None
        ankle = ankles[0]
        toes = [c for c in skeleton.children(ankle) if parse_name(skeleton.names[c])[1] in _TOE]
        try:
            found[side] = _build(skeleton, side, ankle, toes[0] if toes else None)
        except FeetError:
            return None
    return found["left"], found["right"]


def _feet_by_structure(skeleton: Skeleton) -> tuple[Foot, ...]:
    """The two lowest End Sites of the rest pose end the legs; the left one is on +left."""
    rest = skeleton.rest_positions()
    up = 1 if np.ptp(rest[:, 1]) >= np.ptp(rest[:, 2]) else 2
    tips = []
    for site in skeleton.end_sites:
        point = rest[site.parent] + np.asarray(site.offset)
        tips.append((point[up], site))
    tips.sort(key=lambda t: t[0])
    feet = []
    for _, site in tips[:2]:
        ankle, toe = _ankle_and_toe(skeleton, site.parent, up)
        with contextlib.suppress(FeetError):
            feet.append(_build(skeleton, "?", ankle, toe, site=site))
    if len(feet) != 2:
        raise FeetError(
            "no feet found: no joints named like LeftFoot/LeftAnkle/l_ankle/Foot_L (one per "
            "side), and the skeleton's lowest End Sites do not end two hip-knee-ankle chains; "
            "name the ankles with feet={'left': 'JointName', 'right': 'JointName'}"
        )
    # Left is the side the figure's left hand points to: up × forward, forward = toe − ankle.
    forward = sum(rest[f.toe_joint] + np.asarray(f.toe_offset) - rest[f.ankle] for f in feet)
    up_vec = np.eye(3)[up]
    left_dir = np.cross(up_vec, forward)
    order = sorted(feet, key=lambda f: -float(rest[f.ankle] @ left_dir))
    return tuple(Foot(side, *_fields(f)) for side, f in zip(SIDES, order, strict=True))


def _fields(f: Foot):
    return f.hip, f.knee, f.ankle, f.toe_joint, f.toe_offset


def _ankle_and_toe(skeleton: Skeleton, joint: int, up: int) -> tuple[int, int | None]:
    # A toe bone points forward (mostly horizontal); a shin points down.
    offset = skeleton.offsets[joint]
    horizontal = np.hypot(*np.delete(offset, up))
    if horizontal > abs(offset[up]) and skeleton.parents[joint] >= 0:
        return int(skeleton.parents[joint]), joint
    return joint, None


def _build(
    skeleton: Skeleton,
    side: str,
    ankle: int,
    toe: int | None,
    knee: int | None = None,
    hip: int | None = None,
    site=None,
) -> Foot:
    parents = skeleton.parents
    knee = int(parents[ankle]) if knee is None else knee
    hip = int(parents[knee]) if hip is None and knee >= 0 else hip
    if knee < 0 or hip is None or hip < 0:
        raise FeetError(f"{side} foot {skeleton.names[ankle]!r} has no knee and hip above it")
    if parents[ankle] != knee or parents[knee] != hip:
        raise FeetError(
            f"{side} leg: {skeleton.names[hip]} → {skeleton.names[knee]} → "
            f"{skeleton.names[ankle]} is not a parent chain"
        )
    if toe is not None:
        return Foot(side, hip, knee, ankle, toe, (0.0, 0.0, 0.0))
    if site is None:
        sites = [s for s in skeleton.end_sites if s.parent == ankle]
        if not sites:
            raise FeetError(f"{side} foot {skeleton.names[ankle]!r} has no toe joint or End Site")
        site = sites[0]
    return Foot(side, hip, knee, ankle, ankle, tuple(float(v) for v in site.offset))


def leg_joints(skeleton: Skeleton, feet: tuple[Foot, ...]) -> np.ndarray:
    """Every joint at or below the feet's hips (the legs), as a boolean mask (J,)."""
    mask = np.zeros(skeleton.n_joints, dtype=bool)
    mask[[f.hip for f in feet]] = True
    for j, p in enumerate(skeleton.parents):
        if p >= 0 and mask[p]:
            mask[j] = True
    return mask

"""Skeleton roles: pelvis, spine, neck, head and, per side, thigh/knee/ankle/toe and
collar/shoulder/elbow/wrist — the one place that reads a rig's joint names.

Names first. A name is split into tokens (separators, camel case, digits): "CC_Base_L_Thigh"
→ CC·Base·L·Thigh, "thigh_twist_01_l" → thigh·twist·01·l, "lThighBend" → l·Thigh·Bend. A side
is a token "left"/"right"/"l"/"r" anywhere in the name, in any case, or an l/r fused to a body
word ("lhand", "rknee"); a root helper ("RL_BoneRoot", "Reference", "Root") never has a side.
The remaining tokens give the joint's *kind*: twist/roll/share/IK/end helpers, fingers, toe
digits and face joints are kept out of the limb roles. Limbs are read from their end upward:
the ankle (foot/ankle), then the nearest non-helper ancestor run for the knee (a run of
"lowerleg01/lowerleg02" is one knee: the top one), then the thigh; the wrist, elbow, shoulder
and collar likewise.

Structure second, on the *posed motion*: the two leaf chains whose mean ends lie farthest
below the root in one direction are the legs (gravity points that way); along each chain the
ankle ends the long bone that hangs along gravity, the knee is where that chain bends. The
figure's left is up × forward (forward: heel → toe).
"""

from __future__ import annotations

import re
import weakref
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .skeleton import Skeleton

SIDES = ("left", "right")

GROUP_NAMES = (
    "all",
    "spine",
    "left leg",
    "right leg",
    "left arm",
    "right arm",
    "legs",
    "arms",
    "thighs",
    "knees",
    "ankles",
    "fingers",
    "toes",
    "face",
)


class FeetError(ValueError):
    """The skeleton's feet could not be found (or the names given do not make legs).

    ``reason`` is what is wrong; the message adds ``hint``, how to name the feet in code."""

    def __init__(self, reason: str, hint: str = ""):
        self.reason, self.hint = reason, hint
        super().__init__(f"{reason}; {hint}" if hint else reason)

    def __reduce__(self):  # crosses to a batch client pickled
        return FeetError, (self.reason, self.hint)


def _point(v) -> tuple[float, float, float]:
    x, y, z = (float(c) for c in v)
    return x, y, z


@dataclass(frozen=True)
class Foot:
    """One leg. ``toe_joint`` carries the toe point at ``toe_offset`` in its own frame."""

    name: str  # "left" or "right"
    hip: int  # the thigh joint (its origin is the hip)
    knee: int
    ankle: int
    toe_joint: int  # the toe joint, or the ankle when the toe is an End Site or toe digits
    toe_offset: tuple[float, float, float]  # (0, 0, 0) for a toe joint

    @property
    def chain(self) -> tuple[int, int, int]:
        return self.hip, self.knee, self.ankle

    def toe_position(self, positions, matrices) -> np.ndarray:
        """(F, 3) toe point from global positions (F, J, 3) and matrices (F, J, 3, 3), or
        functions joint → its (F, 3) and (F, 3, 3) (Motion.joint_matrices, JointPaths: no
        other joint's made)."""
        offset = np.asarray(self.toe_offset)
        j = self.toe_joint
        R = matrices(j) if callable(matrices) else matrices[:, j]
        return (positions(j) if callable(positions) else positions[:, j]) + R @ offset


@dataclass(frozen=True)
class Arm:
    name: str  # "left" or "right"
    collar: int | None
    shoulder: int
    elbow: int
    wrist: int


@dataclass(frozen=True, eq=False)
class Roles:
    """What each joint of a skeleton does. ``kinds[j]``: "body", "helper" (twist, roll, IK,
    end, root helper), "finger", "toe" (toe digits), "face"; ``sides[j]``: "left"/"right"/None."""

    pelvis: int | None
    spine: tuple[int, ...]  # pelvis (exclusive) up to the head (inclusive)
    neck: int | None
    head: int | None
    feet: tuple[Foot, ...]
    arms: tuple[Arm, ...]
    sides: tuple[str | None, ...]
    kinds: tuple[str, ...]
    found_by: str  # "names", "motion" or "none"

    def summary(self, names) -> dict:
        """Role → joint name(s), for ``eqapp info``."""
        out: dict = {"found_by": self.found_by}
        for role in ("pelvis", "neck", "head"):
            j = getattr(self, role)
            out[role] = None if j is None else names[j]
        out["spine"] = [names[j] for j in self.spine]
        for f in self.feet:
            toe = names[f.toe_joint] if f.toe_joint != f.ankle else "(end site)"
            out[f"{f.name} leg"] = [names[f.hip], names[f.knee], names[f.ankle], toe]
        for a in self.arms:
            out[f"{a.name} arm"] = [names[a.shoulder], names[a.elbow], names[a.wrist]]
        return out


# -- names ----------------------------------------------------------------------------------

_TOKEN = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")
_ABBREVIATED = re.compile(r"^[LR][A-Z]$")
_PREFIXES = {"cc", "base", "def", "org", "bip", "b", "jnt", "bn", "bone"}
_BODY = (
    r"hip|knee|foot|ankle|toes?|toebase|hand|wrist|elbow|shoulder|clavicle|collar|thigh|shin"
    r"|calf|femur|tibia|humerus|radius|arm|forearm|upperarm|leg|upleg|lowerleg|upperleg"
    r"|fingers?|thumb|eye|ear"
)
_FUSED = re.compile(rf"^(?P<side>[lr])(?:{_BODY})\d*$", re.IGNORECASE)
_ROOT_WORDS = {"root", "reference", "master", "world", "trajectory", "armature", "boneroot"}
_HELPER = re.compile(
    r"twist|roll|share|helper|corrective|adjust|pole|target|nub|dummy|mch|^ik|ik$|^end$|^top$"
)
_FACE = {
    "eye", "eyes", "eyeball", "eyelid", "lid", "brow", "eyebrow", "lip", "lips", "tongue",
    "jaw", "teeth", "tooth", "cheek", "nose", "ear", "chin", "mouth", "lash", "forehead",
    "temple", "face",
}  # fmt: skip
_TOE_DIGIT = re.compile(r"toe\d|(big|small|index|middle|ring|pinky|little)toe")
_FINGER = re.compile(r"thumb|index|middle|ring|pinky|little|finger|digit|carpal|inhand")
# Limb role words, tried in order on the joint's stem (side and digits removed).
_ROLE_WORDS = (
    ("toe", re.compile(r"toe|ball")),
    ("ankle", re.compile(r"foot|ankle")),
    ("thigh", re.compile(r"thigh|upleg|upperleg|uleg|femur|^hip$")),
    ("knee", re.compile(r"knee|shin|calf|lowerleg|lowleg|loleg|tibia|^leg$")),
    ("wrist", re.compile(r"hand|wrist")),
    ("elbow", re.compile(r"forearm|lowerarm|lowarm|loarm|^farm$|elbow|radius|ulna")),
    ("shoulder", re.compile(r"upperarm|uparm|uarm|humerus|^arm$|shoulder|shldr")),
    ("collar", re.compile(r"clavicle|collar")),
)


@dataclass(frozen=True)
class _Name:
    side: str | None
    side_span: tuple[int, int] | None  # where the side token sits in the full name
    stem: str  # lowercase, no side, no separators, digits kept
    words: tuple[str, ...]  # lowercase tokens without the side and rig prefixes


def _tokens(name: str) -> list[tuple[str, int]]:
    """(token, start) pairs; a namespace ("mixamorig:", Maya "|a|b") is dropped."""
    cut = max(name.rfind(":"), name.rfind("|")) + 1
    out = []
    for m in _TOKEN.finditer(name[cut:]):
        tok, start = m.group(0), cut + m.start()
        if _ABBREVIATED.match(tok) and name[start + len(tok) : start + len(tok) + 1].isupper():
            out.append((tok[0], start))  # OptiTrack's LUArm, RFArm: side, then U/F + Arm
            tok, start = tok[1:], start + 1
        out.append((tok, start))
    return out


def read_name(name: str) -> _Name:
    tokens = _tokens(name)
    lowered = [t.lower() for t, _ in tokens]
    side, span, drop = None, None, -1
    if not _ROOT_WORDS.intersection(lowered) and not _vertebra(lowered):
        side, span, drop = _side_token(tokens)
    words = [w for i, w in enumerate(lowered) if i != drop]
    if side is not None and span is not None and span[1] - span[0] < len(tokens[drop][0]):
        words.insert(drop, tokens[drop][0][span[1] - tokens[drop][1] :].lower())  # "lhand"
    while len(words) > 1 and words[0] in _PREFIXES:
        words.pop(0)
    return _Name(side, span, "".join(words), tuple(words))


def _vertebra(lowered: list[str]) -> bool:
    """Xsens names its spine L5, L3, T12, T8: a letter and a number is no side."""
    return len(lowered) == 2 and lowered[0] in ("l", "t", "c") and lowered[1].isdigit()


def _side_token(tokens) -> tuple[str | None, tuple[int, int] | None, int]:
    for i, (tok, start) in enumerate(tokens):  # a whole token: Left, RIGHT, L, r
        low = tok.lower()
        if low in ("left", "right", "l", "r"):
            return ("left" if low[0] == "l" else "right"), (start, start + len(tok)), i
    for i, (tok, start) in enumerate(tokens):  # fused: lhand, rfoot, leftfoot
        low = tok.lower()
        for word in ("left", "right"):
            if low.startswith(word) and len(low) > len(word):
                return word, (start, start + len(word)), i
        if _FUSED.match(tok):
            return ("left" if low[0] == "l" else "right"), (start, start + 1), i
    return None, None, -1


def joint_side(name: str) -> str | None:
    """ "left", "right" or None, from the joint's name."""
    return read_name(name).side


def parse_name(name: str) -> tuple[str | None, str]:
    """(side, stem) of a joint name: "Foot_L" → ("left", "foot"); no side → (None, stem)."""
    parsed = read_name(name)
    return parsed.side, parsed.stem


def mirror_name(name: str) -> str | None:
    """The name with its side token swapped (LeftArm → RightArm, Foot_L → Foot_R), or None."""
    parsed = read_name(name)
    if parsed.side is None or parsed.side_span is None:
        return None
    s, e = parsed.side_span
    token = name[s:e]
    target = "right" if parsed.side == "left" else "left"
    if len(token) == 1:
        other = target[0].upper() if token.isupper() else target[0]
    elif token.isupper():
        other = target.upper()
    elif token[0].isupper():
        other = target.capitalize()
    else:
        other = target
    return name[:s] + other + name[e:]


def _kind(parsed: _Name) -> str:
    if "".join(parsed.words) in _ROOT_WORDS or _ROOT_WORDS.intersection(parsed.words):
        return "helper"
    if any(_HELPER.search(w) for w in parsed.words):
        return "helper"
    if _TOE_DIGIT.search(parsed.stem):
        return "toe"
    if _FINGER.search(parsed.stem):
        return "finger"
    if _FACE.intersection(parsed.words):
        return "face"
    return "body"


def _role_word(parsed: _Name) -> str | None:
    stem = re.sub(r"\d+", "", parsed.stem)
    for role, pattern in _ROLE_WORDS:
        if pattern.search(stem):
            return role
    return None


# -- finding the roles ----------------------------------------------------------------------


def find_roles(source) -> Roles:
    """The roles of a Motion's (or a Skeleton's) joints, guessed once per skeleton.

    Names first; when they give no legs and a Motion is given, the posed motion decides
    (and a later question about the bare skeleton gets that answer too).
    """
    skeleton = source if isinstance(source, Skeleton) else source.skeleton
    named = _BY_NAME.get(skeleton)
    if named is None:
        named = _BY_NAME[skeleton] = _roles_by_name(skeleton)
    if named.feet:
        return named
    moved = _BY_MOTION.get(skeleton)
    if moved is None and not isinstance(source, Skeleton) and source.n_frames > 1:
        moved = _BY_MOTION[skeleton] = _with_motion_legs(skeleton, named, source)
    return named if moved is None else moved


# Skeletons are immutable and shared by a clip and its edits: guess once per skeleton.
_BY_NAME: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_BY_MOTION: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _roles_by_name(skeleton: Skeleton) -> Roles:
    parsed = [read_name(n) for n in skeleton.names]
    sides = [p.side for p in parsed]
    kinds = [_kind(p) for p in parsed]
    roles = [_role_word(p) if k == "body" else None for p, k in zip(parsed, kinds, strict=True)]
    bases = [(p.side, re.sub(r"\d+", "", p.stem) or p.stem) for p in parsed]
    feet, arms = [], []
    for side in SIDES:
        foot = _leg_by_name(skeleton, side, sides, kinds, roles, bases)
        if foot is not None:
            feet.append(foot)
        arm = _arm_by_name(skeleton, side, sides, kinds, roles, bases)
        if arm is not None:
            arms.append(arm)
    feet = feet if len(feet) == 2 else []
    return _assemble(skeleton, parsed, sides, kinds, tuple(feet), tuple(arms), "names")


def _candidates(skeleton, side, sides, kinds, roles, role) -> list[int]:
    """Joints of ``side`` with that role word, the topmost first (lhand below LeftWrist)."""
    found = [
        j
        for j in range(skeleton.n_joints)
        if sides[j] == side and kinds[j] == "body" and roles[j] == role
    ]
    return sorted(found, key=lambda j: skeleton.depths[j])


def _up_run(skeleton, j: int, kinds, bases) -> tuple[int | None, int | None]:
    """(top of the run of one numbered segment above j — lowerleg02 → lowerleg01 — and the
    next joint above that run); helpers (twist, roll) are stepped over."""
    parents = skeleton.parents
    k = int(parents[j])
    while k >= 0 and kinds[k] == "helper":
        k = int(parents[k])
    if k < 0:
        return None, None
    top = k
    above = int(parents[top])
    while above >= 0 and (kinds[above] == "helper" or bases[above] == bases[top]):
        if kinds[above] != "helper":
            top = above
        above = int(parents[above])
    return top, (above if above >= 0 else None)


def _leg_by_name(skeleton, side, sides, kinds, roles, bases) -> Foot | None:
    for ankle in _candidates(skeleton, side, sides, kinds, roles, "ankle"):
        knee, hip = _up_run(skeleton, ankle, kinds, bases)
        if knee is None or hip is None:
            continue
        hip_top, _ = _up_run(skeleton, knee, kinds, bases)
        if hip_top is None or roles[knee] in ("thigh", "ankle") or kinds[hip_top] != "body":
            continue
        if roles[hip_top] not in ("thigh", None) and roles[knee] != "knee":
            continue
        foot = _foot(skeleton, side, hip_top, knee, ankle, kinds, roles)
        if foot is not None:
            return foot
    return None


def _foot(skeleton, side, hip, knee, ankle, kinds, roles) -> Foot | None:
    """The leg with its toe point: a toe joint, else the mean of the toe digits' roots, else
    the ankle's End Site."""
    children = skeleton.children(ankle)
    toes = [c for c in children if kinds[c] == "body" and roles[c] == "toe"]
    if not toes:  # Daz: lFoot → lMetatarsals → lToe
        grandchildren = [g for c in children for g in skeleton.children(c)]
        toes = [g for g in grandchildren if kinds[g] == "body" and roles[g] == "toe"]
    if toes:
        return Foot(side, hip, knee, ankle, toes[0], (0.0, 0.0, 0.0))
    digits = [c for c in children if kinds[c] == "toe"]
    if digits:
        offset = np.mean(skeleton.offsets[digits], axis=0)
        return Foot(side, hip, knee, ankle, ankle, _point(offset))
    sites = [s for s in skeleton.end_sites if s.parent == ankle]
    bodies = [c for c in children if kinds[c] == "body"]
    if sites:
        return Foot(side, hip, knee, ankle, ankle, _point(sites[0].offset))
    if len(bodies) == 1:  # an unnamed toe joint
        return Foot(side, hip, knee, ankle, bodies[0], (0.0, 0.0, 0.0))
    return None


def _arm_by_name(skeleton, side, sides, kinds, roles, bases) -> Arm | None:
    for wrist in _candidates(skeleton, side, sides, kinds, roles, "wrist"):
        elbow, shoulder = _up_run(skeleton, wrist, kinds, bases)
        if elbow is None or shoulder is None or sides[shoulder] != side:
            continue
        shoulder_top, collar = _up_run(skeleton, elbow, kinds, bases)
        shoulder = shoulder_top if shoulder_top is not None else shoulder
        if collar is not None and (sides[collar] != side or kinds[collar] != "body"):
            collar = None
        return Arm(side, collar, shoulder, elbow, wrist)
    return None


def _assemble(skeleton, parsed, sides, kinds, feet, arms, found_by) -> Roles:
    names = skeleton.names
    pelvis = _pelvis(skeleton, feet)
    head = _named(skeleton, parsed, kinds, "head", sides)
    neck = _named(skeleton, parsed, kinds, "neck", sides)
    spine: list[int] = []
    if head is not None:
        k = head
        while k >= 0 and k != pelvis:
            spine.append(k)
            k = int(skeleton.parents[k])
        if k != pelvis:
            spine = []
        spine.reverse()
        kinds = list(kinds)
        for j in _descendants(skeleton.parents, head):
            if j != head and kinds[j] == "body":
                kinds[j] = "face"
    del names
    return Roles(pelvis, tuple(spine), neck, head, feet, arms, tuple(sides), tuple(kinds), found_by)


def _named(skeleton, parsed, kinds, word, sides) -> int | None:
    hits = [
        j
        for j, p in enumerate(parsed)
        if sides[j] is None
        and kinds[j] != "face"
        and word in p.words
        and not any(_HELPER.search(w) for w in p.words)
    ]
    return min(hits, key=lambda j: skeleton.depths[j]) if hits else None


def _pelvis(skeleton, feet) -> int | None:
    """The joint where the legs meet (the lowest common ancestor of the two thighs)."""
    if len(feet) != 2:
        roots = np.flatnonzero(skeleton.parents < 0)
        return int(roots[0]) if len(roots) else None
    a = set(skeleton.ancestors(feet[0].hip))
    for k in skeleton.ancestors(feet[1].hip):
        if k in a:
            return k
    return None


def _descendants(parents, j: int) -> list[int]:
    hit = np.zeros(len(parents), dtype=bool)
    hit[j] = True
    for k in range(j + 1, len(parents)):
        if parents[k] >= 0 and hit[parents[k]]:
            hit[k] = True
    return np.flatnonzero(hit).tolist()


# -- the structural fallback, on the posed motion -------------------------------------------


def _with_motion_legs(skeleton: Skeleton, named: Roles, motion) -> Roles:
    feet = _legs_by_motion(skeleton, motion, named.kinds)
    if feet is None:
        return named
    parsed = [read_name(n) for n in skeleton.names]
    sides = list(named.sides)
    for f in feet:
        for j in (f.hip, f.knee, f.ankle):
            sides[j] = f.name
    return _assemble(skeleton, parsed, sides, named.kinds, feet, named.arms, "motion")


def _leaf_points(skeleton: Skeleton, motion) -> tuple[np.ndarray, list[int], list]:
    """(F, L, 3) positions of every chain end (End Sites, childless joints), their parent
    joints, and their offsets in the parent's frame (None for a joint)."""
    P = motion.global_positions()
    ends: list[np.ndarray] = []
    parents: list[int] = []
    offsets: list[tuple[float, float, float] | None] = []
    for s in skeleton.end_sites:
        ends.append(P[:, s.parent] + motion.joint_matrices(s.parent) @ np.asarray(s.offset, float))
        parents.append(s.parent)
        offsets.append(s.offset)
    has_site = {s.parent for s in skeleton.end_sites}
    for j in range(skeleton.n_joints):
        if not skeleton.children(j) and j not in has_site:
            ends.append(P[:, j])
            parents.append(j)
            offsets.append(None)
    return (np.stack(ends, axis=1) if ends else np.zeros((len(P), 0, 3))), parents, offsets


def gravity_from_leaves(skeleton: Skeleton, motion) -> np.ndarray | None:
    """Unit vector (3,) pointing down: the mean direction from the root to the two chain
    ends that hang farthest below it in one direction (the feet), or None."""
    pair = _foot_leaves(skeleton, motion)
    return None if pair is None else pair[1]


def _foot_leaves(skeleton, motion):
    ends, parents, offsets = _leaf_points(skeleton, motion)
    if ends.shape[1] < 2:
        return None
    root = motion.global_positions()[:, :1]
    v = (ends - root).mean(axis=0)  # (L, 3)
    best, pair = -np.inf, None
    P = motion.global_positions()
    for a in range(len(v)):
        for b in range(a + 1, len(v)):
            if parents[a] == parents[b] or v[a] @ v[b] <= 0:
                continue
            if not _separate_limbs(skeleton, P, ends, parents, a, b):
                continue
            score = float(np.linalg.norm(v[a] + v[b]))
            if score > best:
                best, pair = score, (a, b)
    if pair is None:
        return None
    down = v[pair[0]] + v[pair[1]]
    return pair, down / np.linalg.norm(down), ends, parents, offsets


def _separate_limbs(skeleton, P, ends, parents, a: int, b: int) -> bool:
    """Two toes of one foot meet at the foot; two feet meet far above them (the pelvis)."""
    mine = {parents[a], *skeleton.ancestors(parents[a])}
    meet = next((k for k in [parents[b], *skeleton.ancestors(parents[b])] if k in mine), 0)
    reach = min(np.linalg.norm(ends[:, i] - P[:, meet], axis=-1).mean() for i in (a, b))
    size = np.linalg.norm(ends[:, a] - P[:, :1, :][:, 0], axis=-1).mean()
    return bool(reach > 0.5 * size)


def _legs_by_motion(skeleton: Skeleton, motion, kinds) -> tuple[Foot, ...] | None:
    found = _foot_leaves(skeleton, motion)
    if found is None:
        return None
    (a, b), down, _ends, parents, offsets = found
    P = motion.global_positions()
    feet = []
    for leaf in (a, b):
        leg = _leg_by_motion(skeleton, P, down, parents[leaf], offsets[leaf])
        if leg is None:
            return None
        feet.append(leg)
    return _left_first(feet, P, motion.joint_matrices, down)


def _leg_by_motion(skeleton, P, down, end_joint: int, end_offset):
    """(hip, knee, ankle, toe_joint, toe_offset) along the chain ending at ``end_joint``."""
    chain = [end_joint, *skeleton.ancestors(end_joint)]  # bottom → root
    total = sum(_bone(P, chain[i], chain[i + 1]) for i in range(len(chain) - 1))
    ankle_at = None
    for i in range(len(chain) - 1):
        j, p = chain[i], chain[i + 1]
        d = P[:, j] - P[:, p]
        length = np.linalg.norm(d, axis=-1)
        vertical = np.mean((d @ down) / np.maximum(length, 1e-12))
        if length.mean() > 0.12 * total and vertical > 0.6:
            ankle_at = i
            break
    if ankle_at is None:
        return None
    ankle = chain[ankle_at]
    knee_at = _bend(P, chain, ankle_at)
    if knee_at is None:
        return None
    hip_at = _straight_top(P, chain, knee_at)
    if hip_at is None:
        return None
    if ankle_at > 0:
        toe, offset = chain[ankle_at - 1], (0.0, 0.0, 0.0)
    elif end_offset is not None:
        toe, offset = ankle, _point(end_offset)
    else:
        return None
    return chain[hip_at], chain[knee_at], ankle, toe, offset


def _bone(P, a: int, b: int) -> float:
    return _apart(P[:, a], P[:, b])


def _apart(a: np.ndarray, b: np.ndarray) -> float:
    """Mean distance of two (F, 3) paths."""
    return float(np.linalg.norm(a - b, axis=-1).mean())


def _off_line(P, a: int, m: int, b: int) -> float:
    """90th percentile over frames of joint m's distance from the line a–b, relative to |ab|."""
    ab = P[:, b] - P[:, a]
    am = P[:, m] - P[:, a]
    n = np.linalg.norm(ab, axis=-1)
    dist = np.linalg.norm(np.cross(ab, am), axis=-1) / np.maximum(n, 1e-12)
    return float(np.percentile(dist / np.maximum(n, 1e-12), 90))


def _straight_top(P, chain, i: int) -> int | None:
    """Walking up from chain[i], the topmost joint still on one straight bone with it
    (twist joints lie on the bone; the joint above the bone's top does not)."""
    top = None
    for k in range(i + 1, len(chain)):
        if _bone(P, chain[i], chain[k]) < 1e-9:
            continue
        if top is None:
            top = k
            continue
        if any(_off_line(P, chain[i], chain[m], chain[k]) > 0.03 for m in range(i + 1, k)):
            break
        top = k
    return top


def _bend(P, chain, ankle_at: int) -> int | None:
    return _straight_top(P, chain, ankle_at)


def _left_first(feet, P, R, down) -> tuple[Foot, Foot]:
    """Left is the side the figure's left hand points to: up × forward, forward = heel → toe.
    ``R``: joint → its (F, 3, 3) world rotations."""
    recs = []
    for hip, knee, ankle, toe, offset in feet:
        tip = P[:, toe] + R(toe) @ np.asarray(offset, float)
        recs.append((hip, knee, ankle, toe, offset, tip - P[:, ankle]))
    forward = np.sum([r[5] for r in recs], axis=0).mean(axis=0)
    left_dir = np.cross(-down, forward)
    mid = (P[:, recs[0][2]] + P[:, recs[1][2]]) / 2
    score = [float(((P[:, r[2]] - mid) @ left_dir).mean()) for r in recs]
    first, second = sorted(range(2), key=lambda i: -score[i])
    return Foot(SIDES[0], *recs[first][:5]), Foot(SIDES[1], *recs[second][:5])


# -- the callers' views ---------------------------------------------------------------------


def find_feet(source, names: Mapping | None = None) -> tuple[Foot, ...]:
    """The two legs as (left, right) Foot records of a Motion (or a Skeleton: names only).

    ``names`` overrides the guess: {"left": "LeftFoot", ...} names each ankle, or
    {"left": {"ankle": "LeftFoot", "toe": "LeftToeBase", "knee": ..., "hip": ...}}.
    Raises FeetError naming what is missing.
    """
    skeleton = source if isinstance(source, Skeleton) else source.skeleton
    if names is not None:
        return tuple(_foot_from_names(skeleton, side, names.get(side)) for side in SIDES)
    feet = find_roles(source).feet
    if len(feet) != 2:
        raise FeetError(
            "no feet found: no joints named like LeftFoot/foot_l/CC_Base_L_Foot/lFoot (one "
            "per side above a knee and a thigh), and the motion shows no two legs",
            "name the ankles with feet={'left': 'JointName', 'right': 'JointName'}",
        )
    return feet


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
    ankle = idx["ankle"]
    knee = idx.get("knee", int(skeleton.parents[ankle]))
    hip = idx.get("hip", int(skeleton.parents[knee]) if knee >= 0 else -1)
    if knee < 0 or hip < 0:
        raise FeetError(f"{side} foot {skeleton.names[ankle]!r} has no knee and hip above it")
    if "toe" in idx:
        return Foot(side, hip, knee, ankle, idx["toe"], (0.0, 0.0, 0.0))
    kinds = ["body"] * skeleton.n_joints
    foot = _foot(skeleton, side, hip, knee, ankle, kinds, [None] * skeleton.n_joints)
    if foot is None:
        raise FeetError(f"{side} foot {skeleton.names[ankle]!r} has no toe joint or End Site")
    return foot


def leg_joints(skeleton: Skeleton, feet: tuple[Foot, ...]) -> np.ndarray:
    """Every joint at or below the feet's thighs (the legs), as a boolean mask (J,)."""
    mask = np.zeros(skeleton.n_joints, dtype=bool)
    mask[[f.hip for f in feet]] = True
    for j, p in enumerate(skeleton.parents):
        if p >= 0 and mask[p]:
            mask[j] = True
    return mask


def leg_length(motion, feet: tuple[Foot, ...], path=None) -> float:
    """Mean thigh + shin length (hip → knee → ankle) in file units, from the posed motion
    (``path``: joint → its (F, 3) positions, when read otherwise than global_positions())."""
    if path is None:
        P = motion.global_positions()
        path = P.swapaxes(0, 1).__getitem__  # joint j → P[:, j]
    total = [_apart(path(f.hip), path(f.knee)) + _apart(path(f.knee), path(f.ankle)) for f in feet]
    return float(np.mean(total)) if total else 0.0


def joint_groups(source) -> dict[str, list[str]]:
    """Group name → joint names (file order), keys as in :data:`GROUP_NAMES`.

    A limb is the subtree of the first sided joint above its chain (CMU's LHipJoint, a
    collar), without fingers, toe digits and face joints, which have groups of their own.
    "spine" holds the joints from the pelvis (exclusive) up to the head.
    """
    skeleton = source if isinstance(source, Skeleton) else source.skeleton
    roles = find_roles(source)
    names = skeleton.names
    groups: dict[str, list[str]] = {"all": list(names)}
    limbs = _limb_joints(skeleton, roles)
    for side in SIDES:
        for kind in ("leg", "arm"):
            groups[f"{side} {kind}"] = [names[j] for j in limbs.get((side, kind), [])]
    groups["spine"] = [names[j] for j in (roles.spine or _unsided_trunk(skeleton, roles, limbs))]
    groups["legs"] = groups["left leg"] + groups["right leg"]
    groups["arms"] = groups["left arm"] + groups["right arm"]
    groups["thighs"] = [names[f.hip] for f in roles.feet]
    groups["knees"] = [names[f.knee] for f in roles.feet]
    groups["ankles"] = [names[f.ankle] for f in roles.feet]
    for key, kind in (("fingers", "finger"), ("toes", "toe"), ("face", "face")):
        groups[key] = [n for j, n in enumerate(names) if roles.kinds[j] == kind]
    return {key: groups[key] for key in GROUP_NAMES}


def _limb_joints(skeleton: Skeleton, roles: Roles) -> dict[tuple[str, str], list[int]]:
    out = {}
    limb_ends = [(f.name, "leg", f.hip) for f in roles.feet]
    limb_ends += [
        (a.name, "arm", a.collar if a.collar is not None else a.shoulder) for a in roles.arms
    ]
    for side, kind, top in limb_ends:
        while skeleton.parents[top] >= 0 and roles.sides[skeleton.parents[top]] == side:
            top = int(skeleton.parents[top])  # up to the first sided joint (LHipJoint)
        joints = [
            j for j in _descendants(skeleton.parents, top) if roles.kinds[j] in ("body", "helper")
        ]
        out[(side, kind)] = joints
    return out


def _unsided_trunk(skeleton, roles, limbs) -> list[int]:
    in_limb = {j for joints in limbs.values() for j in joints}
    return [
        j
        for j in range(skeleton.n_joints)
        if skeleton.parents[j] >= 0
        and j not in in_limb
        and roles.sides[j] is None
        and roles.kinds[j] == "body"
    ]


def mirror_joint(source, name: str) -> str | None:
    """The joint on the other side of the body (by name, then by the limb's structure)."""
    skeleton = source if isinstance(source, Skeleton) else source.skeleton
    j = skeleton.index(name)  # KeyError for an unknown joint
    other = mirror_name(name)
    if other is not None and other in skeleton.names:
        return other
    limbs = _limb_joints(skeleton, find_roles(source))
    for (side, kind), joints in limbs.items():
        if j in joints:
            partner = limbs.get(("right" if side == "left" else "left", kind))
            if partner is not None and len(partner) == len(joints):
                return skeleton.names[partner[joints.index(j)]]
    return None

"""A rig zoo: the free clips of tests/data re-expressed as other exporters write them.

Every zoo rig carries the *same posed motion* as its canonical clip (up to a known world
rotation, unit scale and resampling), so whatever eqapp finds on the canonical clip — unit,
up axis, roles, contact frames — it must find on the zoo rig too. The transformations are
exact: a rest-pose change rotates each joint's frame by Q_j and compensates its rotation
(R'_j = Q_parent^T R_j Q_j, offsets Q_parent^T t_j), an inserted twist joint turns about its
bone and its child turns back, added face/finger/toe joints are leaves.

Reusable: ``zoo_rigs(clip)`` for the invariance tests, ``canonical(clip)`` and the ZooRig
fields (world rotation, scale, joint map) for a bench that compares outputs.
"""

from __future__ import annotations

import copy
import warnings
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.motion import Motion
from eqapp.core.motion.roles import find_roles
from eqapp.core.motion.skeleton import EndSite, Skeleton
from eqapp.core.motion.units import UNIT_SCALES

DATA = Path(__file__).resolve().parents[1] / "data"

#: clip → (first frame, frames, truth unit); cut short to keep the zoo fast
CLIPS = {
    "cmu_02_01_walk": (1, 343, "cmu"),
    "cmu_unidentified_jog": (1, 277, "cmu"),
    "cmu_131_03_mj_start_hop_stop": (300, 360, "cmu"),
    "optitrack_arena_louise_long": (0, 400, "cm"),
}


@dataclass
class Build:
    """A skeleton and its motion as editable arrays: local rotations R (F, J, 3, 3) and
    translations T (F, J, 3), ``source[j]`` the canonical joint j came from (None: added)."""

    names: list[str]
    parents: list[int]
    channels: list[tuple[str, ...]]
    sites: list[tuple[int, np.ndarray]]
    R: np.ndarray
    T: np.ndarray
    fps: float
    source: list[int | None]

    @classmethod
    def of(cls, motion: Motion) -> Build:
        sk = motion.skeleton
        return cls(
            list(sk.names),
            [int(p) for p in sk.parents],
            list(sk.channels),
            [(s.parent, np.asarray(s.offset, float)) for s in sk.end_sites],
            np.array(motion.local_matrices()),
            np.array(motion.local_translations()),
            motion.fps,
            list(range(sk.n_joints)),
        )

    def motion(self) -> Motion:
        offsets = self.T[0].copy()
        skeleton = Skeleton(
            tuple(self.names),
            np.array(self.parents),
            offsets,
            tuple(self.channels),
            tuple(EndSite(p, tuple(float(x) for x in o)) for p, o in self.sites),
        )
        columns = []
        for j, chans in enumerate(self.channels):
            order = "".join(c[0] for c in chans if c.endswith("rotation"))
            euler = _euler(self.R[:, j], order) if order else None
            k = 0
            for c in chans:
                if c.endswith("position"):
                    columns.append(self.T[:, j, "XYZ".index(c[0])])
                else:
                    columns.append(euler[:, k])
                    k += 1
        return Motion(skeleton, 1.0 / self.fps, np.stack(columns, axis=1))

    def children(self, j: int) -> list[int]:
        return [k for k, p in enumerate(self.parents) if p == j]

    def insert(self, at: int, name, parent, channels, R, T, source=None) -> None:
        """A joint at index ``at`` (file order: after its parent, before later joints)."""
        self.parents = [p + 1 if p >= at else p for p in self.parents]
        self.sites = [(p + 1 if p >= at else p, o) for p, o in self.sites]
        self.names.insert(at, name)
        self.parents.insert(at, parent)
        self.channels.insert(at, channels)
        self.source.insert(at, source)
        self.R = np.insert(self.R, at, R, axis=1)
        self.T = np.insert(self.T, at, T, axis=1)


def _euler(R: np.ndarray, order: str) -> np.ndarray:
    """(F, 3) BVH angles of rotations (F, 3, 3); at gimbal lock (a still 90° root) scipy's
    (a, ±90°, 0) still composes to R exactly, so its warning is noise here."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return Rotation.from_matrix(R).as_euler(order, degrees=True)


ROT3 = ("Zrotation", "Xrotation", "Yrotation")
POS_ROT = ("Xposition", "Yposition", "Zposition", *ROT3)


# -- exact re-expressions -----------------------------------------------------------------


def rotate_rest(b: Build, Q: np.ndarray) -> None:
    """Each joint's frame turned by Q[j] (J, 3, 3): the rest pose changes, the posed motion
    does not (offsets and End Sites re-expressed, rotations compensated)."""
    for j, p in enumerate(b.parents):
        Qp = Q[p] if p >= 0 else np.eye(3)
        b.R[:, j] = Qp.T @ b.R[:, j] @ Q[j]
        if p >= 0:
            b.T[:, j] = b.T[:, j] @ Qp  # Qp^T t for row vectors
    b.sites = [(p, Q[p].T @ o) for p, o in b.sites]


def lying_along_x(b: Build) -> None:
    """The zero-rotation rest pose lies along +X (its up axis turned onto +X)."""
    q = Rotation.from_euler("z", -90, degrees=True).as_matrix()
    rotate_rest(b, np.repeat(q[None], len(b.names), axis=0))


def bones_along_y(b: Build) -> None:
    """Every joint's local +Y points at its first child (Blender-style bones)."""
    Q = np.repeat(np.eye(3)[None], len(b.names), axis=0)
    for j in range(len(b.names)):
        kids = b.children(j)
        tip = b.T[0, kids[0]] if kids else next((o for p, o in b.sites if p == j), None)
        if tip is not None and np.linalg.norm(tip) > 1e-9:
            Q[j] = _turning(np.array([0.0, 1.0, 0.0]), tip / np.linalg.norm(tip))
    rotate_rest(b, Q)


def _turning(a: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The rotation taking unit a onto unit c."""
    axis = np.cross(a, c)
    s, cos = np.linalg.norm(axis), float(a @ c)
    if s < 1e-12:
        return (
            np.eye(3)
            if cos > 0
            else Rotation.from_rotvec(np.pi * np.array([1.0, 0, 0])).as_matrix()
        )
    return Rotation.from_rotvec(axis / s * np.arctan2(s, cos)).as_matrix()


def z_up(b: Build) -> np.ndarray:
    """World and rest pose turned Y-up → Z-up; returns the world rotation W."""
    W = Rotation.from_euler("x", 90, degrees=True).as_matrix()
    b.R[:, 0] = W @ b.R[:, 0]
    b.T[:, 0] = b.T[:, 0] @ W.T
    rotate_rest(b, np.repeat(W.T[None], len(b.names), axis=0))
    return W


def scaled(b: Build, k: float) -> None:
    b.T *= k
    b.sites = [(p, o * k) for p, o in b.sites]


def static_root(b: Build, name: str, world: np.ndarray | None = None) -> None:
    """A helper root above everything, still; ``world`` (3, 3) its fixed rotation."""
    R = np.broadcast_to(np.eye(3) if world is None else world, (len(b.R), 3, 3))
    b.insert(0, name, -1, POS_ROT, R, np.zeros((len(b.R), 3)))
    b.parents[1] = 0


def twist_in_chain(b: Build, child: int, name: str, fraction=0.5, degrees=8.0) -> int:
    """A twist joint on the bone parent → child, turning about the bone (the child turns back)."""
    p = b.parents[child]
    t = b.T[0, child].copy()
    axis = t / np.linalg.norm(t)
    angle = np.deg2rad(degrees) * np.sin(np.linspace(0.0, 6.0, len(b.R)))
    Rn = Rotation.from_rotvec(angle[:, None] * axis).as_matrix()
    b.insert(child, name, p, ROT3, Rn, np.broadcast_to(fraction * t, (len(b.R), 3)))
    child += 1
    b.parents[child] = child - 1
    b.R[:, child] = np.transpose(Rn, (0, 2, 1)) @ b.R[:, child]
    b.T[:, child] = (1.0 - fraction) * t
    return child


def leaf(b: Build, parent: int, name: str, offset, site=None) -> int:
    """A still joint under ``parent`` (face, finger, toe, sibling twist joints)."""
    at = max([parent, *_subtree(b, parent)]) + 1
    b.insert(at, name, parent, ROT3, np.eye(3), np.asarray(offset, float))
    if site is not None:
        b.sites.append((at, np.asarray(site, float)))
        b.sites.sort(key=lambda s: s[0])
    return at


def _subtree(b: Build, j: int) -> list[int]:
    out, todo = [], [j]
    while todo:
        k = todo.pop()
        kids = b.children(k)
        out += kids
        todo += kids
    return out


def positions_everywhere(b: Build) -> None:
    """Position channels on every joint, as Perception Neuron writes them."""
    b.channels = [POS_ROT if "Xposition" not in c else c for c in b.channels]


def resampled(b: Build, fps: float) -> None:
    """Slerp the rotations, lerp the translations onto a new frame rate."""
    n = len(b.R)
    t_old = np.arange(n) / b.fps
    t_new = np.arange(0.0, t_old[-1] + 1e-9, 1.0 / fps)
    R = np.empty((len(t_new), len(b.names), 3, 3))
    for j in range(len(b.names)):
        R[:, j] = Slerp(t_old, Rotation.from_matrix(b.R[:, j]))(t_new).as_matrix()
    T = np.stack(
        [
            np.stack([np.interp(t_new, t_old, b.T[:, j, a]) for a in range(3)], -1)
            for j in range(len(b.names))
        ],
        axis=1,
    )
    b.R, b.T, b.fps = R, T, fps


# -- naming conventions ---------------------------------------------------------------------


@dataclass(frozen=True)
class Convention:
    """Role → name pattern; {s} is the side token, {i} an index."""

    name: str
    side: dict  # {"left": "L", "right": "R"}
    names: dict
    prefix: str = ""
    extra: dict = field(default_factory=dict)

    def __call__(self, role: str, side: str | None = None, i: int = 0) -> str:
        pattern = self.names.get(role, self.names.get("extra"))
        token = self.side[side] if side else ""
        return self.prefix + pattern.format(s=token, i=i, i1=i + 1)


CONVENTIONS = {
    c.name: c
    for c in (
        Convention(
            "mixamo",
            {"left": "Left", "right": "Right"},
            {
                "pelvis": "Hips", "spine": "Spine{i}", "neck": "Neck{i}", "head": "Head",
                "thigh": "{s}UpLeg", "knee": "{s}Leg", "ankle": "{s}Foot", "toe": "{s}ToeBase",
                "collar": "{s}Shoulder", "shoulder": "{s}Arm", "elbow": "{s}ForeArm",
                "wrist": "{s}Hand", "finger": "{s}HandIndex{i1}", "extra": "{s}Helper{i}",
                "eye": "{s}Eye", "jaw": "Jaw",
            },
            prefix="mixamorig:",
        ),
        Convention(
            "cc",
            {"left": "L", "right": "R"},
            {
                "pelvis": "CC_Base_Pelvis", "spine": "CC_Base_Spine0{i1}",
                "neck": "CC_Base_NeckTwist0{i1}", "head": "CC_Base_Head",
                "thigh": "CC_Base_{s}_Thigh", "knee": "CC_Base_{s}_Calf",
                "ankle": "CC_Base_{s}_Foot", "toe": "CC_Base_{s}_ToeBase",
                "collar": "CC_Base_{s}_Clavicle", "shoulder": "CC_Base_{s}_Upperarm",
                "elbow": "CC_Base_{s}_Forearm", "wrist": "CC_Base_{s}_Hand",
                "finger": "CC_Base_{s}_Index{i1}", "extra": "CC_Base_{s}_Helper{i}",
                "thigh_twist": "CC_Base_{s}_ThighTwist0{i1}",
                "calf_twist": "CC_Base_{s}_CalfTwist0{i1}",
                "toes": "CC_Base_{s}_BigToe{i1}", "eye": "CC_Base_{s}_Eye",
                "jaw": "CC_Base_JawRoot",
                "tongue": "CC_Base_Tongue0{i1}",
            },
        ),
        Convention(
            "unreal",
            {"left": "l", "right": "r"},
            {
                "pelvis": "pelvis", "spine": "spine_0{i1}", "neck": "neck_0{i1}", "head": "head",
                "thigh": "thigh_{s}", "knee": "calf_{s}", "ankle": "foot_{s}", "toe": "ball_{s}",
                "collar": "clavicle_{s}", "shoulder": "upperarm_{s}", "elbow": "lowerarm_{s}",
                "wrist": "hand_{s}", "finger": "index_0{i1}_{s}", "extra": "helper_0{i}_{s}",
                "thigh_twist": "thigh_twist_0{i1}_{s}", "calf_twist": "calf_twist_0{i1}_{s}",
            },
        ),
        Convention(
            "rigify",
            {"left": "L", "right": "R"},
            {
                "pelvis": "spine", "spine": "spine.00{i1}", "neck": "neck.00{i1}", "head": "head",
                "thigh": "thigh.{s}", "knee": "shin.{s}", "ankle": "foot.{s}", "toe": "toe.{s}",
                "collar": "shoulder.{s}", "shoulder": "upper_arm.{s}", "elbow": "forearm.{s}",
                "wrist": "hand.{s}", "finger": "f_index.0{i1}.{s}", "extra": "helper.0{i}.{s}",
                "eye": "eye.{s}", "lid": "lid.T.{s}", "lip": "lip.T.{s}", "tongue": "tongue",
                "jaw": "jaw",
            },
            prefix="DEF-",
        ),
        Convention(
            "makehuman",
            {"left": "l", "right": "r"},
            {
                "pelvis": "hips", "spine": "spine{i1}", "neck": "neck{i}", "head": "head",
                "thigh": "{s}hip", "knee": "{s}knee", "ankle": "{s}foot", "toe": "{s}toes",
                "collar": "{s}clavicle", "shoulder": "{s}shoulder", "elbow": "{s}elbow",
                "wrist": "{s}hand", "finger": "{s}index{i1}", "extra": "{s}helper{i}",
            },
        ),
        Convention(
            "makehuman165",
            {"left": "L", "right": "R"},
            {
                "pelvis": "root", "spine": "spine0{i1}", "neck": "neck0{i1}", "head": "head",
                "thigh": "upperleg01.{s}", "knee": "lowerleg01.{s}", "ankle": "foot.{s}",
                "toe": "toe3-1.{s}", "toes": "toe{i1}-1.{s}", "collar": "clavicle.{s}",
                "shoulder": "upperarm01.{s}", "elbow": "lowerarm01.{s}", "wrist": "wrist.{s}",
                "finger": "finger2-{i1}.{s}", "extra": "pelvis{i}.{s}",
                "thigh_twist": "upperleg02.{s}", "calf_twist": "lowerleg02.{s}",
                "eye": "eye.{s}", "jaw": "jaw", "tongue": "tongue0{i1}",
            },
        ),
        Convention(
            "daz",
            {"left": "l", "right": "r"},
            {
                "pelvis": "hip", "spine": "abdomenLower{i}", "neck": "neckLower{i}",
                "head": "head", "thigh": "{s}ThighBend", "knee": "{s}Shin", "ankle": "{s}Foot",
                "toe": "{s}Toe", "collar": "{s}Collar", "shoulder": "{s}ShldrBend",
                "elbow": "{s}ForearmBend", "wrist": "{s}Hand", "finger": "{s}Index{i1}",
                "extra": "{s}Helper{i}", "thigh_twist": "{s}ThighTwist", "eye": "{s}Eye",
                "jaw": "lowerJaw",
            },
        ),
        Convention(
            "xsens",
            {"left": "Left", "right": "Right"},
            {
                "pelvis": "Pelvis", "spine": "L{i}", "neck": "Neck{i}", "head": "Head",
                "thigh": "{s}UpperLeg", "knee": "{s}LowerLeg", "ankle": "{s}Foot",
                "toe": "{s}Toe", "collar": "{s}Shoulder", "shoulder": "{s}UpperArm",
                "elbow": "{s}ForeArm", "wrist": "{s}Hand", "finger": "{s}FingerIndex{i1}",
                "extra": "{s}Helper{i}",
            },
        ),
        Convention(
            "optitrack",
            {"left": "L", "right": "R"},
            {
                "pelvis": "Hips", "spine": "Ab{i}", "neck": "Neck{i}", "head": "Head",
                "thigh": "{s}Thigh", "knee": "{s}Shin", "ankle": "{s}Foot", "toe": "{s}Toe",
                "collar": "{s}Shoulder", "shoulder": "{s}UArm", "elbow": "{s}FArm",
                "wrist": "{s}Hand", "finger": "{s}Index{i1}", "extra": "{s}Helper{i}",
            },
        ),
        Convention(
            "game",
            {"left": "L", "right": "R"},
            {
                "pelvis": "Hips", "spine": "Spine{i}", "neck": "Neck{i}", "head": "Head",
                "thigh": "UpperLeg_{s}", "knee": "LowerLeg_{s}", "ankle": "Foot_{s}",
                "toe": "Toes_{s}", "collar": "Shoulder_{s}", "shoulder": "UpperArm_{s}",
                "elbow": "LowerArm_{s}", "wrist": "Hand_{s}", "finger": "Index{i1}_{s}",
                "extra": "Helper{i}_{s}",
            },
        ),
        Convention(
            "neuron",
            {"left": "Left", "right": "Right"},
            {
                "pelvis": "Hips", "spine": "Spine{i}", "neck": "Neck{i}", "head": "Head",
                "thigh": "{s}UpLeg", "knee": "{s}Leg", "ankle": "{s}Foot", "toe": "{s}ToeBase",
                "collar": "{s}Shoulder", "shoulder": "{s}Arm", "elbow": "{s}ForeArm",
                "wrist": "{s}Hand", "finger": "{s}HandThumb{i1}", "extra": "{s}Joint{i}",
            },
        ),
        Convention(
            "cmu",
            {"left": "Left", "right": "Right"},
            {
                "pelvis": "Hips", "spine": "Spine{i}", "neck": "Neck{i}", "head": "Head",
                "thigh": "{s}UpLeg", "knee": "{s}Leg", "ankle": "{s}Foot", "toe": "{s}ToeBase",
                "collar": "{s}Shoulder", "shoulder": "{s}Arm", "elbow": "{s}ForeArm",
                "wrist": "{s}Hand", "finger": "{s}Finger{i}", "extra": "{s}HipJoint{i}",
            },
        ),
    )
}  # fmt: skip


def role_labels(motion: Motion) -> list[tuple[str, str | None, int]]:
    """(role, side, index) of every joint of a canonical clip, from its (checked) roles."""
    roles = find_roles(motion)
    n = motion.skeleton.n_joints
    labels: list = [None] * n
    if roles.pelvis is not None:
        labels[roles.pelvis] = ("pelvis", None, 0)
    neck_at = roles.spine.index(roles.neck) if roles.neck in roles.spine else len(roles.spine) - 1
    for k, j in enumerate(roles.spine[:-1]):
        labels[j] = ("spine", None, k) if k < neck_at else ("neck", None, k - neck_at)
    if roles.head is not None:
        labels[roles.head] = ("head", None, 0)
    for f in roles.feet:
        for role, j in (("thigh", f.hip), ("knee", f.knee), ("ankle", f.ankle)):
            labels[j] = (role, f.name, 0)
        if f.toe_joint != f.ankle:
            labels[f.toe_joint] = ("toe", f.name, 0)
    for a in roles.arms:
        for role, j in (("collar", a.collar), ("shoulder", a.shoulder), ("elbow", a.elbow)):
            if j is not None:
                labels[j] = (role, a.name, 0)
        labels[a.wrist] = ("wrist", a.name, 0)
    counts: dict = {}
    for j in range(n):
        if labels[j] is None:
            kind = "finger" if roles.kinds[j] == "finger" else "extra"
            key = (kind, roles.sides[j])
            labels[j] = (kind, roles.sides[j], counts.get(key, 0))
            counts[key] = counts.get(key, 0) + 1
    return labels


# -- the zoo --------------------------------------------------------------------------------


@dataclass(frozen=True)
class ZooRig:
    """A re-expressed clip. Zoo world = scale · world @ canonical world (rows: points)."""

    name: str
    clip: str
    motion: Motion
    unit: str
    up: str
    world: np.ndarray  # (3, 3)
    scale: float  # zoo units per canonical unit
    source: tuple[int | None, ...]  # canonical joint of each zoo joint


@cache
def canonical(clip: str) -> Motion:
    """The clip as the zoo starts from it: cgspeed's T-pose frame dropped, cut short."""
    start, n, _ = CLIPS[clip]
    motion = load_bvh(DATA / f"{clip}.bvh")
    return motion.with_channels(motion.channels[start : start + n])


def _renamed(b: Build, labels, convention: Convention) -> None:
    b.names = [
        convention(*labels[s]) if s is not None else b.names[j] for j, s in enumerate(b.source)
    ]


def _find(b: Build, labels, role: str, side: str | None) -> int | None:
    for j, s in enumerate(b.source):
        if s is not None and labels[s][:2] == (role, side):
            return j
    return None


def _add_face(
    b: Build, labels, c: Convention, parts=("eye", "jaw", "tongue", "lid", "lip")
) -> None:
    head = _find(b, labels, "head", None)
    if head is None:
        return
    size = np.linalg.norm(b.T[0, head]) or 1.0
    for part in parts:
        if part not in c.names:
            continue
        sided = "{s}" in c.names[part]
        for side, x in (("left", 1.0), ("right", -1.0)) if sided else ((None, 0.0),):
            leaf(b, head, c(part, side), size * np.array([0.3 * x, 0.5, 0.4]))


def _add_fingers(b: Build, labels, c: Convention, n=3) -> None:
    for side in ("left", "right"):
        parent = _find(b, labels, "wrist", side)
        if parent is None:
            continue
        size = np.linalg.norm(b.T[0, parent]) * 0.1 or 1.0
        for i in range(n):
            parent = leaf(b, parent, c("finger", side, i + 10), [0.0, -size, 0.0])


def _add_twists(b: Build, labels, c: Convention, in_chain: bool) -> None:
    for side in ("left", "right"):
        for joint_role, twist_role in (("knee", "thigh_twist"), ("ankle", "calf_twist")):
            if twist_role not in c.names:
                continue
            child = _find(b, labels, joint_role, side)
            if in_chain:
                twist_in_chain(b, child, c(twist_role, side))
            else:
                leaf(b, b.parents[child], c(twist_role, side), 0.5 * b.T[0, child])


def _multi_toe(b: Build, labels, c: Convention) -> None:
    """The toe joint becomes the middle one of five toe digits without End Sites."""
    for side in ("left", "right"):
        toe = _find(b, labels, "toe", side)
        if toe is None:
            continue
        ankle = b.parents[toe]
        t = b.T[0, toe]
        lateral = np.cross(t, np.eye(3)[int(np.argmin(np.abs(t)))])  # any side direction
        lateral *= 0.15 * np.linalg.norm(t) / np.linalg.norm(lateral)
        b.sites = [(p, o) for p, o in b.sites if p != toe]
        for i, k in enumerate((-2, -1, 1, 2)):
            leaf(b, ankle, c("toes", side, i if k < 0 else i + 1), t + k * lateral)


#: zoo rig → (convention, recipe of steps, unit, fps); "unit" is the zoo rig's truth
RECIPES = {
    "mixamo_x_cm_30": ("mixamo", ("along_x", "face"), "cm", 30),
    "cc_y_cm_60": (
        "cc", ("bones_y", "twist_sibling", "root:RL_BoneRoot", "face", "fingers"), "cm", 60
    ),
    "unreal_z_cm": ("unreal", ("z_up", "root:root", "twist_sibling"), "cm", None),
    "rigify_m_24": ("rigify", ("bones_y", "face", "fingers"), "m", 24),
    "makehuman_inch": ("makehuman", (), "inch", None),
    "makehuman165_m_60": (
        "makehuman165", ("bones_y", "twist_chain", "multi_toe", "face", "fingers"), "m", 60
    ),
    "daz_cm_30": ("daz", ("twist_chain", "face"), "cm", 30),
    "xsens_m_60": ("xsens", ("z_up",), "m", 60),
    "optitrack_mm": ("optitrack", ("along_x",), "mm", None),
    "game_inch_24": ("game", ("along_x", "root:Reference"), "inch", 24),
    "neuron_cm": ("neuron", ("positions", "fingers"), "cm", None),
    "cmu_zroot_mm_120": ("cmu", ("root_z:Root",), "mm", 120),
    # The clip's own rate with the rest-pose and twist changes, so outputs compare frame by frame.
    "cc_y_cm": ("cc", ("bones_y", "twist_sibling", "root:RL_BoneRoot", "face"), "cm", None),
    "daz_cm": ("daz", ("twist_chain",), "cm", None),
    "makehuman165_m": ("makehuman165", ("bones_y", "twist_chain", "multi_toe"), "m", None),
}  # fmt: skip


def build_rig(clip: str, recipe: str, motion: Motion | None = None) -> ZooRig:
    """The canonical clip (or ``motion``, on its skeleton: an edit of it) as ``recipe``."""
    convention, steps, unit, fps = RECIPES[recipe]
    c = CONVENTIONS[convention]
    labels = role_labels(canonical(clip))
    b = Build.of(canonical(clip) if motion is None else motion)
    _renamed(b, labels, c)
    world, up = np.eye(3), "y"
    for step in steps:
        world, up = _step(b, labels, c, step, world, up)
    scale = UNIT_SCALES[CLIPS[clip][2]] / UNIT_SCALES[unit]
    scaled(b, scale)
    if fps is not None and abs(fps / b.fps - 1.0) > 1e-3:
        resampled(b, fps)
    if len(set(b.names)) != len(b.names):
        raise ValueError(f"{recipe}: duplicate joint names {sorted(b.names)}")
    return ZooRig(f"{clip}/{recipe}", clip, b.motion(), unit, up, world, scale, tuple(b.source))


def _step(b, labels, c, step, world, up):
    kind, _, arg = step.partition(":")
    if kind == "along_x":
        lying_along_x(b)
    elif kind == "bones_y":
        bones_along_y(b)
    elif kind == "z_up":
        return z_up(b) @ world, "z"
    elif kind == "root":
        static_root(b, arg)
    elif kind == "root_z":  # a Blender-style armature root that turns a Y-up body Z-up
        W = Rotation.from_euler("x", 90, degrees=True).as_matrix()
        static_root(b, arg, W)
        return W @ world, "z"
    elif kind in ("twist_sibling", "twist_chain"):
        _add_twists(b, labels, c, in_chain=kind == "twist_chain")
    elif kind == "face":
        _add_face(b, labels, c)
    elif kind == "fingers":
        _add_fingers(b, labels, c)
    elif kind == "multi_toe":
        _multi_toe(b, labels, c)
    elif kind == "positions":
        positions_everywhere(b)
    return world, up


@cache
def zoo_rigs(clip: str) -> tuple[ZooRig, ...]:
    return tuple(build_rig(clip, recipe) for recipe in RECIPES)


def copy_build(b: Build) -> Build:
    return copy.deepcopy(b)

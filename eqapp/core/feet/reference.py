"""What rectify needs of the reference clip and its contacts alone (per-foot plans: masks,
stances, pivots, the factored smoothing systems; the root's and the envelope's systems),
kept between calls in a small cache keyed on the identity of the reference Motion and the
Contacts object (both immutable; held weakly): the window rectifies every slider change
against the same pair."""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field, replace

import numpy as np

from ..motion.kinematics import dot_fl, matvec_fl
from ..motion.motion import Motion
from ..motion.roles import Foot, find_roles
from .banded import Banded, seconds_to_weight
from .contacts import Contacts
from .posture import HingeLimits, flexion_of_fl, hinge_limits, travelling
from .roll import ROLL_HEEL_W, _pivot_weights, _roll_system, _RollSystems
from .rows import DROP_SMOOTH_S, EASE_S, ROOT_SMOOTH_S, _nearest_true


@dataclass(frozen=True)
class _Pivots:
    """Toe-only frames of a foot's stances: ``to`` frames keep the toe where it was at the
    nearest heel-planted ``frm`` frame; ``groups`` (stances with no heel) pivot about the
    toe's mean."""

    to: np.ndarray
    frm: np.ndarray
    groups: tuple[np.ndarray, ...]


@dataclass(frozen=True)
class _StanceFrames:
    """A foot's planted frames in order, each one's stance, where each stance starts in that
    order, and the stances' sizes."""

    frames: np.ndarray
    stance: np.ndarray
    starts: np.ndarray
    sizes: np.ndarray


@dataclass(frozen=True)
class _FootPlan:
    """What one foot's repair needs of the reference clip and its contacts."""

    planted: np.ndarray  # (F,) bool
    stances: list[tuple[int, int]]
    # (S, 2) where each stance truly starts and ends, fractional frames (Contacts.stance_edges)
    edges: np.ndarray
    pivots: _Pivots
    stance_frames: _StanceFrames
    ease: Banded | None  # eases corrections out of the planted frames
    stretch: np.ndarray  # (F,) how far the reference stretched the leg (hip → ankle)
    leg_vector: np.ndarray  # (3, F) hip → ankle in the reference
    both: np.ndarray | None  # (F − 1,) frame pairs within one stance
    knee: HingeLimits  # the knee's hinge and flexion range, from the reference's own frames
    landing_flexion: np.ndarray  # (stances,) the reference's knee flexion at each stance's start
    heel: np.ndarray  # (F,) bool, the heel planted
    toe_only: np.ndarray  # (F,) bool, planted on the toe alone (the heel up)
    nearest_planted: np.ndarray  # (F,) each frame's nearest planted frame (_nearest_true)
    #: the foot roll's first smoothing pass (roll._RollSmoothing.smooth_above); None once a
    #: plan for one call let it go (_Prepared.let_go)
    roll_ease: Banded | None
    pivot: np.ndarray  # (F,) where a rolling foot turns: 1 about its toe, 0 about its ankle
    firsts: np.ndarray  # (S,) int, each stance's first frame
    lasts: np.ndarray  # (S,) int, each stance's last frame
    #: the foot roll's window systems already made (roll._RollSmoothing._smooth_window)
    roll_systems: _RollSystems = field(default_factory=lambda: _RollSystems())


def _pivots(heel: np.ndarray, toe_only: np.ndarray, stances) -> _Pivots:
    pivot_to, pivot_from, groups = [], [], []
    for s, e in stances:
        frames = np.arange(s, e + 1)
        heel_frames = frames[heel[s : e + 1]]
        toe_frames = frames[toe_only[s : e + 1]]
        if len(toe_frames) == 0:
            continue
        if len(heel_frames):
            d = np.abs(heel_frames[None] - toe_frames[:, None])
            pivot_to.append(toe_frames)
            pivot_from.append(heel_frames[d.argmin(1)])
        else:
            groups.append(toe_frames)
    empty = np.zeros(0, int)
    return _Pivots(
        np.concatenate(pivot_to) if pivot_to else empty,
        np.concatenate(pivot_from) if pivot_from else empty,
        tuple(groups),
    )


def _stance_frames(planted: np.ndarray, stances) -> _StanceFrames:
    sizes = np.array([e - s + 1 for s, e in stances], dtype=int)
    return _StanceFrames(
        np.flatnonzero(planted),
        np.repeat(np.arange(len(stances)), sizes),
        np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int),
        sizes,
    )


def _within_stances(stances, n: int) -> np.ndarray | None:
    if n < 2:
        return None
    both = np.zeros(n - 1, dtype=bool)
    for s, e in stances:
        both[s:e] = True
    return both


def _partial_pin(past: float, second: float) -> float:
    """The ease's data weight on the frame just off a stance whose true edge lies ``past``
    (0..1) of the way to it: a spring as stiff as the ease's second-difference weight
    ``second`` times past / (1 − past) — none for an edge on the planted frame, a pin for
    one on the frame itself. At 24 fps a toe-off falls up to 1/24 s after the last planted
    frame; released there, the target ran ahead of the foot's 120 fps path by the ankle's
    speed over that time (cmu_02_01: 1.6 cm one frame after toe-off, stride swing 1.29
    instead of 1.34)."""
    return second * past / max(1.0 - past, 1e-6)


def _edge_neighbours(stances, edges, n: int) -> list[tuple[int, float]]:
    """(frame, past) per stance end whose true edge lies beyond its planted frame: the
    frame just off the stance on that side, and how far toward it the edge lies (0..1]."""
    out = []
    for (s, e), (a, b) in zip(stances, edges, strict=True):
        if s - a > 1e-9 and s > 0:
            out.append((s - 1, min(s - a, 1.0)))
        if b - e > 1e-9 and e < n - 1:
            out.append((e + 1, min(b - e, 1.0)))
    return out


def _foot_plan(f: Foot, contacts: Contacts, source: Motion, fps: float) -> _FootPlan:
    # the reference's world rotations of the knee and ankle only (a long clip makes them
    # per joint, not the body's)
    Rg, pg = source.joint_pieces("rotations_fl"), source.positions_fl()
    planted = contacts.mask(f.name)
    heel = contacts.mask(f.name, "heel")
    stances = contacts.intervals(f.name)
    ease = None
    edges = np.array(contacts.stance_edges(f.name), dtype=float).reshape(-1, 2)
    if planted.any():
        w = np.where(planted, 1e6, 0.0)
        second = seconds_to_weight(EASE_S, fps, 2)
        for n, a in _edge_neighbours(stances, edges, len(w)):
            w[n] = max(w[n], _partial_pin(a, second))
        ease = Banded(w, second, 1e-3 * seconds_to_weight(EASE_S, fps, 1), 1.0)
    leg = pg[:, f.ankle] - pg[:, f.hip]
    knee = hinge_limits(source, f)
    first = np.array([st for st, _ in stances], dtype=int)
    axis = matvec_fl(Rg[f.knee][..., first], np.repeat(knee.hinge[:, None], len(first), 1))
    hip, mid, end = (pg[:, j, first] for j in (f.hip, f.knee, f.ankle))
    return _FootPlan(
        planted=planted,
        stances=stances,
        edges=edges,
        pivots=_pivots(heel, contacts.mask(f.name, "toe") & ~heel, stances),
        heel=heel,
        toe_only=planted & ~heel,
        nearest_planted=_nearest_true(planted),
        roll_ease=_roll_system(np.where(heel, ROLL_HEEL_W, 1.0), fps),
        pivot=_pivot_weights(planted, edges, fps),
        stance_frames=_stance_frames(planted, stances),
        ease=ease,
        stretch=np.sqrt(dot_fl(leg, leg)),
        leg_vector=leg,
        both=_within_stances(stances, contacts.n_frames),
        knee=knee,
        landing_flexion=flexion_of_fl(hip, mid, end, axis),
        firsts=first,
        lasts=np.array([e for _, e in stances], dtype=int),
    )


class _Prepared:
    """The reference's and the contacts' share of a solve (per-foot plans, the root's and the
    envelope's factored smoothing systems), kept between calls: the window rectifies every
    slider change against the same original and contacts."""

    def __init__(
        self, source: Motion, contacts: Contacts, feet, fps: float, hold_ankles: bool = True
    ):
        """``hold_ankles``: keep the reference's ankle orientations (a plan kept between
        calls: a long clip's are made again on every read, ~0.2 s both at 100,000 frames);
        else read from the reference when asked for (:meth:`ankle_R`)."""
        # let go as soon as either dies: rectify without contacts detects them per call,
        # and their dead plan (a long clip's: 1x its channels) was held until the next call
        self.source = weakref.ref(source, _forget_dead)
        self.contacts = weakref.ref(contacts, _forget_dead)
        self.feet, self.fps = feet, fps
        n = contacts.n_frames
        positions = source.positions_fl()  # no world rotations whole
        self.foot = {f.name: _foot_plan(f, contacts, source, fps) for f in feet}
        #: (3, 3, L, F) the reference's ankle orientations, the feet side by side (their own
        #: array: the reference keeps a long clip's pieces only while they are held), or None
        self._ankles_R: np.ndarray | None = None
        if hold_ankles:
            Rg = source.joint_pieces("rotations_fl")
            self._ankles_R = np.stack([Rg[f.ankle] for f in feet], axis=2)
            self._ankles_R.setflags(write=False)
        #: (L, F) 1.0 on each foot's planted frames, the feet in order
        self.planted = np.array([self.foot[f.name].planted for f in feet], dtype=float)
        self.planted.setflags(write=False)
        self.root_c, self.root_g_ref = self._root_terms(feet, contacts.up_index, positions, n)
        moving = travelling(source, feet).astype(float) if n > 1 else np.zeros(n)
        #: (F − 1,) 1 on frame pairs where the reference travels (0 standing, ½ between)
        self.travelling = (moving[1:] + moving[:-1]) / 2
        self.root = None
        if n >= 3:
            w = np.zeros(n)
            w[0] = 1.0  # pin the start: the clip begins where it did
            second = seconds_to_weight(ROOT_SMOOTH_S, fps, 2) * 1e-2
            self.root = Banded(w, second, 0.0, 1e-9, self.root_c)
        self.envelope_second = seconds_to_weight(DROP_SMOOTH_S / 3, fps, 2)
        self.envelope: Banded | None = Banded(np.full(n, 1e-3), self.envelope_second)
        #: the smoothing systems a plan for one call has let go (let_go)
        self.spent: set[str] = set()
        #: the drop the reference itself would need (rectify._Solver._own_need), once asked for
        self.own_need: np.ndarray | None = None
        self._elbows: tuple | None = None
        pelvis = find_roles(source).pelvis or 0
        path = np.array(positions[:, pelvis].T)
        path[:, contacts.up_index] = 0.0
        #: (F, 3) the reference pelvis's path on the ground (its up component zero)
        self.pelvis_path = path
        self.leg_size = max(
            (float(np.mean(plan.stretch)) for plan in self.foot.values()), default=1.0
        )

    def _root_terms(self, feet, up: int, pg: np.ndarray, n: int):
        """Per frame pair, how many feet are within a stance, and the sum of their ankles'
        horizontal steps in the reference (what the root solve keeps still)."""
        horiz = [a for a in range(3) if a != up]
        c = np.zeros(max(n - 1, 0))
        g_ref = np.zeros((max(n - 1, 0), 2), order="F")  # as np.diff(...).T: one layout
        for f in feet:
            both = self.foot[f.name].both
            if both is not None:
                c += both
                g_ref += both[:, None] * np.diff(pg[horiz, f.ankle], axis=1).T
        return c, g_ref

    def let_go(self, *names: str) -> None:
        """A plan for one call drops its smoothing systems ``names`` after their last use:
        "root", "envelope", and the feet's "ease" and "roll_ease" (with the roll's window
        systems). Each of a long clip's is 7 floats a frame (~0.06x a 31-joint clip's
        channels), and all six were held to the plan's end, through its peak. A read
        after this fails loudly (:meth:`system`)."""
        self.spent.update(names)
        if "root" in names:
            self.root = None
        if "envelope" in names:
            self.envelope = None
        if "ease" in names:
            self.foot = {k: replace(p, ease=None) for k, p in self.foot.items()}
        if "roll_ease" in names:  # with the windows' systems
            self.foot = {
                k: replace(p, roll_ease=None, roll_systems=_RollSystems())
                for k, p in self.foot.items()
            }

    def system(self, name: str) -> Banded | None:
        """The root's or the envelope's system, not yet let go."""
        assert name not in self.spent, f"the plan's {name} system was let go"
        return self.root if name == "root" else self.envelope

    def ankle_R(self, f: Foot) -> np.ndarray:
        """(3, 3, F) the reference's ankle orientations: the plan's, else read from the
        reference (twice a solve): a short clip's are a view of its world rotations, a long
        clip's made per joint and held only while read. A plan for one call holds none of
        them (both feet's were 0.19x the channels through the solve)."""
        if self._ankles_R is not None:
            return self._ankles_R[:, :, [g.name for g in self.feet].index(f.name)]
        source = self.source()
        assert source is not None  # a solve holds its reference
        return source.joint_pieces("rotations_fl")[f.ankle]

    def elbows(self) -> tuple[tuple, tuple[HingeLimits, ...]]:
        """The reference's arms and their elbows' hinge limits, found once."""
        if self._elbows is None:
            source = self.source()
            assert source is not None  # a solve holds its reference
            arms = tuple(find_roles(source).arms)
            limits = tuple(hinge_limits(source, (a.shoulder, a.elbow, a.wrist)) for a in arms)
            self._elbows = (arms, limits)
        return self._elbows

    def matches(self, source, contacts, feet, fps) -> bool:
        return (
            self.source() is source
            and self.contacts() is contacts
            and self.feet == feet
            and self.fps == fps
        )


_PREPARED: list[_Prepared] = []  # newest first
_PREPARED_KEEP = 4


def _forget_dead(_gone=None) -> None:
    """Drop the entries whose reference or contacts are gone: they can never match."""
    _PREPARED[:] = [e for e in _PREPARED if e.source() is not None and e.contacts() is not None]


def _forget(entry: _Prepared) -> None:
    """Drop ``entry`` from the cache (a plan no later call can match)."""
    _PREPARED[:] = [e for e in _PREPARED if e is not entry]


def _prepared(
    source: Motion, contacts: Contacts, feet, fps: float, hold_ankles: bool = True
) -> _Prepared:
    _forget_dead()
    for entry in list(_PREPARED):
        if entry.matches(source, contacts, feet, fps):
            return entry
    entry = _Prepared(source, contacts, feet, fps, hold_ankles)
    _PREPARED.insert(0, entry)
    del _PREPARED[_PREPARED_KEEP:]
    return entry

"""What the viewport draws, in its own frame: centimetres, Y up, ground at height 0.

Joints and End Sites become one point list with parents, so the renderer draws toe, finger
and head bones too.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ..motion.kinematics import (
    end_sites_pieces,
    frames_first_pieces,
    piece_frames,
    piece_whole,
    turned_offset,
)
from ..motion.motion import LazyPiece, Motion, raw_piece
from ..motion.units import Units


@dataclass(frozen=True, eq=False)
class Figure:
    """A skeleton's drawable points: joints first, then End Sites."""

    parents: np.ndarray  # (P,) the bone each point is drawn from; -1 for none
    n_joints: int
    body: int = 0  # the point that stands for the body (the pelvis): followed, travels


def figure_of(motion: Motion) -> Figure:
    """The points and bones to draw. The pelvis and the helpers above it (a static
    "Reference" on the ground, an armature root, a root-motion joint) get no bone: a line
    from the ground up to the hips is no part of the body."""
    from ..motion.roles import find_roles

    sk = motion.skeleton
    site_parents = [s.parent for s in sk.end_sites]
    parents = np.concatenate([sk.parents, np.asarray(site_parents, dtype=np.intp)])
    parents = parents.astype(np.intp)
    pelvis = find_roles(motion).pelvis
    k = pelvis
    while k is not None and k >= 0:
        parents[k], k = -1, int(sk.parents[k])
    return Figure(parents, sk.n_joints, 0 if pelvis is None else int(pelvis))


def to_display_frame(points: np.ndarray, units: Units, ground: float = 0.0) -> np.ndarray:
    """File-unit points (..., 3) → centimetres, Y up, the ground plane at 0."""
    return _to_display_in_place(np.array(points, dtype=np.float64), units, ground)


def _to_display_in_place(p: np.ndarray, units: Units, ground: float) -> np.ndarray:
    """to_display_frame of float64 ``p`` (..., 3), which it overwrites (and returns, when
    no turn is needed)."""
    p -= units.up_vector * ground
    p *= units.scale_to_cm
    # The turn is a signed permutation of the axes: a column gather, not a (slow) matmul of
    # many rows by a 3×3 (a third of a slider move's display work on a 2,752-frame clip).
    M = _to_y_up(units)
    if np.array_equal(M, np.eye(3)):
        return p
    columns = np.abs(M).argmax(axis=1)
    return p[..., columns] * M[np.arange(3), columns]


def from_display_frame(points: np.ndarray, units: Units, ground: float = 0.0) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64) @ _to_y_up(units)
    return p / units.scale_to_cm + units.up_vector * ground


# Right-handed turns taking each up direction onto +Y (Z-up: x, z, -y as before).
_TO_Y_UP = {
    ("y", 1): np.eye(3),
    ("z", 1): np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
    ("x", 1): np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]),
    ("y", -1): np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]]),
    ("z", -1): np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
    ("x", -1): np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]]),
}


def _to_y_up(units: Units) -> np.ndarray:
    return _TO_Y_UP[(units.up_axis, units.up_sign)]


def display_points(motion: Motion, units: Units, ground: float = 0.0) -> np.ndarray:
    """(F, P, 3) joints then End Sites, in the display frame. The joints' (3, F) positions
    are written straight into the output (a slider move's result never assembles its
    (F, J, 3) positions, nor copies them into a concatenation)."""
    parts = motion.joint_pieces("positions_fl")
    sites = motion.end_site_positions()
    points = np.empty((motion.n_frames, len(parts) + sites.shape[1], 3))
    frames_first_pieces(parts, points[:, : len(parts)])
    points[:, len(parts) :] = sites
    return _to_display_in_place(points, units, ground)


#: Frames FramePoints makes at once while the frames asked for move forward (playing), the
#: rest kept for the next draws: a frame made alone gathers every joint's and End Site's
#: pieces for it (1.2-1.5 ms a frame played at 165 joints and 121 End Sites, 85 us in
#: blocks). A frame asked for out of that order (a scrub, a new result's first) is made
#: alone: a block costs 3x a frame.
FRAME_BLOCK = 64


class FramePoints:
    """:func:`display_points` of a motion, computed as its frames are drawn (a frame at a
    time, or a block of them while they are played: :data:`FRAME_BLOCK`).

    The window draws one frame of a result (and of the clip: its points whole were 1.2x the
    channels, held for the session), and most results are replaced by the next
    slider step before they are drawn at all: computing every frame's points for each was a
    third of a gain step's worker time. The joints' world pieces are taken (computed if need
    be) where this is made, on the worker; a frame is then a gather of 3-vectors. An int index
    gives that frame's (P, 3), a tuple starting with one (``points[-1, body]``) indexes it;
    any other index, or ``np.asarray``, the whole (F, P, 3)."""

    def __init__(self, motion: Motion, units: Units, ground: float = 0.0, detached=False):
        """``detached``: the points :meth:`detached` would give, made without these first (a
        long result's, see jobs.finish): each joint's float32 copy made as its positions are
        read, and theirs let go but for the End Sites' parents' until the sites are placed
        (all of them were alive beside the copies: 1.5x the channels of a 100,000-frame
        clip, the window path's peak)."""
        self._motion: Motion | None = None if detached else motion
        self._units, self._ground = units, ground
        sites = motion.skeleton.end_sites
        # a tuple: a long result moves some joints' positions when read, once here
        pieces = motion.joint_pieces("positions_fl")
        wide: dict[int, np.ndarray] = {}  # detached: the sites' parents' float64 positions
        if detached:
            parents, singles = {s.parent for s in sites}, []
            for j in range(len(pieces)):
                p = pieces[j]
                if j in parents:
                    wide[j] = p
                singles.append(_single(p))
            self._positions = tuple(singles)
        else:
            self._positions = tuple(pieces)
        # End Sites the motion has placed (the clip, after estimate_ground) are read from
        # there, and placed here where their parents' world rotations are rebuilt on each
        # read (a long rectified result): held, those were 0.1x the channels per site at 31
        # joints, the sites' positions a third of that
        self._site_offsets = np.array([s.offset for s in sites]).reshape(-1, 3)
        self._sites = motion.computed("end_sites") if sites else None
        if detached and self._sites is not None:
            self._sites = _single(self._sites)
        self._site_R: list = []
        if sites and self._sites is None:
            rotations = motion.joint_pieces("rotations_fl")
            # only rotations the motion holds anyway: a long clip's are made per joint when
            # read and let go (held here for an unedited result, they were 0.66x the
            # channels at 31 joints, its End Sites' positions a third of that)
            held = [raw_piece(rotations, s.parent, make=False) for s in sites]
            # a childless joint's rotations made when first read (the equalizer's): each
            # drawn frame's made alone, not the whole clip's (most results are never drawn
            # but once: for every joint's gains that was 4 M instructions of a move)
            if all(isinstance(R, (np.ndarray, LazyPiece)) for R in held):
                self._site_R = [_single(piece_whole(R)) for R in held] if detached else held
            else:  # placed once for every frame, kept with these points: not on the motion,
                # which may be the equalizer's unedited clip, alive for the session
                at = wide if detached else self._positions
                self._sites = self._placed_sites((rotations, pieces), sites, at, detached)
                self._sites.setflags(write=not detached)
        del wide
        self._site_p = [self._positions[s.parent] for s in sites]
        self.shape = (motion.n_frames, len(self._positions) + len(sites), 3)
        self.size, self.ndim = int(np.prod(self.shape)), len(self.shape)
        self.dtype = np.dtype(np.float64)
        self._whole: np.ndarray | None = None
        # the frames made last (from where), and frame 0: the stature and the ghost's spacing
        # read it on every paint, and in the one slot it pushed out the frames being played
        self._last: tuple[int, np.ndarray] | None = None
        self._first: np.ndarray | None = None
        self._asked = -1  # the frame asked for last

    def __len__(self) -> int:
        return self.shape[0]

    def _placed_sites(self, pieces, sites, positions, single: bool) -> np.ndarray:
        """(F, E, 3) the End Sites from their parents' world rotations, a site at a time (one
        parent's rotations made, or rebuilt, at once), or the offsets turned where those
        were made (a long edit's :class:`~..motion.kinematics.TurnedSites`, a long rectified
        result's positions), and their parents' float64 ``positions`` (joint → (3, F)):
        Motion.end_site_positions' arithmetic, the same bits; ``single``: those rounded to
        float32, as a copy of them would be. ``pieces``: the motion's world rotations' and
        positions' pieces."""
        rotations, held = pieces
        n_frames = positions[sites[0].parent].shape[-1]
        out = np.empty((n_frames, len(sites), 3), dtype=np.float32 if single else np.float64)
        for e, site in enumerate(sites):
            p, offset = positions[site.parent], self._site_offsets[e]
            turned = turned_offset(raw_piece(rotations, site.parent), offset)
            if turned is None:
                turned = turned_offset(raw_piece(held, site.parent), offset)
            if turned is not None:  # turned where the rotations were made: not rebuilt here
                np.add(p, turned, out=out[:, e].T)
                continue
            R = rotations[site.parent]
            out[:, e : e + 1] = end_sites_pieces(self._site_offsets[e : e + 1], [R], [p])
        return out

    def frame(self, f: int) -> np.ndarray:
        """(P, 3) joints then End Sites at frame ``f``, in the display frame: what
        :func:`display_points` gives for it, from the same kinematics helpers (read-only:
        shared with the next caller of the same frame)."""
        f = range(self.shape[0])[f]  # negative frames as numpy counts them; IndexError past
        if f == 0:
            if self._first is None:
                self._first = self._frames(slice(0, 1))
            return self._first[0]
        asked, self._asked = self._asked, f
        last = self._last
        if last is not None and 0 <= f - last[0] < len(last[1]):
            return last[1][f - last[0]]
        playing = 0 < f - asked <= FRAME_BLOCK // 4
        self._last = (f, self._frames(slice(f, f + (FRAME_BLOCK if playing else 1))))
        return self._last[1][0]

    def _frames(self, at: slice) -> np.ndarray:
        """(B, P, 3) the points of frames ``at`` (a block; the End Sites' parents' rotations
        made when read are made for those frames alone)."""
        at = slice(at.start, min(at.stop, self.shape[0]))
        n = len(self._positions)
        points = np.empty((at.stop - at.start, *self.shape[1:]))
        frames_first_pieces([p[:, at] for p in self._positions], points[:, :n])
        if self._sites is not None:
            points[:, n:] = self._sites[at]
        elif len(self._site_R):
            points[:, n:] = end_sites_pieces(
                self._site_offsets,
                [piece_frames(R, at) for R in self._site_R],
                [p[:, at] for p in self._site_p],
            )
        block = _to_display_in_place(points, self._units, self._ground)
        block.flags.writeable = False
        return block

    def whole(self) -> np.ndarray:
        if self._whole is not None:
            return self._whole
        if self._motion is None:
            return self._whole_from_pieces()  # not kept: a detached result's is let go soon
        self._whole = display_points(self._motion, self._units, self._ground)
        return self._whole

    def detached(self) -> FramePoints:
        """These points without their motion: every frame still drawn, from float32 copies
        of the arrays already taken (within 1e-7 of the body's size: drawn, never saved or
        measured), the motion's other arrays free to go. What the window keeps of a long
        result while the next one is computed (see Session.recompute): its float64 joint
        and End Site positions were 1.2x the channels beside the next edit."""
        if self._motion is None:
            return self
        out = copy.copy(self)
        out._motion = None
        out._positions = tuple(_single(p) for p in self._positions)
        index = {id(p): k for k, p in enumerate(self._positions)}
        out._site_p = [out._positions[index[id(p)]] for p in self._site_p]
        out._site_R = [_single(R) for R in self._site_rotations()]
        out._sites = None if self._sites is None else _single(self._sites)
        out._whole = None  # made from those when asked, not kept
        return out

    def _whole_from_pieces(self) -> np.ndarray:
        """(F, P, 3) from the arrays :meth:`frame` reads, every frame at once."""
        n = len(self._positions)
        points = np.empty(self.shape)
        frames_first_pieces(list(self._positions), points[:, :n])
        if self._sites is not None:
            points[:, n:] = self._sites
        elif len(self._site_R):
            points[:, n:] = end_sites_pieces(
                self._site_offsets, self._site_rotations(), self._site_p
            )
        return _to_display_in_place(points, self._units, self._ground)

    def _site_rotations(self) -> list[np.ndarray]:
        """The End Sites' parents' world rotations (3, 3, F), every frame's (made if lazy)."""
        return [piece_whole(R) for R in self._site_R]

    def __getitem__(self, key):
        if isinstance(key, (int, np.integer)):
            return self.frame(int(key))
        if isinstance(key, tuple) and key and isinstance(key[0], (int, np.integer)):
            return self.frame(int(key[0]))[key[1:]]  # points[-1, body]: one frame's
        return self.whole()[key]

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        whole = self.whole()
        return whole if dtype is None else whole.astype(dtype)


def _single(x: np.ndarray) -> np.ndarray:
    out = x.astype(np.float32)
    out.setflags(write=False)
    return out


def estimate_ground(motion: Motion, units: Units) -> float:
    """Ground height in file units: a low percentile of the lowest point per frame.

    A percentile, not the minimum, so one noisy frame does not sink the floor.
    """
    points = np.concatenate([motion.global_positions(), motion.end_site_positions()], axis=1)
    lowest = (points[..., units.up_index] * units.up_sign).min(axis=1)
    return float(np.percentile(lowest, 5))

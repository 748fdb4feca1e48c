"""The session's work, as frozen requests that have captured all their inputs.

A request is built on the UI thread from one :class:`~.state.EditState` and run on the
worker (or here and now, when a save needs the newest result): calling it touches no shared
state, so a request superseded while it runs can simply be dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from ..motion.motion import Motion
from ..motion.units import Units
from .display import FramePoints, to_display_frame
from .state import Decomposition, Repair

if TYPE_CHECKING:
    from ..edit.equalizer import Equalizer
    from ..feet.contacts import Contacts

#: A result whose channel matrix is this large is let go of, but for its points, when the
#: next one is asked for (:meth:`Result.let_go`): at 100,000 frames x 31 joints it held
#: 2.6x the channels and more beside the next edit (the window's peak). 32 MiB: ~44,000
#: frames at 31 joints, where a move takes seconds: the curves and contact metrics of the
#: result shown stay drawn, and an export waits for the next result.
LET_GO_BYTES = 32 * 2**20


def is_long(motion: Motion) -> bool:
    """A result of ``motion`` is let go of while the next is computed (:data:`LET_GO_BYTES`)."""
    return 8 * motion.n_frames * motion.skeleton.n_channels >= LET_GO_BYTES


@dataclass(frozen=True, eq=False)
class Decomposed:
    """A clip split into bands, and its automatically detected foot contacts (or None)."""

    clip: Motion
    decomposition: Decomposition
    equalizer: Equalizer
    contacts: Contacts | None


@dataclass(frozen=True, eq=False)
class DecomposeRequest:
    clip: Motion
    decomposition: Decomposition

    def __call__(self) -> Decomposed:
        from ..edit.equalizer import Equalizer

        eq = Equalizer(self.clip, **self.decomposition.as_dict())
        return Decomposed(self.clip, self.decomposition, eq, _contacts_or_none(self.clip))


@dataclass(frozen=True, eq=False)
class Result:
    """One computed output: the edited clip and what the viewport draws of it (``motion``
    None once let go: :meth:`let_go`)."""

    clip: Motion
    motion: Motion | None
    points: FramePoints  # (F, P, 3) display frame, computed a frame at a time
    anchors: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (K, 3) display
    #: (K, 2) each anchor's stance [first, last] frames: its foot's contact interval
    anchor_frames: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=int))
    rectified: bool = False
    key: tuple = ()  # the EditState.output_key() it was computed for

    def let_go(self) -> Result:
        """This result as the window keeps it on screen while the next one is computed:
        its points (every frame still drawn, from float32 copies: made with the result, see
        :func:`finish`) without its motion, so the edit's arrays that the points do not read
        (its rotations, what rebuilds them, the rectified legs' work) are not alive beside
        the next edit."""
        return replace(self, motion=None, points=self.points.detached())


@dataclass(frozen=True, eq=False)
class ApplyRequest:
    """Gains → edited clip → (rectified) → display points."""

    equalizer: Equalizer
    gains: np.ndarray  # (J, B) joint gains, mute and solo folded in; read-only
    root_gains: np.ndarray  # (B,) root travel gains; read-only
    units: Units
    ground: float
    rectify: bool
    contacts: Contacts | None  # the contacts rectify holds the feet to (None: automatic)
    key: tuple = ()
    repair: Repair = field(default_factory=Repair)
    frame: int = 0  # the frame on screen when asked: its points are made on the worker
    plotted: int | None = None  # the joint whose curves are drawn: its channels made there

    def __post_init__(self) -> None:
        for array in (self.gains, self.root_gains):
            array.setflags(write=False)

    def __call__(self) -> Result:
        motion = self.equalizer.apply_matrix(self.gains, self.root_gains)
        return finish(self.equalizer.motion, motion, self)


def finish(clip: Motion, motion: Motion, how) -> Result:
    """The edited ``motion`` of ``clip`` rectified (if ``how.rectify``) and in the display
    frame; ``how`` carries units, ground, rectify, contacts, key, frame and the plotted
    joint (a request)."""
    anchors, frames = np.zeros((0, 3)), np.zeros((0, 2), dtype=int)
    if how.rectify:
        from ..feet.rectify import solve_rectify

        repair = how.repair
        solved = solve_rectify(
            motion, reference=clip, contacts=how.contacts, mode=repair.mode, limits=repair.limits
        )
        motion = solved.motion
        anchors = np.asarray(solved.anchors).reshape(-1, 3)
        anchors = to_display_frame(anchors, how.units, how.ground)
        frames = np.asarray(solved.anchor_frames, dtype=int).reshape(-1, 2)
    # A long result is drawn from the copies it keeps when let go, made here: made on the
    # window's thread as the next move began, they stalled it 120 ms at 100,000 frames.
    points = FramePoints(motion, how.units, how.ground, detached=is_long(motion))
    # The frame the window will draw first, here on the worker rather than in the paint.
    if len(points):
        points.frame(min(max(how.frame, 0), len(points) - 1))
    if how.plotted is not None:  # the curve plot's channels, likewise: an edit's Euler
        # angles are made (and kept) on first read, 60-90 ms at 100,000 frames
        motion.joint_channels([how.plotted])
    return Result(clip, motion, points, anchors, frames, how.rectify, how.key)


def _contacts_or_none(clip: Motion):
    """Automatic foot contacts, or None for a skeleton without recognisable feet."""
    from ..feet.contacts import detect_contacts

    try:
        return detect_contacts(clip)
    except ValueError:
        return None

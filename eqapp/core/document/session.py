"""The window's document: a Qt-free, evented model of one editing session.

The state is what a recipe holds (the clip, the decomposition, the gains, rectification)
plus what only the window needs (selection, playhead). Views subscribe to the signals;
heavy work (decomposing, applying gains, rectifying) runs on a :class:`LatestWinsRunner`
and comes back through ``post``, which the window sets to "run this on the UI thread".
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np
from psygnal import Signal

from ..motion.bvh import load_bvh
from ..motion.motion import Motion
from ..motion.units import Units, guess_units
from .display import Figure, display_points, estimate_ground, figure_of
from .pipeline import LatestWinsRunner, Outcome

DEFAULT_DECOMPOSITION = {
    "wavelet": "db4",
    "transform": "swt",
    "levels": None,
    "rotations": "rotvec",
}
GAIN_RANGE = (0.0, 3.0)


@dataclass(frozen=True)
class EditState:
    """Everything an undo step restores. Immutable; gains are stored normalised."""

    clip: Motion | None = None
    clip_path: Path | None = None
    decomposition: tuple = tuple(DEFAULT_DECOMPOSITION.items())
    gains: tuple = ()  # ((joint, ((band, gain), ...)), ...), gains of 1 left out
    root_gains: tuple = ()
    muted: frozenset = frozenset()
    soloed: frozenset = frozenset()
    rectify: bool = False
    contacts: object = None  # eqapp.core.feet.contacts.Contacts, or None for automatic

    @property
    def gains_dict(self) -> dict[str, dict[str, float]]:
        return {joint: dict(bands) for joint, bands in self.gains}

    @cached_property
    def gain_lookup(self) -> dict[tuple[str, str], float]:
        """{(joint, band): gain}, built once per state (read-only: do not mutate)."""
        return {(joint, band): g for joint, bands in self.gains for band, g in bands}

    @property
    def decomposition_dict(self) -> dict:
        return dict(self.decomposition)


def freeze_gains(gains: dict[str, dict[str, float]]) -> tuple:
    out = []
    for joint in sorted(gains):
        bands = tuple(sorted((b, float(g)) for b, g in gains[joint].items() if g != 1.0))
        if bands:
            out.append((joint, bands))
    return tuple(out)


@dataclass(frozen=True)
class Result:
    """One computed output: the edited clip and what the viewport draws of it."""

    clip: Motion
    motion: Motion
    points: np.ndarray  # (F, P, 3) display frame
    anchors: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # display frame
    rectified: bool = False


class Session:
    clip_changed = Signal()
    decomposition_changed = Signal()
    gains_changed = Signal()
    selection_changed = Signal()
    frame_changed = Signal(int)
    output_changed = Signal()
    dirty_changed = Signal(bool)
    busy_changed = Signal(bool)
    failed = Signal(str)

    def __init__(
        self, post: Callable[[Callable[[], None]], None] | None = None, sync: bool = False
    ):
        self._post = post or (lambda fn: fn())
        self.runner = LatestWinsRunner(self._on_outcome, sync=sync)
        self.state = EditState()
        self._saved = self.state
        self.units: Units | None = None
        self.ground = 0.0
        self.figure: Figure | None = None
        self.original_points: np.ndarray | None = None
        self.equalizer = None
        self.contacts = None
        self.result: Result | None = None
        self.selection: tuple[str, ...] = ()
        self.frame = 0
        self._was_busy = False
        self._shown_serial = 0  # the job whose result is on screen
        self._taken: dict[str, int] = {}  # kind -> newest serial whose outcome was handled

    # -- reading ---------------------------------------------------------------------------

    @property
    def clip(self) -> Motion | None:
        return self.state.clip

    @property
    def clip_path(self) -> Path | None:
        return self.state.clip_path

    @property
    def gains(self) -> dict[str, dict[str, float]]:
        return self.state.gains_dict

    @property
    def output(self) -> Motion | None:
        return None if self.result is None else self.result.motion

    @property
    def bands(self) -> list[str]:
        return [] if self.equalizer is None else list(self.equalizer.bands)

    @property
    def dirty(self) -> bool:
        return _edit_part(self.state) != _edit_part(self._saved)

    def gain(self, joint: str, band: str) -> float:
        return self.state.gain_lookup.get((joint, band), 1.0)

    # -- editing (each call is what one undo step restores) ---------------------------------

    def load(self, path: str | Path) -> EditState:
        """Read a clip; raises BVHError and leaves the session as it was on bad input."""
        motion = load_bvh(path)
        return self.with_clip(motion, Path(path))

    def with_clip(self, motion: Motion, path: Path | None) -> EditState:
        """A new clip with fresh gains; the decomposition and rectify choices carry over."""
        return replace(
            EditState(),
            clip=motion,
            clip_path=path,
            decomposition=self.state.decomposition,
            rectify=self.state.rectify,
        )

    def with_decomposition(self, **changes) -> EditState:
        decomposition = {**self.state.decomposition_dict, **changes}
        return replace(self.state, decomposition=tuple(decomposition.items()))

    def with_flags(self, **changes) -> EditState:
        """muted / soloed (sets of bands), rectify (bool), contacts."""
        return replace(self.state, **changes)

    def set_state(self, state: EditState, saved: bool = False) -> None:
        """Move to ``state`` (from an edit, an undo or a load), recomputing what changed."""
        old = self.state
        was_dirty = self.dirty
        self.state = state
        if saved:
            self._saved = state
        if state.clip is not old.clip:
            self._on_new_clip()
        elif state.decomposition != old.decomposition:
            self._decompose()
        elif _output_part(state) != _output_part(old):
            self.gains_changed.emit()
            self.recompute()
        if self.dirty != was_dirty:
            self.dirty_changed.emit(self.dirty)

    def with_gains(self, joints: Iterable[str], band: str, value: float) -> EditState:
        lo, hi = GAIN_RANGE
        value = float(np.clip(value, lo, hi))
        gains = self.gains
        for joint in joints:
            gains.setdefault(joint, {})[band] = value
        return replace(self.state, gains=freeze_gains(gains))

    def with_all_gains(self, gains: dict[str, dict[str, float]], root_gains=None) -> EditState:
        root = self.state.root_gains if root_gains is None else tuple(sorted(root_gains.items()))
        return replace(self.state, gains=freeze_gains(gains), root_gains=root)

    def mark_saved(self) -> None:
        was_dirty = self.dirty
        self._saved = self.state
        if was_dirty:
            self.dirty_changed.emit(False)

    def set_selection(self, joints: Iterable[str]) -> None:
        joints = tuple(joints)
        if joints != self.selection:
            self.selection = joints
            self.selection_changed.emit()

    def set_frame(self, frame: int) -> None:
        if self.clip is None:
            return
        frame = int(np.clip(frame, 0, self.clip.n_frames - 1))
        if frame != self.frame:
            self.frame = frame
            self.frame_changed.emit(frame)

    # -- computing --------------------------------------------------------------------------

    def _on_new_clip(self) -> None:
        clip = self.state.clip
        self.equalizer = None
        self.result = None
        self.contacts = None
        self.frame = 0
        if clip is None:
            self.units = self.figure = self.original_points = None
        else:
            self.units = guess_units(clip)
            self.ground = estimate_ground(clip, self.units)
            self.figure = figure_of(clip)
            self.original_points = display_points(clip, self.units, self.ground)
            if self.selection and not set(self.selection) <= set(clip.skeleton.names):
                self.selection = ()
        self.clip_changed.emit()
        self.selection_changed.emit()
        self.frame_changed.emit(0)
        if clip is not None:
            self._decompose()

    def _decompose(self) -> None:
        from ..edit.equalizer import Equalizer

        clip, decomposition = self.state.clip, self.state.decomposition_dict
        self.runner.submit(
            "decompose", lambda: (clip, Equalizer(clip, **decomposition), _contacts_or_none(clip))
        )
        self._update_busy()

    def effective_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """(J, B) joint gains and (B,) root gains with mute and solo folded in."""
        eq = self.equalizer
        matrix = eq.gain_matrix(self._gains_of_bands(eq.bands))
        root = np.array([dict(self.state.root_gains).get(b, 1.0) for b in eq.bands])
        keep = np.array([self._band_audible(b) for b in eq.bands], dtype=float)
        return matrix * keep, root * keep

    def _gains_of_bands(self, bands) -> dict[str, dict[str, float]]:
        """The gains of bands this decomposition has. A gain set on D4 stays in the state
        while the clip is split into 3 levels (and is back when it is split into 4 again)."""
        keep = set(bands)
        out = {}
        for joint, row in self.gains.items():
            row = {b: g for b, g in row.items() if b in keep}
            if row:
                out[joint] = row
        return out

    def _band_audible(self, band: str) -> bool:
        if self.state.soloed:
            return band in self.state.soloed
        return band not in self.state.muted

    def recompute(self) -> None:
        if self.equalizer is None:
            return
        matrix, root = self.effective_gains()
        job = _ApplyJob(
            self.equalizer,
            matrix,
            root,
            self.units,
            self.ground,
            self.state.rectify,
            # The contacts detected once per clip, not anew per move: rectify caches its
            # reference-only work by the identity of the reference and of these contacts.
            self.state.contacts if self.state.contacts is not None else self.contacts,
        )
        self.runner.submit("apply", job)
        self._update_busy()

    def _on_outcome(self, outcome: Outcome) -> None:
        self._post(lambda: self._take_outcome(outcome))

    def _take_outcome(self, outcome: Outcome) -> None:
        kind = outcome.job.kind
        self._taken[kind] = max(self._taken.get(kind, 0), outcome.job.serial)
        try:
            self._handle_outcome(outcome)
        finally:
            self._update_busy()

    def _handle_outcome(self, outcome: Outcome) -> None:
        if outcome.error is not None:
            if self.runner.is_latest(outcome.job):
                self.failed.emit(f"{outcome.job.kind} failed: {outcome.error}")
            return
        if outcome.job.kind == "decompose":
            clip, eq, contacts = outcome.value
            if clip is self.state.clip and self.runner.is_latest(outcome.job):
                self.equalizer = eq
                self.contacts = contacts if self.state.contacts is None else self.state.contacts
                self.decomposition_changed.emit()
                self.recompute()
        elif outcome.job.kind == "apply":
            # Newer than what is shown is good enough: during a drag a new request is always
            # pending, and waiting for "the latest" would freeze the picture until release.
            # The latest request still finishes last, so the final picture is the final state.
            result: Result = outcome.value
            if result.clip is self.state.clip and outcome.job.serial > self._shown_serial:
                self._shown_serial = outcome.job.serial
                self.result = result
                self.output_changed.emit()

    @property
    def busy(self) -> bool:
        """True until the newest request of every kind has come back to this thread (not
        only finished on the worker), so "not busy" means the output is the current edit."""
        latest = self.runner.latest_serials()
        return any(self._taken.get(kind, 0) < serial for kind, serial in latest.items())

    def _update_busy(self) -> None:
        busy = self.busy
        if busy != self._was_busy:
            self._was_busy = busy
            self.busy_changed.emit(busy)

    # -- recipes ----------------------------------------------------------------------------

    def to_recipe(self, recipe_path: str | Path | None = None) -> dict:
        """The current edit as a version-1 recipe; paths relative to ``recipe_path``'s folder."""
        state = self.state
        if state.clip_path is None:
            raise ValueError("the clip has no file yet; save it as BVH first")
        source = Path(state.clip_path).resolve()
        if recipe_path is not None:
            source = _relative(source, Path(recipe_path).resolve().parent)
        gains = self._baked_gains()
        recipe = {
            "eqapp_recipe": 1,
            "sources": {"clip": {"path": str(source)}},
            "base": "clip",
            "decomposition": state.decomposition_dict,
            "operations": [{"op": "equalize", "gains": gains[0], "root_gains": gains[1]}],
            "rectify": {"enabled": state.rectify, "contacts": "auto", "mode": "fast"},
        }
        if state.contacts is not None:
            recipe["rectify"]["contacts"] = state.contacts.to_list()
        return recipe

    def _baked_gains(self) -> tuple[dict, dict]:
        """Gains as the recipe stores them, mute and solo applied (what you see is saved)."""
        gains = copy.deepcopy(self.gains)
        root = dict(self.state.root_gains)
        if self.bands:  # a recipe names only bands its decomposition has
            gains = self._gains_of_bands(self.bands)
            root = {b: g for b, g in root.items() if b in self.bands}
        bands = self.bands or sorted({b for g in gains.values() for b in g} | set(root))
        silent = [b for b in bands if not self._band_audible(b)]
        if silent:
            gains.setdefault("*", {})
            for b in silent:
                gains["*"][b] = 0.0
                root[b] = 0.0
                for joint_gains in gains.values():
                    joint_gains[b] = 0.0
        return gains, root


def _contacts_or_none(clip: Motion):
    """Automatic foot contacts, or None for a skeleton without recognisable feet."""
    from ..feet.contacts import detect_contacts

    try:
        return detect_contacts(clip)
    except ValueError:
        return None


def _output_part(state: EditState) -> tuple:
    """What the output depends on, for one clip and decomposition."""
    return (state.gains, state.root_gains, state.muted, state.soloed, state.rectify, state.contacts)


def _edit_part(state: EditState) -> tuple:
    """What a save records: a change here makes the session dirty (the clip by identity:
    trimming frames off the opened clip is an edit too)."""
    return (state.clip_path, id(state.clip), state.decomposition, *_output_part(state))


def _relative(path: Path, folder: Path) -> Path:
    try:
        return path.relative_to(folder)
    except ValueError:
        import os

        try:
            return Path(os.path.relpath(path, folder))
        except ValueError:  # another drive on Windows
            return path


class _ApplyJob:
    """Gains → edited clip → (rectified) → display points. Captures all its inputs."""

    def __init__(self, equalizer, matrix, root, units, ground, rectify, contacts):
        self.equalizer = equalizer
        self.matrix = matrix
        self.root = root
        self.units = units
        self.ground = ground
        self.rectify = rectify
        self.contacts = contacts

    def __call__(self) -> Result:
        clip = self.equalizer.motion
        motion = self.equalizer.apply_matrix(self.matrix, self.root)
        anchors = np.zeros((0, 3))
        if self.rectify:
            from ..feet.rectify import solve_rectify
            from .display import to_display_frame

            solved = solve_rectify(motion, reference=clip, contacts=self.contacts, mode="fast")
            motion = solved.motion
            anchors = to_display_frame(
                np.asarray(solved.anchors).reshape(-1, 3), self.units, self.ground
            )
        points = display_points(motion, self.units, self.ground)
        return Result(clip, motion, points, anchors, self.rectify)

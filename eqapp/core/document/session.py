"""The window's document: a Qt-free, evented model of one editing session.

The state is what a recipe holds (the clip, the decomposition, the operations, rectification)
as one immutable :class:`~.state.EditState`, plus what only the window needs (selection,
playhead). Views subscribe to the signals; heavy work runs as frozen requests
(:mod:`.jobs`) on a :class:`LatestWinsRunner` and comes back through ``post``, which the
window sets to "run this on the UI thread".
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from psygnal import Signal

from ..motion.motion import Motion
from ..motion.units import Units, guess_units
from .display import Figure, FramePoints, estimate_ground, figure_of
from .jobs import ApplyRequest, Decomposed, DecomposeRequest, Result, is_long
from .pipeline import LatestWinsRunner, Outcome
from .stack import Stack, StackCache, StackRequest, effective_operations, is_plain, sources_of
from .state import (
    GAIN_RANGE,
    ROOT_TRAVEL,
    EditState,
    Equalize,
    Selection,
)

__all__ = ["GAIN_RANGE", "ROOT_TRAVEL", "EditState", "GainTable", "Result", "Session"]


@dataclass(frozen=True, eq=False)
class GainTable:
    """Every gain at once: row 0 is the root travel, then the joints in file order."""

    rows: tuple[str, ...]
    bands: tuple[str, ...]
    values: np.ndarray  # (R, B)


class Session:
    clip_changed = Signal()
    decomposition_changed = Signal()
    gains_changed = Signal()
    operations_changed = Signal()  # the stack or its active operation
    selection_changed = Signal()
    frame_changed = Signal(int)
    output_changed = Signal()
    dirty_changed = Signal(bool)
    busy_changed = Signal(bool)
    live_changed = Signal(bool)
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
        self.original_points: FramePoints | None = None
        self.decomposed: Decomposed | None = None
        self.result: Result | None = None
        self.selected = Selection()
        self._plotted: tuple[weakref.ref, Selection, str | None] | None = None  # plotted_joint
        self.frame = 0
        self.stack_cache = StackCache()
        self.solo_operation: int | None = None  # "solo this operation": a view, not an edit
        self._live = False
        self._was_busy = False
        self._shown_serial = 0  # the job whose result is on screen
        self._taken: dict[str, int] = {}  # kind -> newest serial whose outcome was handled

    # -- reading ---------------------------------------------------------------------------

    @property
    def live(self) -> bool:
        """A drag is streaming changes: views that follow the state may refresh after each
        result rather than on each step, and catch up when it ends (see eqapp.qt.settle)."""
        return self._live

    @live.setter
    def live(self, on: bool) -> None:
        if bool(on) != self._live:
            self._live = bool(on)
            self.live_changed.emit(self._live)

    @property
    def clip(self) -> Motion | None:
        return self.state.clip

    @property
    def clip_path(self) -> Path | None:
        return self.state.clip_path

    @property
    def equalizer(self):
        return None if self.decomposed is None else self.decomposed.equalizer

    @property
    def contacts(self):
        """The contacts shown and held: the user's, else those detected on the clip."""
        if self.state.contacts is not None:
            return self.state.contacts
        return None if self.decomposed is None else self.decomposed.contacts

    @property
    def gains(self) -> dict[str, dict[str, float]]:
        return self.state.gains_dict()

    @property
    def selection(self) -> tuple[str, ...]:
        """The selected joints (the root travel is ``selected.root_travel``)."""
        return self.selected.joints

    @property
    def output(self) -> Motion | None:
        return None if self.result is None else self.result.motion

    @property
    def bands(self) -> list[str]:
        return [] if self.equalizer is None else list(self.equalizer.bands)

    @property
    def dirty(self) -> bool:
        return self.state.edit_key() != self._saved.edit_key()

    def gain(self, joint: str, band: str) -> float:
        return self.state.equalize.gain(joint, band)

    def root_gain(self, band: str) -> float:
        return self.state.equalize.root_gain(band)

    def selected_gains(self, band: str) -> list[float]:
        """Every selected target's gain on ``band``: the joints, then the root travel
        ([1.0] when nothing is selected)."""
        eq = self.state.equalize
        values = [eq.gain(j, band) for j in self.selected.joints]
        if self.selected.root_travel:
            values.append(eq.root_gain(band))
        return values or [1.0]

    def selected_gain(self, band: str) -> tuple[float, bool]:
        """(gain, mixed): the selection's gain on ``band``, mixed if the targets differ."""
        values = self.selected_gains(band)
        return values[0], len(set(values)) > 1

    def gain_table(self) -> GainTable:
        eq = self.state.equalize
        names = () if self.clip is None else tuple(self.clip.skeleton.names)
        bands = tuple(self.bands)
        values = np.array(
            [[eq.root_gain(b) for b in bands], *[[eq.gain(j, b) for b in bands] for j in names]]
        ).reshape(len(names) + 1, len(bands))
        return GainTable((ROOT_TRAVEL, *names), bands, values)

    def plotted_joints(self) -> list[str]:
        """The joints whose channels to plot: the selection, or the root joint for the
        root travel alone (its channels hold the translation)."""
        if self.clip is None:
            return []
        if not self.selected.joints and self.selected.root_travel:
            return [self.clip.skeleton.names[0]]
        return list(self.selected.joints)

    def plotted_joint(self) -> str | None:
        """The joint whose curves are drawn: the first selected one whose channels move
        ("Legs" starts with a hip joint that CMU files leave at zero, and a flat line shows
        nothing of an edit). Found once per clip and selection: every slider step's request
        names it."""
        clip, selected, cached = self.clip, self.selected, self._plotted
        if clip is None:
            return None
        if cached is None or cached[0]() is not clip or cached[1] != selected:
            cached = self._plotted = (weakref.ref(clip), selected, self._moving_joint(clip))
        return cached[2]

    def _moving_joint(self, clip: Motion) -> str | None:
        joints = self.plotted_joints()
        if not joints:
            return None
        sk, channels = clip.skeleton, clip.channels
        for joint in joints:
            j = sk.index(joint)
            start = sk.channel_starts[j]
            block = channels[:, start : start + len(sk.channels[j])]
            if block.size and np.ptp(block, axis=0).max() > 1e-6:
                return joint
        return joints[0]

    # -- editing (each with_* is what one undo step restores) -------------------------------

    def load(self, path: str | Path) -> EditState:
        """Read a clip; raises BVHError and leaves the session as it was on bad input."""
        from ..motion.bvh import load_bvh
        from .sources import stamp_file

        motion = load_bvh(path)
        return replace(self.with_clip(motion, Path(path)), clip_stamp=stamp_file(path))

    def with_clip(self, motion: Motion, path: Path | None) -> EditState:
        """A new clip with fresh gains; the decomposition and rectify choices carry over."""
        return EditState(
            clip=motion,
            clip_path=path,
            decomposition=self.state.decomposition,
            rectify=self.state.rectify,
            repair=self.state.repair,
        )

    def with_decomposition(self, **changes) -> EditState:
        return replace(self.state, decomposition=replace(self.state.decomposition, **changes))

    def with_flags(self, **changes) -> EditState:
        """muted / soloed (sets of bands), rectify (bool), repair (a Repair), contacts."""
        return replace(self.state, **changes)

    def with_gains(self, joints: Iterable[str], band: str, value: float) -> EditState:
        equalize = self.state.equalize.with_gain(joints, band, _clamp(value), False)
        return self.state.with_equalize(equalize)

    def with_selected_gain(self, band: str, value: float) -> EditState:
        """``band`` of every selected joint, and of the root travel if selected, to ``value``."""
        sel = self.selected
        equalize = self.state.equalize.with_gain(sel.joints, band, _clamp(value), sel.root_travel)
        return self.state.with_equalize(equalize)

    def with_selection_reset(self) -> EditState:
        """Every band of the selection back to 1."""
        sel = self.selected
        return self.state.with_equalize(self.state.equalize.without(sel.joints, sel.root_travel))

    def preset_gains(self, preset) -> dict[str, dict[str, float]]:
        """{joint: {band: gain}} a preset (a :class:`~.presets.Preset`) sets on this clip, at
        its rate; keys naming joints this clip lacks are left out
        (:func:`~.presets.unknown_keys`). ValueError without a clip or a joint it sets."""
        from .presets import resolve_preset

        if self.clip is None or self.equalizer is None:
            raise ValueError("open a clip first")
        return resolve_preset(preset, self.clip, self.bands, self.clip.fps, True)

    def preset_root_gains(self, preset) -> dict[str, float]:
        """{band: gain} of the root travel a preset sets on this clip, at its rate."""
        from .presets import resolve_root_gains

        return resolve_root_gains(preset, self.bands, self.clip.fps if self.clip else None)

    def with_preset(self, preset, merge: bool = True) -> EditState:
        """A preset's gains laid over the current ones (``merge`` False: over none, every
        joint and the root travel back to 1 first)."""
        gains = self.gains if merge else {}
        for joint, bands in self.preset_gains(preset).items():
            gains.setdefault(joint, {}).update(bands)
        root = self.state.equalize.root_dict() if merge else {}
        return self.with_all_gains(gains, root | self.preset_root_gains(preset))

    def with_all_gains(self, gains: dict[str, dict[str, float]], root_gains=None) -> EditState:
        root = self.state.equalize.root_dict() if root_gains is None else root_gains
        return self.state.with_equalize(Equalize.of(gains, root))

    def set_state(self, state: EditState, saved: bool = False) -> None:
        """Move to ``state`` (from an edit, an undo or a load), recomputing what changed."""
        old = self.state
        was_dirty = self.dirty
        self.state = state
        if saved:
            self._saved = state
        new_clip = state.clip is not old.clip
        new_bands = not new_clip and state.decomposition != old.decomposition
        new_output = not (new_clip or new_bands) and state.output_key() != old.output_key()
        if new_output:
            # Before telling anyone: the worker starts on the result while they listen.
            self.recompute()
        if (state.operations, state.active) != (old.operations, old.active):
            self.operations_changed.emit()
        if new_clip:
            self._on_new_clip()
        elif new_bands:
            self._decompose()
        elif new_output:
            self.gains_changed.emit()
        if self.dirty != was_dirty:
            self.dirty_changed.emit(self.dirty)

    def mark_saved(self, state: EditState | None = None) -> None:
        """``state`` (default: the current one) is what the file now holds."""
        was_dirty = self.dirty
        self._saved = self.state if state is None else state
        if was_dirty != self.dirty:
            self.dirty_changed.emit(self.dirty)

    def set_selection(self, joints: Iterable[str], root_travel: bool = False) -> None:
        selected = Selection(tuple(joints), bool(root_travel))
        if selected != self.selected:
            self.selected = selected
            self.selection_changed.emit()

    def select_gain_row(self, row: int) -> None:
        """Select what row ``row`` of :meth:`gain_table` shows."""
        if row == 0:
            self.set_selection((), root_travel=True)
        elif self.clip is not None:
            self.set_selection([self.clip.skeleton.names[row - 1]])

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
        self.live = False  # a drag does not outlive its clip
        self.decomposed = None
        self.result = None
        self.stack_cache.clear()
        self.solo_operation = None
        self.frame = 0
        if clip is None:
            self.units = self.figure = self.original_points = None
        else:
            self.units = guess_units(clip)
            self.ground = estimate_ground(clip, self.units)
            self.figure = figure_of(clip)
            # a frame at a time, as drawn: whole they were 1.2x the channels for the session
            self.original_points = FramePoints(clip, self.units, self.ground)
            if not set(self.selected.joints) <= set(clip.skeleton.names):
                self.selected = Selection()
        self.clip_changed.emit()
        self.selection_changed.emit()
        self.frame_changed.emit(0)
        if clip is not None:
            self._decompose()

    def _decompose(self) -> None:
        assert self.state.clip is not None  # called for a clip only
        self.runner.submit("decompose", DecomposeRequest(self.state.clip, self.state.decomposition))
        self._update_busy()

    def effective_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """(J, B) joint gains and (B,) root gains with mute and solo folded in."""
        eq, state = self.equalizer, self.state
        bands = eq.bands
        matrix = eq.gain_matrix(self._gains_of_bands(bands))
        root = np.array([state.equalize.root_gain(b) for b in bands])
        keep = np.array([state.band_audible(b) for b in bands], dtype=float)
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

    def result_key(self) -> tuple:
        """What the output on screen depends on: the edit, and the soloed operation."""
        return (*self.state.output_key(), self.solo_operation)

    def set_solo_operation(self, index: int | None) -> None:
        if index != self.solo_operation:
            self.solo_operation = index
            self.recompute()

    def _apply_request(self):
        state = self.state
        assert self.units is not None  # guessed with the clip, before any decomposition
        if not is_plain(state) or self.solo_operation is not None:
            return self._stack_request()
        matrix, root = self.effective_gains()
        # The contacts detected once per clip, not anew per move: rectify caches its
        # reference-only work by the identity of the reference and of these contacts.
        return ApplyRequest(
            self.equalizer, matrix, root, self.units, self.ground, state.rectify,
            self.contacts, key=self.result_key(), repair=state.repair, frame=self.frame,
            plotted=self._plotted_index(),
        )  # fmt: skip

    def _stack_request(self) -> StackRequest:
        state = self.state
        ops = effective_operations(state, self.bands, self.solo_operation)
        assert state.clip is not None  # a request is built only for a decomposed clip
        stack = Stack(state.clip, self.equalizer, state.decomposition, ops, sources_of(state))
        return StackRequest(
            stack, self.stack_cache, self.units, self.ground, state.rectify, self.contacts,
            key=self.result_key(), repair=state.repair, frame=self.frame,
            plotted=self._plotted_index(),
        )  # fmt: skip

    def _plotted_index(self) -> int | None:
        joint = self.plotted_joint()
        return None if joint is None or self.clip is None else self.clip.skeleton.index(joint)

    def recompute(self) -> None:
        if self.equalizer is None:
            return
        self._let_go_of_shown()  # before the worker starts: it builds the next edit at once
        self.runner.submit("apply", self._apply_request())
        self._update_busy()

    def _let_go_of_shown(self) -> None:
        """A long result on screen keeps its points only while the next is computed."""
        result = self.result
        if result is not None and result.motion is not None and is_long(result.motion):
            self.result = result.let_go()

    def current_result(self) -> Result | None:
        """The result of exactly the state on screen, computed here and now if the worker
        has not delivered it yet (a save must write what is shown, not the previous edit)."""
        state = self.state
        if state.clip is None:
            return None
        result = self.result
        if (
            result is not None
            and result.motion is not None
            and result.clip is state.clip
            and result.key == self.result_key()
        ):
            return result
        if not self._decomposed_current():
            self._adopt(DecomposeRequest(state.clip, state.decomposition)())
        result = self._apply_request()()
        # Shown now: whatever the worker still delivers for older requests is stale.
        self._shown_serial = self.runner.latest_serials().get("apply", 0)
        self.result = result
        self.output_changed.emit()
        return result

    def _decomposed_current(self) -> bool:
        d = self.decomposed
        return (
            d is not None
            and d.clip is self.state.clip
            and d.decomposition == self.state.decomposition
        )

    def _adopt(self, decomposed: Decomposed) -> None:
        self.decomposed = decomposed
        self.decomposition_changed.emit()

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
            decomposed: Decomposed = outcome.value
            latest = self.runner.is_latest(outcome.job)
            if decomposed.clip is self.state.clip and latest and not self._decomposed_current():
                self._adopt(decomposed)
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
        from .session_io import recipe_of

        return recipe_of(self.state, self.bands, recipe_path)


def _clamp(gain: float) -> float:
    """A gain the window sets, within the one GAIN_RANGE."""
    lo, hi = GAIN_RANGE
    return float(np.clip(gain, lo, hi))

"""The operation stack: edited like layers, computed from cached preparations.

Editing: pure functions from one :class:`~.state.EditState` to the next (add, move, enable,
delete, replace, select), so the window records each as one undo step.

Computing: the operations run in order on the opened clip, as ``eqapp apply`` runs a recipe
(:func:`eqapp.core.document.recipe.run_recipe`), with the same functions, so the results agree.
What does not depend on an operation's weights is prepared once and cached by everything it
depends on (the operations before it, the decomposition, the clips): the equalizer's bands,
the texture's aligned and decomposed difference, the blend's aligned and decomposed clips.
A weight drag on one operation is then one weighted sum there plus whatever follows it.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..motion.motion import Motion
from .operations import BASE, Source, Texture
from .state import Decomposition, EditState, Equalize, Operation, Repair

# -- editing -----------------------------------------------------------------------------------


def with_operation(state: EditState, op: Operation, at: int | None = None) -> EditState:
    """``op`` inserted at ``at`` (default: after the active one) and made active."""
    ops = list(state.operations)
    at = min(state.active + 1, len(ops)) if at is None else at
    ops.insert(at, op)
    return replace(state, operations=tuple(ops), active=at)


def with_replaced(state: EditState, index: int, op: Operation) -> EditState:
    ops = list(state.operations)
    ops[index] = op
    return replace(state, operations=tuple(ops))


def with_moved(state: EditState, index: int, to: int) -> EditState:
    """Operation ``index`` moved to position ``to``; it stays the active one."""
    ops = list(state.operations)
    to = max(0, min(len(ops) - 1, to))
    ops.insert(to, ops.pop(index))
    return replace(state, operations=tuple(ops), active=to)


def with_enabled(state: EditState, index: int, on: bool) -> EditState:
    return with_replaced(state, index, replace(state.operations[index], enabled=bool(on)))


def without_operation(state: EditState, index: int) -> EditState:
    ops = list(state.operations)
    del ops[index]
    active = max(0, min(state.active if state.active < index else state.active - 1, len(ops) - 1))
    return replace(state, operations=tuple(ops), active=active, sources=_used(state, ops))


def with_active(state: EditState, index: int) -> EditState:
    return replace(state, active=int(index))


def with_source(state: EditState, source: Source) -> EditState:
    """``source`` added (replacing one of the same name)."""
    kept = tuple(s for s in state.sources if s.name != source.name)
    return replace(state, sources=(*kept, source))


def unique_name(state: EditState, stem: str) -> str:
    """A source name not yet taken, from a file stem."""
    taken = {s.name for s in state.sources} | {BASE}
    name, k = stem or "clip", 2
    while name in taken:
        name, k = f"{stem}_{k}", k + 1
    return name


def _used(state: EditState, ops: Sequence[Operation]) -> tuple[Source, ...]:
    names = {n for op in ops if not isinstance(op, Equalize) for n in op.inputs()}
    return tuple(s for s in state.sources if s.name in names)


def describe(op: Operation) -> str:
    """One line for the stack's list."""
    if isinstance(op, Equalize):
        joints = len(op.gains)
        return f"Equalize · {joints} joint{'s' if joints != 1 else ''} changed"
    if isinstance(op, Texture):
        name = op.texture or "this clip"
        return f"Texture from {name} · {len(op.joints)} joints"
    names = ", ".join(c or "this clip" for c in op.clips)
    return f"Blend {names}"


def solo_of(ops: Sequence[Operation], index: int) -> tuple[Operation, ...]:
    """The stack with only operation ``index`` enabled ("solo this operation")."""
    return tuple(replace(op, enabled=(k == index)) for k, op in enumerate(ops))


# -- computing ---------------------------------------------------------------------------------


class StackCache:
    """Preparations by what they depend on; a few kept, least recently used dropped.
    Shared by the UI thread (a save computes now) and the worker, hence the lock."""

    def __init__(self, size: int = 12):
        self._size = size
        self._lock = threading.Lock()
        self._entries: OrderedDict = OrderedDict()
        self._times: dict = {}  # (id of a source clip, warp) -> (clip, times)
        self._latest: dict = {}  # an operation's place -> its newest preparation

    def get(self, key, make: Callable[[], object]):
        with self._lock:
            if key in self._entries:
                self._entries.move_to_end(key)
                return self._entries[key]
        value = make()  # outside the lock: a long preparation blocks no reader
        with self._lock:
            self._entries[key] = value
            while len(self._entries) > self._size:
                self._entries.popitem(last=False)
        return value

    def clear(self) -> None:
        with self._lock:
            self._entries.clear()
            self._times.clear()
            self._latest.clear()

    def latest(self, place):
        """The preparation :meth:`note_latest` last kept for ``place``, or None."""
        with self._lock:
            return self._latest.get(place)

    def note_latest(self, place, value) -> None:
        """``value`` the newest preparation of the operation at ``place`` (what the next one
        there, after an earlier operation's step, is derived from)."""
        with self._lock:
            self._latest[place] = value

    def note_times(self, clip: Motion, warp, times) -> None:
        """What the newest preparation aligning ``clip`` under ``warp`` took: (F_ref,) its
        own frame time per reference frame (for its ghost; None drops it)."""
        with self._lock:
            self._times[id(clip), warp] = (clip, times)

    def times(self, clip: Motion, warp):
        """:meth:`note_times`'s times of ``clip`` under ``warp``, or None before any."""
        with self._lock:
            hit = self._times.get((id(clip), warp))
        return hit[1] if hit is not None and hit[0] is clip else None


@dataclass(frozen=True, eq=False)
class Stack:
    """Everything the stack's output depends on, captured for the worker."""

    clip: Motion
    equalizer: object  # the Equalizer of ``clip`` under ``decomposition`` (already built)
    decomposition: Decomposition
    operations: tuple[Operation, ...]  # mute and solo already baked into the gains
    sources: Mapping[str, Motion]

    def run(self, cache: StackCache) -> Motion:
        current = self.clip
        last = max((i for i, op in enumerate(self.operations) if op.enabled), default=-1)
        for index, op in enumerate(self.operations):
            if not op.enabled:
                continue
            if index == last:
                return self._step(index, op, current, cache)
            if _passes_on(op, self.operations[index + 1 :]):
                continue
            # An intermediate result is the next operation's input: kept, so a drag on a
            # later operation does not recompute the earlier ones.
            key = (*self._prefix(index + 1), "out")
            current = cache.get(key, _Step(self, index, op, current, cache))
        return current

    def _step(self, index: int, op: Operation, current: Motion, cache: StackCache) -> Motion:
        before = self._prefix(index)
        if isinstance(op, Equalize):
            eq: Any = self.equalizer
            if current is not self.clip:
                eq = cache.get((*before, "equalize"), lambda: self._equalizer(current))
            return eq.apply(op.gains_dict(), op.root_dict())
        deco = self.decomposition.as_dict()
        if isinstance(op, Texture):
            from ..edit.texture import TextureMix, texture_weights

            clip = self._clip(op.texture, self.clip)
            key = (*before, "texture", clip, op.joints, op.warp)

            def texture_mix():
                eq = self._equalizer_of(current, current, before, cache)
                # aligned (DTW for "auto") with or without joints, so the ghost plays warped
                # from the start, and choosing joints later does not align again
                aligned = cache.get(
                    (*before, "aligned", clip, op.warp), lambda: _aligned(current, clip, op.warp)
                )
                return TextureMix(
                    current, clip, op.joints, op.warp, **deco, equalizer=eq, aligned=aligned
                )

            mix: Any = cache.get(key, texture_mix)
            cache.note_times(clip, op.warp, mix.times)
            return mix.apply(texture_weights(dict(op.weights), mix.bands))
        from ..edit.blend import BlendMix, check_blend_weights

        clips = tuple(self._clip(n, current) for n in op.clips)
        key = (*before, "blend", clips, op.warp)

        # Where the blend reads the edit so far as its reference only, an earlier operation's
        # step changes a few joints of it: the newest preparation here is derived from
        # (:meth:`BlendMix.rereferenced`), not the whole blend prepared again.
        place = (index, op.clips, op.warp, *self._prefix(0))
        derivable = op.clips[0] == BASE and BASE not in op.clips[1:]

        def blend_mix():
            previous = cache.latest(place) if derivable else None
            derived = None if previous is None else _rereferenced(previous, current)
            if derived is not None:
                return derived
            eq = self._equalizer_of(clips[0], current, before, cache)
            carried_from = self.clip if op.clips[0] == BASE else None  # as recipe.run_recipe
            warp = _blend_warp(op.warp)
            return BlendMix(clips, warp, **deco, equalizer=eq, carried_from=carried_from)

        blend: Any = cache.get(key, blend_mix)
        for clip, times in zip(clips[1:], blend.times[1:], strict=True):
            cache.note_times(clip, op.warp, times)
        out = blend.apply(check_blend_weights(dict(op.weights), blend.bands, len(clips)))
        if derivable:
            cache.note_latest(place, blend)
        return out

    def _equalizer_of(self, motion: Motion, current: Motion, before: tuple, cache: StackCache):
        """``motion``'s equalizer: the session's for the opened clip, the one an equalize
        at this point of the stack would use for ``current``, else one kept by clip."""
        if motion is self.clip:
            return self.equalizer
        key = (*before, "equalize") if motion is current else ("equalize", motion, before[1])
        return cache.get(key, lambda: self._equalizer(motion))

    def _prefix(self, end: int) -> tuple:
        """What the input of operation ``end`` depends on."""
        sources = tuple(sorted(self.sources.items(), key=lambda kv: kv[0]))
        return (self.clip, self.decomposition, sources, _enabled(self.operations[:end]))

    def _equalizer(self, motion: Motion):
        from ..edit.equalizer import Equalizer

        return Equalizer(motion, **self.decomposition.as_dict())

    def _clip(self, name: str, base: Motion) -> Motion:
        if name == BASE:
            return base
        try:
            return self.sources[name]
        except KeyError:
            raise ValueError(f"no clip named {name!r} is open for this operation") from None


@dataclass(frozen=True)
class _Step:
    """One operation of a run, as the cache's ``make``."""

    stack: Stack
    index: int
    op: Operation
    current: Motion
    cache: StackCache

    def __call__(self) -> Motion:
        return self.stack._step(self.index, self.op, self.current, self.cache)


def _aligned(reference: Motion, clip: Motion, warp):
    """``clip`` on ``reference``'s joints and unit (for a texture), put in phase with it."""
    from ..edit.retarget import on_reference
    from ..edit.warp import alignment

    return alignment(reference, on_reference(reference, clip, "texture", ()), _blend_warp(warp))


def _rereferenced(mix, reference: Motion):
    """``mix`` (a BlendMix) for ``reference`` as its first clip, derived when the two first
    clips differ on few joints' channels (else None: prepare it whole)."""
    old = mix.smap.motion
    if old.skeleton.names != reference.skeleton.names or old.n_frames != reference.n_frames:
        return None
    differs = np.any(old.channels != reference.channels, axis=0)  # (C,) channel columns
    joints = np.unique(_channel_joint(reference.skeleton)[differs])
    if 2 * len(joints) > reference.skeleton.n_joints:
        return None
    return mix.rereferenced(reference, joints.tolist())


def _channel_joint(skeleton) -> np.ndarray:
    """(C,) the joint each channel column belongs to."""
    out = np.zeros(skeleton.n_channels, dtype=np.intp)
    for j in range(skeleton.n_joints):
        out[list(skeleton.rotation_columns[j])] = j
        out[list(skeleton.position_columns[j].values())] = j
    return out


def _passes_on(op: Operation, after: Sequence[Operation]) -> bool:
    """Whether ``op`` is an equalize of every gain 1 (its input exactly) before a texture or
    blend: skipped, that one reads the same clip (the opened one: the session's equalizer,
    not another one of the same clip, 6x its channels, beside it)."""
    if not isinstance(op, Equalize) or op.gains or op.root_gains:
        return False
    following = next((o for o in after if o.enabled), None)
    return following is not None and not isinstance(following, Equalize)


def _enabled(ops: Sequence[Operation]) -> tuple[Operation, ...]:
    """What an output depends on: the enabled operations (a disabled one changes nothing)."""
    return tuple(op for op in ops if op.enabled)


def _blend_warp(warp):
    return list(warp) if isinstance(warp, tuple) else warp


def is_plain(state: EditState) -> bool:
    """True for the stack the session computes on its fast path: one enabled equalize."""
    ops = state.operations
    return len(ops) == 1 and isinstance(ops[0], Equalize) and ops[0].enabled


@dataclass(frozen=True, eq=False)
class StackRequest:
    """The whole stack → edited clip → (rectified) → display points, for the runner."""

    stack: Stack
    cache: StackCache
    units: object  # eqapp.core.motion.units.Units
    ground: float
    rectify: bool
    contacts: object
    key: tuple = ()
    repair: Repair = field(default_factory=Repair)
    frame: int = 0  # the frame on screen when asked: its points are made on the worker
    plotted: int | None = None  # the joint whose curves are drawn: its channels made there

    def __call__(self):
        from .jobs import finish

        return finish(self.stack.clip, self.stack.run(self.cache), self)


def effective_operations(state: EditState, bands: Sequence[str], solo: int | None = None):
    """The operations as they compute: the edited equalize with mute and solo baked in (as a
    saved recipe holds them), and only operation ``solo`` enabled when one is soloed."""
    from .session_io import baked_gains

    ops = list(state.operations)
    index = state.equalize_index()
    if index is not None and (state.muted or state.soloed):
        gains, root = baked_gains(state, list(bands))
        ops[index] = replace(Equalize.of(gains, root), enabled=ops[index].enabled)
    if solo is not None and 0 <= solo < len(ops):
        ops = list(solo_of(ops, solo))
    return tuple(ops)


def sources_of(state: EditState) -> dict[str, Motion]:
    return {s.name: s.motion for s in state.sources}


def load_source(state: EditState, path) -> Source:
    """A clip read for texture or blend, named after its file (unique in ``state``);
    raises BVHError (a ValueError) on bad input."""
    from pathlib import Path

    from ..motion.bvh import load_bvh
    from .sources import stamp_file

    path = Path(path)
    motion = load_bvh(path)
    return Source(unique_name(state, path.stem), path, motion, stamp_file(path))

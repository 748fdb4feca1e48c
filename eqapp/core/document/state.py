"""The typed values of an editing session: immutable, so an undo step is one reference.

:class:`EditState` is what a save records and an undo restores: the clip, its
:class:`Decomposition`, a stack of operations (today the one :class:`Equalize` the window
edits; texture and blend join it when the window grows an operation stack) and the flags.
:class:`Selection` is what the equalizer acts on: joints, and the root's travel as a channel
of its own (not a joint: its gains are the ``root_gains`` of the equalize operation).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from ..motion.motion import Motion
from .operations import Blend, Source, Texture

if TYPE_CHECKING:
    from ..feet.contacts import Contacts

#: What the window offers for a gain: sliders, value fields and clamping all use it.
GAIN_RANGE = (0.0, 3.0)
#: What a recipe may hold, |gain| at most this. Wider than the window's range on purpose:
#: recipes come from scripts too, where a negative gain (a band inverted) or a strong boost
#: is a legitimate experiment; the window shows such gains and clamps only what it sets.
RECIPE_GAIN_LIMIT = 10.0
#: The label of the root's travel (its translation channels) wherever it is listed.
ROOT_TRAVEL = "Root travel"

BandGains = tuple[tuple[str, float], ...]  # ((band, gain), ...) sorted, gains of 1 left out


@dataclass(frozen=True)
class Decomposition:
    """How the clip is split into bands (the recipe's "decomposition" object)."""

    wavelet: str = "db4"
    transform: str = "swt"
    levels: int | None = None
    rotations: str = "rotvec"
    mode: str = "antireflect"

    @classmethod
    def from_dict(cls, values: Mapping) -> Decomposition:
        """From a recipe's object; an unknown key is a ValueError naming it."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"decomposition.{unknown[0]}: unknown key")
        return cls(**values)

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _band_gains(row: Mapping[str, float]) -> BandGains:
    return tuple(sorted((b, float(g)) for b, g in row.items() if float(g) != 1.0))


@dataclass(frozen=True)
class Equalize:
    """The equalize operation: a gain per joint and band, and per band of the root travel."""

    gains: tuple[tuple[str, BandGains], ...] = ()  # sorted by joint, empty rows left out
    root_gains: BandGains = ()
    enabled: bool = True
    op: ClassVar[str] = "equalize"

    @classmethod
    def of(cls, gains: Mapping[str, Mapping[str, float]], root_gains=None) -> Equalize:
        """Normalised: gains of 1 and empty joints left out, so equal edits compare equal."""
        rows = ((joint, _band_gains(gains[joint])) for joint in sorted(gains))
        return cls(tuple(r for r in rows if r[1]), _band_gains(root_gains or {}))

    @cached_property
    def _lookup(self) -> dict[tuple[str, str], float]:
        return {(joint, band): g for joint, row in self.gains for band, g in row}

    def gain(self, joint: str, band: str) -> float:
        return self._lookup.get((joint, band), 1.0)

    def root_gain(self, band: str) -> float:
        return dict(self.root_gains).get(band, 1.0)

    def gains_dict(self) -> dict[str, dict[str, float]]:
        """A fresh, mutable copy: {joint: {band: gain}}."""
        return {joint: dict(row) for joint, row in self.gains}

    def root_dict(self) -> dict[str, float]:
        return dict(self.root_gains)

    def with_gain(self, joints: Iterable[str], band: str, value: float, root: bool) -> Equalize:
        """``band`` set to ``value`` on ``joints`` (and on the root travel if ``root``)."""
        gains = self.gains_dict()
        for joint in joints:
            gains.setdefault(joint, {})[band] = value
        roots = self.root_dict()
        if root:
            roots[band] = value
        return replace(Equalize.of(gains, roots), enabled=self.enabled)

    def without(self, joints: Iterable[str], root: bool) -> Equalize:
        """Every band of ``joints`` (and of the root travel if ``root``) back to 1."""
        drop = set(joints)
        gains = {j: row for j, row in self.gains_dict().items() if j not in drop}
        return replace(Equalize.of(gains, {} if root else self.root_dict()), enabled=self.enabled)


Operation = Equalize | Texture | Blend  # the stack: eqapp.core.document.stack edits it


@dataclass(frozen=True)
class SourceStamp:
    """A source file as it was read: its size and content hash (sha256, hex)."""

    size: int
    sha256: str


@dataclass(frozen=True)
class Repair:
    """How the feet are repaired when rectify is on: the solver ("fast" or "optimize") and
    whether the knees keep to the original's own range (the recipe's rectify.mode/limits)."""

    mode: str = "fast"
    limits: bool = True

    def __post_init__(self) -> None:
        if self.mode not in ("fast", "optimize"):
            raise ValueError(f"unknown repair mode {self.mode!r}; expected fast or optimize")


@dataclass(frozen=True)
class EditState:
    """Everything an undo step restores."""

    clip: Motion | None = None
    clip_path: Path | None = None
    clip_stamp: SourceStamp | None = None
    #: The file's frames (first, last) inclusive that ``clip`` holds; None: all of them
    #: (a trimmed calibration T-pose is (1, F - 1); recipes keep it as sources.*.frames).
    clip_frames: tuple[int, int] | None = None
    decomposition: Decomposition = field(default_factory=Decomposition)
    operations: tuple[Operation, ...] = (Equalize(),)
    sources: tuple[Source, ...] = ()  # the clips texture and blend read besides ``clip``
    active: int = 0  # the operation the panels edit (not part of the edit)
    muted: frozenset = frozenset()
    soloed: frozenset = frozenset()
    rectify: bool = False
    repair: Repair = field(default_factory=Repair)
    contacts: Contacts | None = None  # the user's contacts, or None for automatic

    @property
    def equalize(self) -> Equalize:
        """The equalize operation the window edits: the active one, else the first (a
        neutral one, not yet in the stack, when there is none)."""
        index = self.equalize_index()
        op = None if index is None else self.operations[index]
        return op if isinstance(op, Equalize) else Equalize()

    def equalize_index(self) -> int | None:
        ops = self.operations
        if 0 <= self.active < len(ops) and isinstance(ops[self.active], Equalize):
            return self.active
        return next((i for i, op in enumerate(ops) if isinstance(op, Equalize)), None)

    def with_equalize(self, equalize: Equalize) -> EditState:
        """The edited equalize replaced (put first in the stack if it had none)."""
        ops = list(self.operations)
        index = self.equalize_index()
        if index is None:
            return replace(self, operations=(equalize, *ops), active=0)
        ops[index] = equalize
        return replace(self, operations=tuple(ops))

    def gains_dict(self) -> dict[str, dict[str, float]]:
        return self.equalize.gains_dict()

    def output_key(self) -> tuple:
        """What the output depends on, for this clip."""
        return (
            self.decomposition,
            self.operations,
            self.sources,
            self.equalize_index(),  # mute and solo act on the edited equalize
            self.muted,
            self.soloed,
            self.rectify,
            self.repair,
            self.contacts,
        )

    def edit_key(self) -> tuple:
        """What a save records: a change here makes the session dirty (the clip's length
        too: trimming frames off the opened clip is an edit)."""
        frames = None if self.clip is None else self.clip.n_frames
        return (self.clip_path, frames, self.clip_frames, *self.output_key())

    def band_audible(self, band: str) -> bool:
        if self.soloed:
            return band in self.soloed
        return band not in self.muted


@dataclass(frozen=True)
class Selection:
    """What the equalizer acts on: joints (in tree order) and/or the root travel."""

    joints: tuple[str, ...] = ()
    root_travel: bool = False

    def __bool__(self) -> bool:
        return bool(self.joints) or self.root_travel

    def labels(self) -> tuple[str, ...]:
        """What the user reads: the root travel first, then the joints."""
        return ((ROOT_TRAVEL,) if self.root_travel else ()) + self.joints

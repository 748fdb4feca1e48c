"""The texture and blend operations of the stack, and the extra source clips they read.

Frozen values like :class:`~.state.Equalize`, so an undo step is one reference and a changed
operation compares unequal. Each operation has ``enabled`` (a disabled one is skipped, as a
hidden layer) and converts to and from its recipe object.

Clip names are the recipe's source names, except :data:`BASE`: the clip the session opened.
In a texture it is that clip as loaded; in a blend it is the motion as edited so far (the
recipe's rule for a blend clip named like the base).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import ClassVar

from ..motion.motion import Motion

#: The name operations use for the session's own clip.
BASE = ""
#: Band weights of texture and blend, as the recipe allows them.
WEIGHT_RANGE = (-0.5, 1.5)

Pairs = tuple[tuple[float, float], ...]
Warp = None | str | Pairs  # None: in phase; "auto": DTW; pairs: (t_ref, t_other) frames


@dataclass(frozen=True, eq=False)
class Source:
    """A clip an operation reads besides the opened one: its name, file and motion."""

    name: str
    path: Path
    motion: Motion
    stamp: object = None  # state.SourceStamp, or None
    #: The file's frames (first, last) inclusive that ``motion`` holds; None: all of them
    #: (the recipe's ``sources.<name>.frames``, kept so a re-save does not drop it).
    frames: tuple[int, int] | None = None


def warp_of(value) -> Warp:
    """A recipe's warp (None, "auto", [[a, b], ...] or {"pairs": ...}) as a frozen value."""
    if isinstance(value, Mapping):
        value = value["pairs"]
    if value is None or isinstance(value, str):
        return value
    return tuple((float(a), float(b)) for a, b in value)


def warp_json(warp: Warp):
    if warp is None or isinstance(warp, str):
        return warp
    return [[a, b] for a, b in warp]


@dataclass(frozen=True)
class Texture:
    """Style texturing (eq. 3): the details of ``joints`` mixed from the ``texture`` clip."""

    texture: str
    joints: tuple[str, ...] = ()
    weights: tuple[tuple[str, float], ...] = ()  # (band, w), bands not named: w = 0
    warp: Warp = "auto"
    enabled: bool = True
    op: ClassVar[str] = "texture"

    @classmethod
    def of(cls, texture: str, joints: Sequence[str], weights: Mapping[str, float], warp="auto"):
        return cls(texture, tuple(joints), _weights(weights), warp_of(warp))

    def weight(self, band: str) -> float:
        return dict(self.weights).get(band, 0.0)

    def with_weight(self, band: str, value: float) -> Texture:
        weights = dict(self.weights)
        weights[band] = _clamp(value)
        return replace(self, weights=_weights(weights))

    def inputs(self) -> tuple[str, ...]:
        """The clips this operation reads."""
        return (self.texture,)

    def recipe(self, names: Mapping[str, str]) -> dict:
        """The recipe object; ``names`` maps clip names to the recipe's source names."""
        out = {
            "op": "texture",
            "texture": names[self.texture],
            "joints": list(self.joints),
            "weights": dict(self.weights),
            "warp": warp_json(self.warp),
        }
        return _with_enabled(out, self.enabled)


@dataclass(frozen=True)
class Blend:
    """Multiresolution blending: per band, one weight per clip; the first is the reference."""

    clips: tuple[str, ...]
    weights: tuple[tuple[str, tuple[float, ...]], ...] = ()  # bands not named: [1, 0, ...]
    warp: Warp = None
    enabled: bool = True
    op: ClassVar[str] = "blend"

    @classmethod
    def of(cls, clips: Sequence[str], weights: Mapping[str, Sequence[float]], warp=None):
        rows = tuple(sorted((b, tuple(float(v) for v in row)) for b, row in weights.items()))
        return cls(tuple(clips), rows, warp_of(warp))

    def inputs(self) -> tuple[str, ...]:
        return self.clips

    def row(self, band: str) -> tuple[float, ...]:
        """The weights of ``band``, one per clip."""
        default = (1.0,) + (0.0,) * (len(self.clips) - 1)
        return dict(self.weights).get(band, default)

    def with_row(self, band: str, values: Sequence[float]) -> Blend:
        rows = dict(self.weights)
        rows[band] = tuple(float(v) for v in values)
        return replace(self, weights=tuple(sorted(rows.items())))

    def with_weight(self, band: str, clip: int, value: float) -> Blend:
        """Clip ``clip``'s weight on ``band`` set; the last clip's follows so the row sums
        to 1 (the first clip's when ``clip`` is the last)."""
        row = list(self.row(band))
        follower = len(row) - 1 if clip != len(row) - 1 else 0
        if follower == clip:  # a single clip: its weight is 1
            return self.with_row(band, [1.0])
        rest = sum(v for k, v in enumerate(row) if k not in (clip, follower))
        lo, hi = WEIGHT_RANGE
        # The edited weight stops where the follower would leave the range.
        row[clip] = float(min(1.0 - rest - lo, max(1.0 - rest - hi, _clamp(value))))
        row[follower] = 1.0 - rest - row[clip]
        return self.with_row(band, row)

    def row_valid(self, band: str) -> bool:
        row = self.row(band)
        lo, hi = WEIGHT_RANGE
        return abs(sum(row) - 1.0) <= 1e-6 and all(lo <= v <= hi for v in row)

    def normalised(self, band: str) -> Blend:
        """``band``'s row scaled to sum to 1 (equal weights if it sums to 0), then clamped."""
        row = list(self.row(band))
        total = sum(row)
        row = [1.0 / len(row)] * len(row) if abs(total) < 1e-9 else [v / total for v in row]
        row = [_clamp(v) for v in row]
        row[-1] = 1.0 - sum(row[:-1])
        return self.with_row(band, row)

    def with_clip(self, name: str) -> Blend:
        """One more clip, weight 0 on every band."""
        rows = tuple((b, (*row, 0.0)) for b, row in self.weights)
        return replace(self, clips=(*self.clips, name), weights=rows)

    def recipe(self, names: Mapping[str, str]) -> dict:
        out = {
            "op": "blend",
            "clips": [names[c] for c in self.clips],
            "weights": {b: list(row) for b, row in self.weights},
            "warp": warp_json(self.warp),
        }
        return _with_enabled(out, self.enabled)


def _weights(weights: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
    return tuple(sorted((b, float(w)) for b, w in weights.items()))


def _clamp(value: float) -> float:
    lo, hi = WEIGHT_RANGE
    return float(min(hi, max(lo, value)))


def _with_enabled(out: dict, enabled: bool) -> dict:
    if not enabled:
        out["enabled"] = False
    return out

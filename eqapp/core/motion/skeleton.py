"""The rest skeleton of a BVH file: joints, parents, offsets, channels, rotation orders.

Glossary: J joints, C channels in total; a joint's *order* is the axes of its rotation
channels in file order ("ZYX" for "Zrotation Yrotation Xrotation"), composed intrinsically,
R = Rz·Ry·Rx, as BVH means it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
CHANNEL_NAMES = POSITION_CHANNELS + ROTATION_CHANNELS


@dataclass(frozen=True)
class EndSite:
    parent: int
    offset: tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Joints in file (depth-first) order, so a parent always comes before its children."""

    names: tuple[str, ...]
    parents: np.ndarray  # (J,) int, -1 for a root
    offsets: np.ndarray  # (J, 3) rest offsets from the parent, file units
    channels: tuple[tuple[str, ...], ...]  # per joint, channel names in file order
    end_sites: tuple[EndSite, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        object.__setattr__(self, "parents", np.asarray(self.parents, dtype=np.intp))
        object.__setattr__(self, "offsets", np.asarray(self.offsets, dtype=np.float64))
        self.parents.setflags(write=False)
        self.offsets.setflags(write=False)

    @property
    def n_joints(self) -> int:
        return len(self.names)

    @cached_property
    def n_channels(self) -> int:
        return sum(len(c) for c in self.channels)

    @cached_property
    def channel_starts(self) -> np.ndarray:
        """Column of each joint's first channel in the (F, C) matrix."""
        counts = [len(c) for c in self.channels]
        return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.intp)

    @cached_property
    def rotation_orders(self) -> tuple[str, ...]:
        """Per joint, the axes of its rotation channels in file order ("" when none)."""
        return tuple(
            "".join(c[0] for c in chans if c.endswith("rotation")) for chans in self.channels
        )

    @cached_property
    def joints_by_order(self) -> dict[str, np.ndarray]:
        """Rotation order → the joints (ascending) that rotate in it; joints without
        rotation channels are left out."""
        groups: dict[str, list[int]] = {}
        for j, order in enumerate(self.rotation_orders):
            if order:
                groups.setdefault(order, []).append(j)
        return {order: np.array(joints, dtype=np.intp) for order, joints in groups.items()}

    @cached_property
    def rotation_columns(self) -> tuple[np.ndarray, ...]:
        """Per joint, the (F, C) columns of its rotation channels in file order."""
        return tuple(self._columns(j, "rotation") for j in range(self.n_joints))

    @cached_property
    def position_columns(self) -> tuple[dict[int, int], ...]:
        """Per joint, {axis index: column} for its position channels."""
        out = []
        for j, chans in enumerate(self.channels):
            start = self.channel_starts[j]
            out.append(
                {
                    "XYZ".index(c[0]): int(start + k)
                    for k, c in enumerate(chans)
                    if c.endswith("position")
                }
            )
        return tuple(out)

    def _columns(self, j: int, kind: str) -> np.ndarray:
        start = self.channel_starts[j]
        return np.array(
            [start + k for k, c in enumerate(self.channels[j]) if c.endswith(kind)], dtype=np.intp
        )

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no joint named {name!r} in this skeleton") from None

    def children(self, j: int) -> list[int]:
        return [int(k) for k in np.flatnonzero(self.parents == j)]

    def ancestors(self, j: int) -> list[int]:
        """Joint ``j``'s parent, its parent's, … up to the root."""
        out, k = [], int(self.parents[j])
        while k >= 0:
            out.append(k)
            k = int(self.parents[k])
        return out

    @cached_property
    def depths(self) -> np.ndarray:
        depth = np.zeros(self.n_joints, dtype=np.intp)
        for j, p in enumerate(self.parents):
            depth[j] = 0 if p < 0 else depth[p] + 1
        return depth

    @cached_property
    def levels(self) -> tuple[np.ndarray, ...]:
        """Joints grouped by depth: forward kinematics runs one batched step per level."""
        return tuple(np.flatnonzero(self.depths == d) for d in range(int(self.depths.max()) + 1))

    def channel_labels(self) -> list[str]:
        """ "Joint.Xrotation" for every column of the channel matrix."""
        return [
            f"{n}.{c}" for n, chans in zip(self.names, self.channels, strict=True) for c in chans
        ]

    def rest_positions(self) -> np.ndarray:
        """(J, 3) global joint positions with every rotation zero and OFFSETs as given."""
        pos = np.zeros((self.n_joints, 3))
        for j, p in enumerate(self.parents):
            pos[j] = self.offsets[j] if p < 0 else pos[p] + self.offsets[j]
        return pos

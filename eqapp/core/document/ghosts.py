"""The clips texture and blend read, drawn as their own ghosts beside the edit.

Each source clip's display points are computed once (cached by the Source) and shown at the
frame the operation's warp puts against the reference's frame: the times the operation's
preparation aligned the clip by (dynamic time warping for "auto", h(t) through the pins, the
same instant for clips in phase, whatever the two frame rates), noted in the stack's cache;
until the worker has prepared it, h(t) through the pins, else the same frame number.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from .display import display_points, estimate_ground, figure_of
from .operations import BASE, Blend, Source, Texture


@dataclass(frozen=True, eq=False)
class Ghost:
    """One source clip ready to draw: (F, P, 3) display points and the figure's parents."""

    name: str
    points: np.ndarray
    parents: np.ndarray
    body: int = 0  # see display.Figure.body


class GhostCache:
    def __init__(self):
        self._lock = threading.Lock()
        self._ghosts: dict[int, tuple[Source, Ghost]] = {}

    def ghost(self, source: Source) -> Ghost:
        with self._lock:
            hit = self._ghosts.get(id(source))
            if hit is not None and hit[0] is source:
                return hit[1]
        from ..motion.units import guess_units

        motion = source.motion
        units = guess_units(motion)
        points = display_points(motion, units, estimate_ground(motion, units))
        figure = figure_of(motion)
        ghost = Ghost(source.name, points, figure.parents, figure.body)
        with self._lock:
            self._ghosts = {k: v for k, v in self._ghosts.items() if v[0] is not source}
            self._ghosts[id(source)] = (source, ghost)
        return ghost


def ghost_frame(op, n_other: int, frame: int, times=None) -> int:
    """The other clip's frame shown against reference ``frame`` under ``op``'s warp;
    ``times``: (F_ref,) the other clip's frame time per reference frame, as its preparation
    aligned it (:meth:`~.stack.StackCache.times`), when known."""
    warp = op.warp
    t = float(frame)
    if times is not None and len(times):
        t = float(times[min(max(frame, 0), len(times) - 1)])
    elif isinstance(warp, tuple) and warp and not isinstance(warp[0][0], tuple):
        from ..edit.warp import warp_function

        t = float(warp_function(warp, frame + 1)[frame])
    return int(np.clip(round(t), 0, n_other - 1))


def op_sources(op, sources) -> list[Source]:
    """The source clips ``op`` reads (the opened clip itself is no extra ghost)."""
    if not isinstance(op, (Texture, Blend)):
        return []
    by_name = {s.name: s for s in sources}
    return [by_name[n] for n in op.inputs() if n != BASE and n in by_name]

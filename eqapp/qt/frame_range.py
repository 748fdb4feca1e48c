"""The span of frames a timeline-like row shows: the whole clip, or a zoomed part of it.

A long clip's contacts cannot be read or grabbed at the scale of the whole clip (100,000
frames put a contact's both ends in one pixel), so a row zooms about the pointer with the
wheel, pans, and pages to keep the playhead in view. Qt-free: frames in, frames out.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

#: one wheel notch (120 eighths of a degree) shows this fraction of the frames it showed
ZOOM_PER_NOTCH = 0.8
#: the narrowest span, in seconds of the clip: a few contacts at a walk
MIN_SECONDS = 1.0


@dataclass(frozen=True)
class FrameRange:
    """Frames ``first`` .. ``last`` (floats, so zooming about a point keeps it fixed) of a
    clip of ``n_frames`` at ``fps``."""

    n_frames: int
    fps: float
    first: float = 0.0
    last: float | None = None  # None: the clip's last frame

    @property
    def end(self) -> float:
        return float(max(self.n_frames - 1, 1)) if self.last is None else self.last

    @property
    def span(self) -> float:
        return self.end - self.first

    @property
    def whole(self) -> bool:
        return self.first <= 0 and self.end >= max(self.n_frames - 1, 1)

    def fraction(self, frame: float) -> float:
        """Where ``frame`` sits across the span: 0 at ``first``, 1 at the end."""
        return (frame - self.first) / self.span

    def frame_at(self, fraction: float) -> float:
        return self.first + fraction * self.span

    def zoomed(self, about: float, notches: float) -> FrameRange:
        """``notches`` of the wheel in (positive) or out about frame ``about``, which stays
        where it is; never narrower than :data:`MIN_SECONDS` nor wider than the clip."""
        n = max(self.n_frames - 1, 1)
        narrowest = min(float(n), max(MIN_SECONDS * self.fps, 2.0))
        span = min(max(self.span * ZOOM_PER_NOTCH**notches, narrowest), float(n))
        about = min(max(about, self.first), self.end)
        first = about - self.fraction(about) * span
        return self._placed(first, span)

    def panned(self, frames: float) -> FrameRange:
        return self._placed(self.first + frames, self.span)

    def showing(self, frame: float) -> FrameRange:
        """The same span paged so that ``frame`` is in it (playback runs off its edge)."""
        if self.first <= frame <= self.end:
            return self
        return self._placed(frame if frame > self.end else frame - self.span, self.span)

    def _placed(self, first: float, span: float) -> FrameRange:
        n = float(max(self.n_frames - 1, 1))
        first = min(max(first, 0.0), n - span)
        if first <= 0 and span >= n:
            return replace(self, first=0.0, last=None)
        return replace(self, first=first, last=first + span)

"""What the curve plots draw, as numbers (pure numpy; the Qt plots only feed these to
pyqtgraph): Euler angles without their ±180° wrap, and bands stacked in lanes."""

from __future__ import annotations

import numpy as np

from ..core.motion.rotations import unwrap_degrees  # the one home of angle unwrapping

__all__ = ["band_lanes", "unwrap_degrees", "unwrap_like"]


def unwrap_like(angles: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``angles`` (F, k) unwrapped, then shifted by whole turns so that each column starts
    where ``reference`` (F, k, already unwrapped) starts: the output curve lies on the input's
    branch, never 360° away from it."""
    out = unwrap_degrees(np.asarray(angles, dtype=np.float64))
    if len(out) and len(reference):
        turns = np.round((reference[0] - out[0]) / 360.0)
        out = out + 360.0 * turns
    return out


def band_lanes(bands: dict[str, np.ndarray], gap: float = 0.15) -> tuple[dict, list, dict]:
    """Each band (F,) in its own horizontal lane, scaled to fill it, first band on top.

    A holds tens of degrees and D1 tenths, so on one scale the details are flat lines;
    in lanes each band's shape shows. Returns ({band: (F,) lane curve}, [(centre, band)]
    ticks for the y axis, {band: peak |value|} in the input's unit)."""
    names = list(bands)
    curves, ticks, peaks = {}, [], {}
    for row, name in enumerate(names):
        signal = np.asarray(bands[name], dtype=np.float64)
        peak = float(np.max(np.abs(signal))) if signal.size else 0.0
        centre = float(len(names) - 1 - row)
        scale = (0.5 - gap) / peak if peak > 0 else 0.0
        curves[name] = centre + scale * signal
        ticks.append((centre, name))
        peaks[name] = peak
    return curves, ticks, peaks

"""What the curve plots draw, as numbers (pure numpy; the Qt plots only feed these to
pyqtgraph): Euler angles without their ±180° wrap, and bands stacked in lanes."""

from __future__ import annotations

import numpy as np

from ..core.motion.rotations import unwrap_degrees  # the one home of angle unwrapping

__all__ = ["band_feedback", "band_lanes", "band_shares", "unwrap_degrees", "unwrap_like"]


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


def band_shares(components: dict[str, np.ndarray]) -> np.ndarray:
    """(B,) each band's share of one joint's signal energy (summing to 1; zeros for a joint
    that does not move). ``components``: band → (F, k) as ``Equalizer.components`` gives."""
    energy = np.array([float(np.mean(np.sum(np.square(c), axis=1))) for c in components.values()])
    total = energy.sum()
    return energy / total if total > 0 else np.zeros_like(energy)


def band_feedback(shares: np.ndarray, gains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(before, after) (B,) band energy of a selection, as shares of its original energy.

    ``shares`` (J, B): :func:`band_shares` per selected joint; ``gains`` (J, B): their
    effective gains (mute and solo folded in). Energy scales with the square of a gain."""
    shares = np.asarray(shares, dtype=np.float64).reshape(-1, np.shape(gains)[-1])
    if not len(shares):
        zero = np.zeros(np.shape(gains)[-1])
        return zero, zero
    before = shares.mean(axis=0)
    after = (np.square(np.asarray(gains, dtype=np.float64)) * shares).mean(axis=0)
    return before, after

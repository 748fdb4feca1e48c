"""Orbit camera: the matrices that look at a character.

Glossary
    target   the point the camera orbits around, (3,) in cm
    eye      the camera position, target + distance * back
    yaw      rotation about world +Y (radians); yaw 0 puts the eye on +Z, looking down -Z
    pitch    elevation above the target's horizontal plane (radians); > 0 looks down
    V, P     view and projection matrices, 4x4 float32 in the usual maths convention
             (clip = P @ V @ [x, y, z, 1]); upload to GL with ``gl_bytes(M)`` (column-major)

The world is Y-up and measured in centimetres.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "PITCH_LIMIT",
    "VIEW_PRESETS",
    "OrbitCamera",
    "gl_bytes",
    "look_at",
    "nearest_on_screen",
    "perspective",
]

#: Largest |pitch| (radians): the view never reaches the pole, so it never flips.
PITCH_LIMIT = math.radians(85.0)
#: Share of the view height (and width) a framed bounding box occupies.
FRAME_FILL = 0.65
_MIN_DISTANCE = 1.0
_MAX_DISTANCE = 1.0e6
_DEFAULT_YAW = math.radians(30.0)
_DEFAULT_PITCH = math.radians(12.0)
#: (yaw, pitch) of the named views, yaw relative to the direction the character faces:
#: "front" looks at its face, "side" at its left flank, "top" straight down (almost).
VIEW_PRESETS = {
    "front": (0.0, math.radians(5.0)),
    "side": (math.radians(90.0), math.radians(5.0)),
    "top": (0.0, PITCH_LIMIT),
    "reset": (_DEFAULT_YAW, _DEFAULT_PITCH),
}


def nearest_on_screen(
    pixels: np.ndarray, visible: np.ndarray, xy: tuple[float, float], max_px: float
) -> int | None:
    """Index of the visible point of ``pixels`` (N, 2) nearest to ``xy``, if within
    ``max_px`` pixels; None otherwise (a click on empty space)."""
    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    if not len(pixels):
        return None
    d = np.linalg.norm(pixels - np.asarray(xy, dtype=np.float64), axis=1)
    d[~np.asarray(visible, dtype=bool)] = np.inf
    best = int(np.argmin(d))
    return best if d[best] <= max_px else None


def gl_bytes(matrix: np.ndarray) -> bytes:
    """A 4x4 maths-convention matrix as the column-major bytes a GL ``mat4`` uniform expects."""
    return np.asarray(matrix, dtype=np.float32).tobytes(order="F")


def _cross(a, b) -> tuple[float, float, float]:
    """a × b of two 3-vectors in plain floats: numpy's cross and norm on (3,) arrays cost
    tens of microseconds each, and every paint of the 3D view asks for several."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _unit(v) -> tuple[float, float, float]:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return (v[0] / n, v[1] / n, v[2] / n)


def look_at(eye: np.ndarray, target: np.ndarray, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """View matrix (4x4 float32) of a camera at ``eye`` looking at ``target``."""
    e = [float(c) for c in eye]
    forward = _unit([float(t) - c for t, c in zip(target, e, strict=True)])
    right = _unit(_cross(forward, [float(c) for c in up]))
    true_up = _cross(right, forward)
    rows = (right, true_up, tuple(-f for f in forward))
    m = [[*row, -(row[0] * e[0] + row[1] * e[1] + row[2] * e[2])] for row in rows]
    return np.array([*m, [0.0, 0.0, 0.0, 1.0]], dtype=np.float32)


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective projection (4x4 float32), depth mapped to [-1, 1]."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m.astype(np.float32)


@dataclass
class OrbitCamera:
    """A camera orbiting ``target`` at ``distance`` cm; angles in radians, ``fov_y`` in degrees."""

    target: np.ndarray = field(default_factory=lambda: np.array([0.0, 90.0, 0.0]))
    distance: float = 400.0
    yaw: float = _DEFAULT_YAW
    pitch: float = _DEFAULT_PITCH
    fov_y: float = 40.0

    def __post_init__(self) -> None:
        self.target = np.array(self.target, dtype=np.float64).reshape(3)
        self.pitch = float(np.clip(self.pitch, -PITCH_LIMIT, PITCH_LIMIT))
        self.distance = float(np.clip(self.distance, _MIN_DISTANCE, _MAX_DISTANCE))

    # -- frame of reference ------------------------------------------------------------------
    @property
    def back(self) -> np.ndarray:
        """Unit vector from the target towards the eye, (3,)."""
        cp = math.cos(self.pitch)
        return np.array([cp * math.sin(self.yaw), math.sin(self.pitch), cp * math.cos(self.yaw)])

    @property
    def eye(self) -> np.ndarray:
        """Camera position in cm, (3,)."""
        return self.target + self.distance * self.back

    @property
    def near(self) -> float:
        return max(0.5, 0.01 * self.distance)

    @property
    def far(self) -> float:
        return max(20000.0, 100.0 * self.distance)

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, back) unit vectors of the view, each (3,)."""
        back = self.back
        right = np.array([math.cos(self.yaw), 0.0, -math.sin(self.yaw)])
        return right, np.array(_cross(back, right)), back

    # -- matrices ----------------------------------------------------------------------------
    def view_matrix(self) -> np.ndarray:
        """World → view, 4x4 float32."""
        return look_at(self.eye, self.target)

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """View → clip for a viewport of width/height ``aspect``, 4x4 float32."""
        return perspective(self.fov_y, max(float(aspect), 1e-6), self.near, self.far)

    def project(self, points: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """World points (N, 3) → ((N, 2) pixel positions, x right and y *down* as in Qt, in a
        (w, h) viewport; (N,) True where the point is in front of the camera)."""
        w, h = (max(int(v), 1) for v in size)
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        clip = (
            np.c_[pts, np.ones(len(pts))]
            @ (self.projection_matrix(w / h).astype(np.float64) @ self.view_matrix()).T
        )
        front = clip[:, 3] > 1e-9
        ndc = clip[:, :2] / np.where(front, clip[:, 3], 1.0)[:, None]
        pixels = np.c_[(ndc[:, 0] + 1.0) * 0.5 * w, (1.0 - ndc[:, 1]) * 0.5 * h]
        return pixels, front & np.all(np.isfinite(pts), axis=1)

    def look_from(self, name: str, facing_yaw: float = 0.0) -> None:
        """Turn to a named view of :data:`VIEW_PRESETS`; ``facing_yaw`` is the yaw of the
        direction the character faces (0: towards +Z), so "front" sees its face."""
        yaw, pitch = VIEW_PRESETS[name]
        if name != "reset":
            yaw += facing_yaw
        self.yaw = float((yaw + math.pi) % (2.0 * math.pi) - math.pi)
        self.pitch = float(np.clip(pitch, -PITCH_LIMIT, PITCH_LIMIT))

    # -- interaction -------------------------------------------------------------------------
    def orbit(self, d_yaw: float, d_pitch: float) -> None:
        """Turn around the target; pitch stays within ±PITCH_LIMIT so the view never flips."""
        self.yaw = float((self.yaw + d_yaw + math.pi) % (2.0 * math.pi) - math.pi)
        self.pitch = float(np.clip(self.pitch + d_pitch, -PITCH_LIMIT, PITCH_LIMIT))

    def pan(self, dx: float, dy: float) -> None:
        """Move eye and target along the screen by ``dx``, ``dy`` view heights (at the target).

        A drag of (Δx, Δy) pixels in a viewport h pixels high that should drag the scene with the
        cursor is ``pan(-Δx / h, Δy / h)`` (Qt's y grows downward).
        """
        right, up, _ = self.basis()
        scale = 2.0 * self.distance * math.tan(math.radians(self.fov_y) / 2.0)
        self.target = self.target + scale * (dx * right + dy * up)

    def zoom(self, factor: float) -> None:
        """Magnify by ``factor``: > 1 moves closer (distance / factor), < 1 moves away."""
        if factor <= 0 or not math.isfinite(factor):
            raise ValueError(f"zoom factor must be a positive number, got {factor!r}")
        self.distance = float(np.clip(self.distance / factor, _MIN_DISTANCE, _MAX_DISTANCE))

    def frame(self, points: np.ndarray, aspect: float = 16.0 / 9.0, least: float = 0.0) -> None:
        """Aim at the bounding box of ``points`` (N, 3) so it fills ~65 % of the view.

        Keeps yaw and pitch; sets target and distance so every corner of the box lies within
        FRAME_FILL of the view height and width for a viewport of width/height ``aspect``.
        A box whose diagonal is under ``least`` is grown about its centre to a cube with
        that diagonal.
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts) == 0:
            return
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        if np.linalg.norm(hi - lo) < least:  # a cube of that diagonal about the centre
            half = float(least) / (2.0 * math.sqrt(3.0))
            centre = (lo + hi) / 2.0
            lo, hi = np.minimum(lo, centre - half), np.maximum(hi, centre + half)
        self.target = (lo + hi) / 2.0
        corners = np.array(list(itertools.product(*zip(lo, hi, strict=True)))) - self.target
        right, up, back = self.basis()
        tan_y = FRAME_FILL * math.tan(math.radians(self.fov_y) / 2.0)
        tan_x = tan_y * max(float(aspect), 1e-6)
        toward = corners @ back  # how much nearer to the eye than the target each corner is
        need_y = np.abs(corners @ up) / tan_y + toward
        need_x = np.abs(corners @ right) / tan_x + toward
        extent = float(np.linalg.norm(hi - lo))
        need = max(float(need_y.max()), float(need_x.max()), 0.5 * extent + self.near, 10.0)
        self.distance = float(np.clip(need, _MIN_DISTANCE, _MAX_DISTANCE))

"""Headless pictures: the scene rendered with a standalone EGL context into an image array.

The context, the scene and the last framebuffers are cached per process, so repeated calls
(``eqapp render``, tests, thumbnails) compile the shaders once.
"""

from __future__ import annotations

from collections.abc import Sequence

import moderngl
import numpy as np

from eqapp.render.camera import OrbitCamera
from eqapp.render.libraries import context_libraries
from eqapp.render.scene import Skeleton, SkeletonScene

__all__ = ["get_context", "get_scene", "render_image"]

_CTX: moderngl.Context | None = None
_SCENE: SkeletonScene | None = None
_TARGETS: dict[tuple[tuple[int, int], int], tuple[moderngl.Framebuffer, ...]] = {}


def get_context() -> moderngl.Context:
    """The process's standalone EGL context (created on first use)."""
    global _CTX
    if _CTX is None:
        try:
            _CTX = moderngl.create_standalone_context(backend="egl", **context_libraries("egl"))
        except Exception as exc:  # the message from glcontext rarely says what to install
            raise RuntimeError(
                "cannot create a headless OpenGL context through EGL; install Mesa's EGL "
                "(libegl1, libgl1-mesa-dri) or set LIBGL_ALWAYS_SOFTWARE=1"
            ) from exc
    return _CTX


def get_scene() -> SkeletonScene:
    """The scene built once on the headless context."""
    global _SCENE
    if _SCENE is None:
        _SCENE = SkeletonScene(get_context())
    return _SCENE


def _release(fbo: moderngl.Framebuffer) -> None:
    attachments = [*fbo.color_attachments, fbo.depth_attachment]
    fbo.release()
    for attachment in attachments:
        attachment.release()


def _targets(size: tuple[int, int], samples: int) -> tuple[moderngl.Framebuffer, ...]:
    """(draw, resolve) framebuffers of ``size``; draw is multisampled when samples > 1.

    Only the last pair is kept. The new pair is bound before the old one is released: GL
    reports an error when moderngl later re-binds a deleted framebuffer.
    """
    key = (size, samples)
    if key not in _TARGETS:
        ctx = get_context()

        def make(n: int) -> moderngl.Framebuffer:
            return ctx.framebuffer(
                color_attachments=[ctx.renderbuffer(size, 4, samples=n)],
                depth_attachment=ctx.depth_renderbuffer(size, samples=n),
            )

        fbos = (make(samples), make(0)) if samples > 1 else (make(0),)
        fbos[0].use()
        for old in _TARGETS.values():
            for fbo in old:
                _release(fbo)
        _TARGETS.clear()
        _TARGETS[key] = fbos
    return _TARGETS[key]


def render_image(
    skeletons: Sequence[Skeleton],
    size: tuple[int, int] = (640, 480),
    camera: OrbitCamera | None = None,
    contacts=None,
    ground_height: float = 0.0,
    samples: int = 4,
) -> np.ndarray:
    """Render the scene to an (H, W, 3) uint8 image, top row first.

    ``skeletons`` as for :meth:`SkeletonScene.render`. Without a camera, a default orbit
    camera frames every skeleton's points. ``samples`` is clamped to what the GL supports.
    """
    w, h = (int(v) for v in size)
    if w < 1 or h < 1:
        raise ValueError(f"size must be positive (w, h), got {size!r}")
    if camera is None:
        camera = OrbitCamera()
        points = [np.asarray(p, dtype=np.float64).reshape(-1, 3) for p, _, _ in skeletons]
        if points:
            camera.frame(np.concatenate(points), aspect=w / h)
    ctx = get_context()
    samples = max(0, min(int(samples), ctx.max_samples))
    fbos = _targets((w, h), samples)
    get_scene().render(fbos[0], (w, h), camera, skeletons, contacts, ground_height)
    if len(fbos) > 1:
        ctx.copy_framebuffer(fbos[1], fbos[0])
    data = fbos[-1].read(components=3, alignment=1)
    return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3)[::-1].copy()

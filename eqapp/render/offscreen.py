"""Headless pictures: the scene rendered with a standalone EGL context into an image array.

The context, the scene and the last framebuffers are cached per process, so repeated calls
(``eqapp render``, tests, thumbnails) compile the shaders once.

The context is current only inside ``with headless() as ctx:``, which sets aside and then
restores any other context current on the thread (see :mod:`eqapp.render.current`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import moderngl
import numpy as np

from eqapp.render.camera import OrbitCamera
from eqapp.render.current import release_current, restore_current
from eqapp.render.libraries import context_libraries
from eqapp.render.scene import Skeleton, SkeletonScene

__all__ = ["get_context", "get_scene", "headless", "render_image"]

_CTX: moderngl.Context | None = None
_DEPTH = 0  # nesting of headless(): only the outermost one makes the context current
_SCENE: SkeletonScene | None = None
_TARGETS: dict[tuple[tuple[int, int], int], tuple[moderngl.Framebuffer, ...]] = {}


def get_context() -> moderngl.Context:
    """The process's standalone EGL context (created on first use). Draw with it only inside
    :func:`headless`, which makes it current."""
    global _CTX
    if _CTX is None:
        # Created current: made with no other context current, then released, so that it
        # is current only inside headless().
        other = release_current()
        try:
            ctx = moderngl.create_standalone_context(backend="egl", **context_libraries("egl"))
        except Exception as exc:  # the message from glcontext rarely says what to install
            restore_current(other)
            raise RuntimeError(
                "cannot create a headless OpenGL context through EGL; install Mesa's EGL "
                "(libegl1, libgl1-mesa-dri) or set LIBGL_ALWAYS_SOFTWARE=1"
            ) from exc
        ctx.__exit__(None, None, None)
        restore_current(other)
        _CTX = ctx
    return _CTX


@contextmanager
def headless() -> Iterator[moderngl.Context]:
    """The headless context, current for the block and released after it. Blocks nest (only
    the outermost enters and leaves: glcontext's own enter/exit do not nest). One thread."""
    global _DEPTH
    ctx = get_context()
    other = None
    if _DEPTH == 0:
        other = release_current()
        ctx.__enter__()
    _DEPTH += 1
    try:
        yield ctx
    finally:
        _DEPTH -= 1
        if _DEPTH == 0:
            ctx.__exit__(None, None, None)
            restore_current(other)


def get_scene() -> SkeletonScene:
    """The scene built once on the headless context."""
    global _SCENE
    if _SCENE is None:
        with headless() as ctx:
            _SCENE = SkeletonScene(ctx)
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
            least = max(style.least_view for _, _, style in skeletons)
            camera.frame(np.concatenate(points), aspect=w / h, least=least)
    with headless() as ctx:
        samples = max(0, min(int(samples), ctx.max_samples))
        fbos = _targets((w, h), samples)
        get_scene().render(fbos[0], (w, h), camera, skeletons, contacts, ground_height)
        if len(fbos) > 1:
            ctx.copy_framebuffer(fbos[1], fbos[0])
        data = fbos[-1].read(components=3, alignment=1)
    return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3)[::-1].copy()

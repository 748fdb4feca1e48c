"""The 3D view: a QOpenGLWidget that hands its framebuffer to eqapp.render's SkeletonScene.

Left drag orbits, right or middle drag pans, the wheel zooms; F frames the character.
"""

from __future__ import annotations

import os

import numpy as np
from PySide6.QtCore import QPointF, Qt, Signal
from PySide6.QtGui import QSurfaceFormat
from PySide6.QtOpenGLWidgets import QOpenGLWidget

from ..core.session import Session
from ..render import OrbitCamera, SkeletonScene
from ..render.composition import ghost_offset, stage
from ..render.libraries import context_libraries

SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "swr", "software")


def gl_format(samples: int = 0) -> QSurfaceFormat:
    """The GL format of the viewport and of the application (``setDefaultFormat``).

    No multisampling here: a multisampled default format makes the top-level window that
    composites the viewport multisampled too. The viewport antialiases its own drawing
    (see :func:`msaa_samples`)."""
    fmt = QSurfaceFormat()
    fmt.setVersion(3, 3)
    fmt.setProfile(QSurfaceFormat.OpenGLContextProfile.CoreProfile)
    fmt.setDepthBufferSize(24)
    fmt.setSamples(samples)
    fmt.setSwapInterval(0)  # playback paces itself; vsync would only add latency
    return fmt


def msaa_samples(renderer: str) -> int:
    """Samples for the viewport's own drawing: 4, or none on a software rasteriser, where
    4× multisampling halves the frame rate. ``EQAPP_MSAA=N`` overrides."""
    forced = os.environ.get("EQAPP_MSAA", "").strip()
    if forced.isdigit():
        return int(forced)
    return 0 if any(name in renderer.lower() for name in SOFTWARE_RENDERERS) else 4


class QtViewport(QOpenGLWidget):
    frames_drawn = Signal(int)
    gl_failed = Signal(str)

    def __init__(self, session: Session, parent=None):
        super().__init__(parent)
        self.setFormat(gl_format())
        self.setMinimumSize(320, 240)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setToolTip("Left drag: orbit · right/middle drag: pan · wheel: zoom · F: frame")
        self.session = session
        self.camera = OrbitCamera()
        self.ctx = None
        self.scene: SkeletonScene | None = None
        self.side_by_side = True
        self.show_ghost = True
        self.follow_root = True
        self.draw_count = 0
        self.samples = 0
        self._msaa = None  # (size, multisampled framebuffer) when antialiasing
        self._drag: tuple[Qt.MouseButton, QPointF] | None = None
        self._follow_offset = np.zeros(3)
        session.clip_changed.connect(self._on_clip)
        session.frame_changed.connect(self._on_frame)
        session.output_changed.connect(lambda: self.update())

    # -- what to draw -------------------------------------------------------------------------

    def ghost_offset(self) -> np.ndarray:
        if not self.side_by_side:
            return np.zeros(3)
        return ghost_offset(self.session.original_points)

    def skeletons(self) -> list:
        session = self.session
        if session.figure is None or session.original_points is None:
            return []
        edited = None if session.result is None else session.result.points
        return stage(
            session.frame,
            session.figure.parents,
            session.original_points,
            edited,
            self.show_ghost,
            self.side_by_side,
        )

    def contact_points(self) -> np.ndarray | None:
        result = self.session.result
        if result is None or not len(result.anchors):
            return None
        return result.anchors

    def frame_character(self) -> None:
        """Fit the current pose, with the ghost where it stands, into the view."""
        skeletons = self.skeletons()
        if not skeletons:
            return
        points = np.vstack([p for p, _parents, _style in skeletons])
        floor = points.copy()
        floor[:, 1] = 0.0  # keep the feet's ground in view too
        self.camera.frame(np.vstack([points, floor]), aspect=self.width() / max(1, self.height()))
        self._follow_offset = self.camera.target - self._root_now()
        self.update()

    def _root_now(self) -> np.ndarray:
        result = self.session.result
        points = result.points if result is not None else self.session.original_points
        frame = min(self.session.frame, len(points) - 1)
        return points[frame, 0]

    def set_follow_root(self, on: bool) -> None:
        self.follow_root = on
        if on and self.session.original_points is not None:
            self._follow_offset = self.camera.target - self._root_now()
        self.update()

    def _on_clip(self) -> None:
        self.frame_character()

    def _on_frame(self, _frame: int) -> None:
        if self.follow_root and self.session.original_points is not None:
            target = self._root_now() + self._follow_offset
            target[1] = self.camera.target[1]  # follow over the ground, not up and down
            self.camera.target = target
        self.update()

    # -- GL -------------------------------------------------------------------------------------

    def initializeGL(self) -> None:
        import moderngl

        try:
            self.ctx = moderngl.create_context(**context_libraries("x11"))
            self.scene = SkeletonScene(self.ctx)
            renderer = str(self.ctx.info.get("GL_RENDERER", ""))
            self.samples = min(msaa_samples(renderer), self.ctx.max_samples)
        except Exception as exc:  # no usable OpenGL: say so instead of crashing the window
            self.ctx = self.scene = None
            self.gl_failed.emit(f"OpenGL is not available: {exc}")

    def paintGL(self) -> None:
        if self.scene is None:
            return
        ratio = self.devicePixelRatioF()
        size = (int(self.width() * ratio), int(self.height() * ratio))
        fbo = self.ctx.detect_framebuffer(self.defaultFramebufferObject())
        target = self._msaa_target(size) if self.samples > 1 else fbo
        self.scene.render(
            target, size, self.camera, self.skeletons(), contacts=self.contact_points()
        )
        if target is not fbo:
            self.ctx.copy_framebuffer(fbo, target)  # resolves the samples
        self.draw_count += 1
        self.frames_drawn.emit(self.draw_count)

    def _msaa_target(self, size: tuple[int, int]):
        if self._msaa is None or self._msaa[0] != size:
            if self._msaa is not None:
                for obj in self._msaa[1:]:
                    obj.release()
            ctx, n = self.ctx, self.samples
            color = ctx.renderbuffer(size, 4, samples=n)
            depth = ctx.depth_renderbuffer(size, samples=n)
            target = ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
            self._msaa = (size, target, color, depth)
        return self._msaa[1]

    # -- mouse ----------------------------------------------------------------------------------

    def mousePressEvent(self, event) -> None:
        self._drag = (event.button(), event.position())
        self.setFocus()

    def mouseMoveEvent(self, event) -> None:
        if self._drag is None:
            return
        button, last = self._drag
        delta = event.position() - last
        self._drag = (button, event.position())
        h = max(1, self.height())
        if button == Qt.MouseButton.LeftButton:
            self.camera.orbit(-delta.x() * 0.01, delta.y() * 0.01)
        else:
            self.camera.pan(-delta.x() / h, delta.y() / h)
            if self.follow_root:
                self._follow_offset = self.camera.target - self._root_now()
        self.update()

    def mouseReleaseEvent(self, _event) -> None:
        self._drag = None

    def wheelEvent(self, event) -> None:
        steps = event.angleDelta().y() / 120.0
        self.camera.zoom(1.15**steps)
        self.update()

    def keyPressEvent(self, event) -> None:
        if event.key() == Qt.Key.Key_F:
            self.frame_character()
        else:
            super().keyPressEvent(event)

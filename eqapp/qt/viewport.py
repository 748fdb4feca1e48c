"""The 3D view: a native GL window (QOpenGLWindow) that eqapp.render's SkeletonScene draws
into, embedded in the widget layout through ``QWidget.createWindowContainer``.

Not a QOpenGLWidget: a window holding one composites the *whole* top-level window through
OpenGL on every update of any widget, which on a software rasteriser costs tens of
milliseconds per update. A native child window keeps the rest of the window on the raster
backing store; only the 3D view swaps GL buffers.

Left drag orbits, right or middle drag pans, the wheel zooms; F frames the character.
A left click (no drag) on a joint selects it, Ctrl+click adds or removes it; a click on
empty ground clears the selection, as in Maya and Blender.
Input arrives on the GL window and is forwarded to :class:`QtViewport`.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

import numpy as np
from PySide6.QtCore import QEvent, QPointF, QSize, Qt, Signal
from PySide6.QtGui import QImage, QSurfaceFormat
from PySide6.QtOpenGL import QOpenGLWindow
from PySide6.QtWidgets import QVBoxLayout, QWidget

from ..core.document.session import Session
from ..render import OrbitCamera, SkeletonScene
from ..render.camera import nearest_on_screen
from ..render.composition import (
    feet_now,
    foot_points,
    footprints,
    planted_now,
    screen_ghost_offset,
    stage,
)
from ..render.libraries import context_libraries

SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "swr", "software")
GIL_SWITCH_INTERVAL_S = 0.001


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


def prepare_application() -> None:
    """What must be set before the QApplication exists (the app, the benchmark and the tests
    call it alike).

    ``QT_QPA_UPDATE_IDLE_TIME=0``: Qt delays every ``QWindow.requestUpdate`` by 5 ms to
    coalesce them. The viewport asks for one paint per playback tick, so that delay put
    5 ms of idling into every frame: 48 → 62 draws/s on llvmpipe. Updates asked for in one
    pass of the event loop still become one paint.

    The GIL switch interval, 5 ms by default, is how long the session's worker waits for the
    GIL each time it takes it back from a UI thread busy in Python (plots, paint). A slider
    step's numpy work drops and retakes the GIL many times, so 2.8 ms of compute took 16-34 ms
    in the window. At 1 ms, under the same load, the drag's p95 to the result went 37-57 →
    23-25 ms and its longest stall 54-90 → 28-40 ms (bench_gui, alternating runs)."""
    os.environ.setdefault("QT_QPA_UPDATE_IDLE_TIME", "0")
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    QSurfaceFormat.setDefaultFormat(gl_format())


def msaa_samples(renderer: str) -> int:
    """Samples for the viewport's own drawing: 4, or none on a software rasteriser, where
    4× multisampling halves the frame rate. ``EQAPP_MSAA=N`` overrides."""
    forced = os.environ.get("EQAPP_MSAA", "").strip()
    if forced.isdigit():
        return int(forced)
    return 0 if any(name in renderer.lower() for name in SOFTWARE_RENDERERS) else 4


class _GLWindow(QOpenGLWindow):
    """The native GL surface; draws and input are the owning :class:`QtViewport`'s."""

    def __init__(self, owner: QtViewport):
        super().__init__(QOpenGLWindow.UpdateBehavior.NoPartialUpdate)
        self.setFormat(gl_format())
        self._owner = owner

    def initializeGL(self) -> None:
        self._owner._initialize_gl()

    def paintGL(self) -> None:
        self._owner._paint_gl()

    def mousePressEvent(self, event) -> None:
        self._owner.mousePressEvent(event)

    def mouseMoveEvent(self, event) -> None:
        self._owner.mouseMoveEvent(event)

    def mouseReleaseEvent(self, event) -> None:
        self._owner.mouseReleaseEvent(event)

    def wheelEvent(self, event) -> None:
        self._owner.wheelEvent(event)

    def keyPressEvent(self, event) -> None:
        self._owner.keyPressEvent(event)

    def event(self, event) -> bool:
        # A file dragged over the 3D view lands on this native window, not on the main
        # window that opens dropped files: hand the drag to it.
        if event.type() in _DRAG_EVENTS:
            top = self._owner.window()
            if event.type() == QEvent.Type.Drop:
                top.dropEvent(event)
            else:
                top.dragEnterEvent(event)
            return True
        return super().event(event)


_DRAG_EVENTS = (QEvent.Type.DragEnter, QEvent.Type.DragMove, QEvent.Type.Drop)


class QtViewport(QWidget):
    frames_drawn = Signal(int)
    gl_failed = Signal(str)
    #: Pixels a click may be off a joint's drawn centre and still pick it.
    PICK_RADIUS = 14.0
    #: Pixels the mouse may move between press and release for the press to be a click.
    CLICK_SLOP = 4.0

    def __init__(self, session: Session, parent=None):
        super().__init__(parent)
        self.setMinimumSize(320, 240)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        tip = (
            "Click a joint: select it (Ctrl adds) · left drag: orbit · right/middle drag: pan"
            " · wheel: zoom · F: frame · 1/3/7: front/side/top · 0: reset"
        )
        self.setToolTip(tip)
        self.window_gl = _GLWindow(self)
        self.container = QWidget.createWindowContainer(self.window_gl, self)
        self.container.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        self.container.setToolTip(tip)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.container)
        self.session = session
        self.camera = OrbitCamera()
        self.ctx = None
        self.scene: SkeletonScene | None = None
        self.side_by_side = True
        self.show_ghost = True
        self.bypass = False  # A/B: the unedited clip drawn in the edit's place
        self.extra_skeletons = lambda _frame: []  # more ghosts: the clips operations read
        self.animating = False  # the timeline plays: every frame a new picture
        self.follow_root = True
        # Joints a click selects with the one under the mouse: the window links in the
        # mirrors when the joint tree's "Link left/right" is on, as a click in the tree does.
        self.linked: Callable[[list[str]], list[str]] = lambda names: names
        self.draw_count = 0
        self.samples = 0
        self._msaa = None  # (size, multisampled framebuffer) when antialiasing
        self._drag: tuple[Qt.MouseButton, QPointF] | None = None
        self._press: QPointF | None = None
        self._follow_offset = np.zeros(3)
        self._foot_points = np.zeros(0, dtype=np.intp)  # figure points a footprint is left by
        session.clip_changed.connect(self._on_clip)
        session.frame_changed.connect(self._on_frame)
        session.output_changed.connect(lambda: self.update())
        session.selection_changed.connect(self._on_selection)

    def sizeHint(self) -> QSize:
        return QSize()  # no preference, as a QOpenGLWidget: the splitter's stretch decides

    # -- what to draw -------------------------------------------------------------------------

    def ghost_offset(self) -> np.ndarray:
        """Beside the edit on screen: along the view's right, whichever way the clip turns."""
        if not self.side_by_side or self.session.original_points is None:
            return np.zeros(3)
        right, _up, _back = self.camera.basis()
        return screen_ghost_offset(self.session.original_points, right)

    def selected_points(self) -> np.ndarray:
        """Figure indices (K,) of the selected joints (the root travel item: the root)."""
        clip = self.session.clip
        if clip is None:
            return np.zeros(0, dtype=np.intp)
        index = {name: k for k, name in enumerate(clip.skeleton.names)}
        picked = [index[n] for n in self.session.selection if n in index]
        if self.session.selected.root_travel:
            picked.append(self._body())
        return np.array(sorted(set(picked)), dtype=np.intp)

    def skeletons(self) -> list:
        session = self.session
        if session.figure is None or session.original_points is None:
            return []
        edited = None if session.result is None or self.bypass else session.result.points
        drawn = stage(
            session.frame,
            session.figure.parents,
            session.original_points,
            edited,
            self.show_ghost,
            self.side_by_side,
            offset=self.ghost_offset(),
            selected=self.selected_points(),
            body=session.figure.body,
        )
        return drawn + (self.extra_skeletons(session.frame) if self.show_ghost else [])

    def contact_points(self):
        """Footprints near the character, the one under a foot now marked (see
        :func:`eqapp.render.composition.footprints`)."""
        result = self.session.result
        if result is None or not len(result.anchors):
            return None
        frame = min(self.session.frame, len(result.points) - 1)
        feet = feet_now(result.points[frame], self._foot_points)
        stature = float(np.ptp(self.session.original_points[0, :, 1]))
        now = planted_now(result.anchor_frames, self.session.frame)
        points, colours = footprints(result.anchors, feet, stature, now)
        return (points, colours) if len(points) else None

    # -- picking and views ------------------------------------------------------------------

    def joint_at(self, x: float, y: float) -> str | None:
        """The joint drawn nearest to widget position (x, y), on the edit or on the ghost."""
        clip = self.session.clip
        skeletons = self.skeletons()
        if clip is None or not skeletons:
            return None
        n = clip.skeleton.n_joints
        figures = [p[:n] for p, par, _style in skeletons if len(par) and par.max() >= 0]
        points = np.vstack(figures)
        size = (max(1, self.width()), max(1, self.height()))
        pixels, visible = self.camera.project(points, size)
        best = nearest_on_screen(pixels, visible, (x, y), self.PICK_RADIUS)
        return None if best is None else clip.skeleton.names[best % n]

    def click(self, x: float, y: float, add: bool = False) -> None:
        """Select the joint under (x, y) (and what :attr:`linked` adds to it); ``add``
        toggles them in the selection."""
        name = self.joint_at(x, y)
        picked = [] if name is None else self.linked([name])
        selection = list(self.session.selection)
        if not add:
            selection = picked
        elif name in selection:
            selection = [n for n in selection if n not in picked]
        else:
            selection += [n for n in picked if n not in selection]
        keep_root = add and self.session.selected.root_travel
        self.session.set_selection(selection, root_travel=keep_root)

    def facing_yaw(self) -> float:
        """Yaw of the way the character travels (its front), 0 when it stays in place."""
        points = self.session.original_points
        if points is None or len(points) < 2:
            return 0.0
        body = self._body()
        travel = points[-1, body] - points[0, body]
        if np.hypot(travel[0], travel[2]) < 20.0:
            return 0.0
        return float(np.arctan2(travel[0], travel[2]))

    def look_from(self, name: str) -> None:
        """Front, side or top view of the character (or "reset"), framed."""
        self.camera.look_from(name, self.facing_yaw())
        self.frame_character()

    def _on_selection(self) -> None:
        self.update()

    def frame_character(self) -> None:
        """Fit the current pose, with the ghost where it stands, into the view."""
        skeletons = self.skeletons()
        if not skeletons:
            return
        points = np.vstack([p for p, _parents, _style in skeletons])
        floor = points.copy()
        floor[:, 1] = 0.0  # keep the feet's ground in view too
        least = max(style.least_view for _p, _parents, style in skeletons)
        aspect = self.width() / max(1, self.height())
        self.camera.frame(np.vstack([points, floor]), aspect=aspect, least=least)
        self._follow_offset = self.camera.target - self._root_now()
        self.update()

    def _root_now(self) -> np.ndarray:
        result = self.session.result
        points = result.points if result is not None else self.session.original_points
        frame = min(self.session.frame, len(points) - 1)
        return points[frame, self._body()]

    def _body(self) -> int:
        figure = self.session.figure
        return 0 if figure is None else figure.body

    def set_follow_root(self, on: bool) -> None:
        self.follow_root = on
        if on and self.session.original_points is not None:
            self._follow_offset = self.camera.target - self._root_now()
        self.update()

    def _on_clip(self) -> None:
        clip = self.session.clip
        self._foot_points = np.zeros(0, dtype=np.intp) if clip is None else foot_points(clip)
        self.frame_character()

    def _on_frame(self, _frame: int) -> None:
        if self.follow_root and self.session.original_points is not None:
            target = self._root_now() + self._follow_offset
            target[1] = self.camera.target[1]  # follow over the ground, not up and down
            self.camera.target = target
        self.update()

    # -- GL -------------------------------------------------------------------------------------

    def update(self) -> None:
        self.window_gl.update()

    def grabFramebuffer(self) -> QImage:
        """The 3D view as a QImage, drawn afresh into an offscreen framebuffer (a native
        window's back buffer is undefined after a swap, and ``grab()`` does not see it)."""
        if self.scene is None or not self.window_gl.isValid():
            return QImage()
        self.window_gl.makeCurrent()
        try:
            ratio = self.window_gl.devicePixelRatio()
            w = max(1, int(self.window_gl.width() * ratio))
            h = max(1, int(self.window_gl.height() * ratio))
            ctx = self.ctx
            color = ctx.renderbuffer((w, h), 4)
            depth = ctx.depth_renderbuffer((w, h))
            fbo = ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
            try:
                self.scene.render(
                    fbo, (w, h), self.camera, self.skeletons(), contacts=self.contact_points()
                )
                data = fbo.read(components=4, alignment=1)
            finally:
                # Unbind before releasing: GL rejects re-binding a deleted framebuffer later.
                ctx.detect_framebuffer(self.window_gl.defaultFramebufferObject()).use()
                for obj in (fbo, color, depth):
                    obj.release()
            image = QImage(data, w, h, 4 * w, QImage.Format.Format_RGBA8888)
            return image.flipped(Qt.Orientation.Vertical).convertToFormat(
                QImage.Format.Format_RGB32
            )
        finally:
            self.window_gl.doneCurrent()

    def _initialize_gl(self) -> None:
        import moderngl

        try:
            self.ctx = moderngl.create_context(**context_libraries("x11"))
            self.scene = SkeletonScene(self.ctx)
            renderer = str(self.ctx.info.get("GL_RENDERER", ""))
            self.samples = min(msaa_samples(renderer), self.ctx.max_samples)
        except Exception as exc:  # no usable OpenGL: say so instead of crashing the window
            self.ctx = self.scene = None
            self.gl_failed.emit(f"OpenGL is not available: {exc}")

    def _paint_gl(self) -> None:
        if self.scene is None:
            return
        win = self.window_gl
        ratio = win.devicePixelRatio()
        size = (int(win.width() * ratio), int(win.height() * ratio))
        fbo = self.ctx.detect_framebuffer(win.defaultFramebufferObject())
        target = self._msaa_target(size) if self.samples > 1 else fbo
        self.scene.render(
            target,
            size,
            self.camera,
            self.skeletons(),
            contacts=self.contact_points(),
            still=not self.animating,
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
        self._press = event.position() if event.button() == Qt.MouseButton.LeftButton else None
        self.setFocus()

    def mouseMoveEvent(self, event) -> None:
        if self._drag is None:
            return
        button, last = self._drag
        delta = event.position() - last
        self._drag = (button, event.position())
        h = max(1, self.height())
        if button == Qt.MouseButton.LeftButton:
            if self._press is not None:
                moved = event.position() - self._press
                if abs(moved.x()) + abs(moved.y()) <= self.CLICK_SLOP:
                    return  # still a click, not yet an orbit
                self._press = None
            self.camera.orbit(-delta.x() * 0.01, delta.y() * 0.01)
        else:
            self.camera.pan(-delta.x() / h, delta.y() / h)
            if self.follow_root:
                self._follow_offset = self.camera.target - self._root_now()
        self.update()

    def mouseReleaseEvent(self, event) -> None:
        self._drag = None
        press, self._press = self._press, None
        if press is None or event.button() != Qt.MouseButton.LeftButton:
            return
        moved = event.position() - press
        if abs(moved.x()) + abs(moved.y()) <= self.CLICK_SLOP:
            add = bool(event.modifiers() & Qt.KeyboardModifier.ControlModifier)
            self.click(event.position().x(), event.position().y(), add)

    def wheelEvent(self, event) -> None:
        steps = event.angleDelta().y() / 120.0
        self.camera.zoom(1.15**steps)
        self.update()

    def keyPressEvent(self, event) -> None:
        if event.key() == Qt.Key.Key_F:
            self.frame_character()
        else:
            super().keyPressEvent(event)

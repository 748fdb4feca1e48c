"""The operation stack as a list of layers: a checkbox enables, drag or the arrows reorder,
+ adds equalize / texture / blend, − deletes; selecting one shows its panel below. Every
change is one undo step. A/B: hold backslash (or check A/B) to see the unedited clip in the
edit's place; Solo shows only the selected operation's step."""

from __future__ import annotations

from PySide6.QtCore import QEvent, QObject, Qt
from PySide6.QtGui import QAction, QKeySequence, QShortcut, QUndoStack
from PySide6.QtWidgets import (
    QAbstractItemView,
    QApplication,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QMenu,
    QScrollArea,
    QSizePolicy,
    QStackedWidget,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from ..core.document import stack
from ..core.document.operations import BASE, Blend, Texture
from ..core.document.session import Session
from ..core.document.state import Equalize
from ..render.scene import SkeletonStyle
from .bindings import signals_blocked
from .settle import AfterResult
from .undo import LiveDrag, push_state


class OperationEdits(LiveDrag):
    """Edits of the active operation: live while dragging, one undo step per drag."""

    @property
    def index(self) -> int:
        return self.session.state.active

    @property
    def op(self):
        ops = self.session.state.operations
        return ops[self.index] if 0 <= self.index < len(ops) else None

    def drag(self, op) -> None:
        self.session.set_state(stack.with_replaced(self.session.state, self.index, op))

    def set(self, op, label: str) -> None:
        if self.dragging:  # the drag records the step
            return
        self.push(stack.with_replaced(self.session.state, self.index, op), label)

    def push(self, after, label: str) -> None:
        push_state(self.undo, self.session, after, label)


class QtOperationsPanel(QWidget):
    def __init__(self, session: Session, undo: QUndoStack, parent: QWidget | None = None):
        super().__init__(parent)
        self.session = session
        self.edits = OperationEdits(session, undo)
        self.list = QListWidget()
        self.list.setDragDropMode(QAbstractItemView.DragDropMode.InternalMove)
        self.list.setToolTip("Operations run top to bottom; drag to reorder, check to enable")
        self.list.currentRowChanged.connect(self._on_row)
        self.list.itemChanged.connect(self._on_check)
        self.list.model().rowsMoved.connect(self._on_moved)
        self.add_button = _tool("+", "Add an operation after the selected one")
        menu = QMenu(self.add_button)
        menu.addAction("Equalize", lambda: self.add(Equalize()))
        menu.addAction("Texture", lambda: self.add(Texture(BASE)))
        menu.addAction("Blend", lambda: self.add(Blend.of([BASE], {})))
        self.add_button.setMenu(menu)
        self.add_button.setPopupMode(QToolButton.ToolButtonPopupMode.InstantPopup)
        self.delete_button = _tool("−", "Delete the selected operation")
        self.delete_button.clicked.connect(self.delete)
        self.up_button = _tool("↑", "Move the selected operation up (earlier)")
        self.up_button.clicked.connect(lambda: self.move(-1))
        self.down_button = _tool("↓", "Move the selected operation down (later)")
        self.down_button.clicked.connect(lambda: self.move(1))
        self.solo_button = _tool("Solo", "Show only the selected operation's step")
        self.solo_button.setCheckable(True)
        self.solo_button.toggled.connect(self._on_solo)
        self.ab_button = _tool("A/B", "Show the unedited clip in the edit's place (hold \\)")
        self.ab_button.setCheckable(True)
        buttons = QHBoxLayout()
        for b in (self.add_button, self.delete_button, self.up_button, self.down_button):
            buttons.addWidget(b)
        buttons.addStretch(1)
        buttons.addWidget(self.solo_button)
        buttons.addWidget(self.ab_button)
        self.pages = QStackedWidget()
        note = QLabel("Equalize: drag the bands in the Equalizer panel.")
        note.setWordWrap(True)
        note.setAlignment(Qt.AlignmentFlag.AlignTop | Qt.AlignmentFlag.AlignLeft)
        self.pages.addWidget(note)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(self.list)
        layout.addLayout(buttons)
        # Scrolled, so the panels never widen or heighten the window (it fits 1024x700).
        self.scroll = QScrollArea()
        self.scroll.setWidgetResizable(True)
        self.scroll.setFrameShape(QScrollArea.Shape.NoFrame)
        self.scroll.setWidget(self.pages)
        layout.addWidget(self.scroll, 1)
        self.panels: dict[type, QWidget] = {Equalize: note}
        session.operations_changed.connect(AfterResult(session, self.refresh, self))
        session.clip_changed.connect(self.refresh)
        self.refresh()

    def add_panel(self, kind: type, panel: QWidget) -> None:
        self.pages.addWidget(panel)
        self.panels[kind] = panel
        self.refresh()

    # -- showing ------------------------------------------------------------------------------

    def refresh(self) -> None:
        state = self.session.state
        # The list's signals only: blocking its model's would keep the view from seeing rows.
        with signals_blocked(self.list):
            if self.list.count() != len(state.operations):
                self.list.clear()
                for _ in state.operations:
                    item = QListWidgetItem()
                    flags = item.flags() | Qt.ItemFlag.ItemIsUserCheckable
                    item.setFlags(flags | Qt.ItemFlag.ItemIsDragEnabled)
                    self.list.addItem(item)
            # rows updated in place: every gain step of a drag comes through here
            for row, op in enumerate(state.operations):
                item = self.list.item(row)
                text = stack.describe(op)
                if item.text() != text:
                    item.setText(text)
                check = Qt.CheckState.Checked if op.enabled else Qt.CheckState.Unchecked
                if item.checkState() != check:
                    item.setCheckState(check)
            if state.operations and self.list.currentRow() != min(
                state.active, len(state.operations) - 1
            ):
                self.list.setCurrentRow(min(state.active, len(state.operations) - 1))
        self._fit_list()
        op = self.edits.op
        page = self.panels.get(type(op), self.panels[Equalize])
        for other in self.panels.values():  # the stack as high as the page shown, not the
            policy = QSizePolicy.Policy.Preferred if other is page else QSizePolicy.Policy.Ignored
            other.setSizePolicy(policy, policy)  # highest: a one-line note got a scroll bar
        self.pages.setCurrentWidget(page)
        self.delete_button.setEnabled(len(state.operations) > 0)
        if self.session.solo_operation is not None and self.session.solo_operation != state.active:
            self.session.set_solo_operation(state.active if self.solo_button.isChecked() else None)

    def _fit_list(self) -> None:
        """The list as high as its rows (two to five): left to grow, it took the room of
        the texture or blend panel below it on a 700-px screen."""
        rows = min(5, max(2, self.list.count()))
        row = self.list.sizeHintForRow(0) if self.list.count() else self.list.fontMetrics().height()
        self.list.setFixedHeight(rows * max(row, 1) + 2 * self.list.frameWidth() + 4)

    # -- editing ------------------------------------------------------------------------------

    def add(self, op) -> None:
        self.edits.push(stack.with_operation(self.session.state, op), f"Add {op.op}")

    def delete(self) -> None:
        op = self.edits.op
        if op is not None:
            after = stack.without_operation(self.session.state, self.edits.index)
            self.edits.push(after, f"Delete {op.op}")

    def move(self, step: int) -> None:
        index = self.edits.index
        to = index + step
        if 0 <= to < len(self.session.state.operations):
            self.edits.push(stack.with_moved(self.session.state, index, to), "Reorder")

    def _on_row(self, row: int) -> None:
        state = self.session.state
        if 0 <= row < len(state.operations) and row != state.active:
            # Which operation is shown is no edit: no undo step (an undo brings it back).
            self.session.set_state(stack.with_active(state, row))

    def _on_check(self, item: QListWidgetItem) -> None:
        row = self.list.row(item)
        on = item.checkState() == Qt.CheckState.Checked
        op = self.session.state.operations[row]
        if op.enabled != on:
            after = stack.with_enabled(self.session.state, row, on)
            self.edits.push(after, f"{'Enable' if on else 'Disable'} {op.op}")

    def _on_moved(self, _parent, start: int, _end: int, _dest, row: int) -> None:
        to = row if row < start else row - 1
        if to != start:
            self.edits.push(stack.with_moved(self.session.state, start, to), "Reorder")
        else:
            self.refresh()

    def _on_solo(self, on: bool) -> None:
        self.session.set_solo_operation(self.session.state.active if on else None)


def _tool(text: str, tip: str) -> QToolButton:
    button = QToolButton()
    button.setText(text)
    button.setToolTip(tip)
    return button


class BypassKey(QObject):
    """Backslash held = A/B on, released = off (auto-repeat ignored).

    The press is a shortcut; only while the key is held does an application-wide event
    filter wait for its release. A filter installed for good ran Python for every event of
    the application (each paint, timer and mouse move): 5 % of the UI thread in playback."""

    def __init__(self, window, set_bypass):
        super().__init__(window)
        self.window = window
        self.set_bypass = set_bypass
        self.held = False
        self.shortcut = QShortcut(QKeySequence(Qt.Key.Key_Backslash), window)
        self.shortcut.setContext(Qt.ShortcutContext.ApplicationShortcut)
        self.shortcut.setAutoRepeat(False)
        self.shortcut.activated.connect(self._pressed)

    def _pressed(self) -> None:
        if self.held or not self.window.isActiveWindow():
            return
        self.held = True
        QApplication.instance().installEventFilter(self)
        self.set_bypass(True)

    def _released(self) -> None:
        self.held = False
        QApplication.instance().removeEventFilter(self)
        self.set_bypass(False)

    def eventFilter(self, obj, event) -> bool:
        kind = event.type()
        if kind == QEvent.Type.ApplicationDeactivate:
            self._released()  # the release will go to another application
            return False
        if kind not in (QEvent.Type.KeyPress, QEvent.Type.KeyRelease):
            return False
        if event.key() != Qt.Key.Key_Backslash:
            return False
        if kind == QEvent.Type.KeyRelease and not event.isAutoRepeat():
            self._released()
        return True


def install(window) -> QtOperationsPanel:
    """The operations dock, its texture and blend panels, and A/B, in ``window``."""
    from .blend_panel import QtBlendPanel
    from .texture_panel import QtTexturePanel

    panel = QtOperationsPanel(window.session, window.undo)
    panel.add_panel(Texture, QtTexturePanel(window, panel.edits))
    panel.add_panel(Blend, QtBlendPanel(window, panel.edits))
    ops_dock = window._dock("Operations", panel, Qt.DockWidgetArea.RightDockWidgetArea)
    # The sliders first: split evenly, a 700-px screen left them 150 px for 0 to 3.
    window.resizeDocks([window.equalizer_dock, ops_dock], [3, 1], Qt.Orientation.Vertical)
    window.operations = panel
    from .warp_pins import QtWarpPins

    window.warp_pins = QtWarpPins(window, panel.edits)
    pins_dock = window._dock("Time warp", window.warp_pins, Qt.DockWidgetArea.BottomDockWidgetArea)
    pins_dock.hide()
    window.warp_pins.shown = pins_dock.show
    from .contact_editor import install as install_contacts

    install_contacts(window)
    _tabify_when_both_shown(window, window.contacts_dock, pins_dock)

    def set_bypass(on: bool) -> None:
        with signals_blocked(panel.ab_button):
            panel.ab_button.setChecked(on)
        window.viewport.bypass = on
        window.viewport.update()
        window.statusBar().showMessage("A/B: the unedited clip" if on else "", 2000)

    panel.ab_button.toggled.connect(set_bypass)
    window.viewport.extra_skeletons = _source_ghosts(window)
    window.session.operations_changed.connect(window.viewport.update)
    window.set_bypass = set_bypass
    window.bypass_key = BypassKey(window, set_bypass)
    action = QAction("A/B: Unedited Clip (hold \\)", window)
    action.setCheckable(True)
    action.setShortcut(QKeySequence("Ctrl+\\"))
    action.toggled.connect(panel.ab_button.setChecked)
    view = next((a.menu() for a in window.menuBar().actions() if a.text() == "&View"), None)
    if view is not None:
        view.addAction(action)
    return panel


SOURCE_GHOST = SkeletonStyle.ghost(color=(0.2, 0.7, 0.35), alpha=0.38)


def _source_ghosts(window):
    """What the viewport draws besides the edit: each clip the selected texture or blend
    reads, at the frame its warp matches, on the other side of the edit from the original."""
    from ..core.document.ghosts import GhostCache, ghost_frame, op_sources

    cache = GhostCache()

    def skeletons(frame: int) -> list:
        session = window.session
        ops = session.state.operations
        if not 0 <= session.state.active < len(ops) or window.viewport.bypass:
            return []
        op = ops[session.state.active]
        sources = op_sources(op, session.state.sources)
        if not sources:  # the equalize: no clip of its own to draw
            return []
        offset = -window.viewport.ghost_offset()
        out = []
        for k, source in enumerate(sources):
            ghost = cache.ghost(source)
            times = session.stack_cache.times(source.motion, op.warp)
            f = ghost_frame(op, len(ghost.points), frame, times)
            body = session.figure.body if session.figure is not None else 0
            # where it starts beside the edit: at the frame its warp shows against frame 0 (a
            # long clip's pins or best stretch start far into it, where it has travelled away)
            first = ghost_frame(op, len(ghost.points), 0, times)
            start = session.original_points[0, body] - ghost.points[first, ghost.body]
            start[1] = 0.0
            out.append((ghost.points[f] + start + offset * (k + 1), ghost.parents, SOURCE_GHOST))
        return out

    return skeletons


def _tabify_when_both_shown(window, first, second) -> None:
    """Tab two bottom docks together once both are open (tabifying them while hidden
    leaves Qt's tab bar for them visible somewhere outside the window)."""

    def check(_visible=None) -> None:
        both = first.isVisible() and second.isVisible()
        if both and second not in window.tabifiedDockWidgets(first):
            window.tabifyDockWidget(first, second)

    first.visibilityChanged.connect(check)
    second.visibilityChanged.connect(check)

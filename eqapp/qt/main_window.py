"""The main window: viewport in the middle, joints left, equalizer right, plots and timeline below.

Files never get lost: saving writes atomically, the opened clip is never overwritten without
asking, and closing with unsaved edits asks first.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import shiboken6
from PySide6.QtCore import QEventLoop, QSettings, Qt, QTimer
from PySide6.QtGui import QAction, QKeySequence, QUndoStack
from PySide6.QtWidgets import (
    QApplication,
    QComboBox,
    QDockWidget,
    QFormLayout,
    QLabel,
    QMainWindow,
    QMessageBox,
    QSizePolicy,
    QSpinBox,
    QSplitter,
    QTabWidget,
    QWidget,
)

from .. import __version__
from ..core import memory
from ..core.document.presets import is_preset_file
from ..core.document.session import Session
from ..core.motion.bvh import atomic_write_text, save_bvh
from ..core.motion.cuts import take_paths, takes
from ..core.motion.info import calibration_jump, cut_warning
from . import file_dialogs, library_run, operations_panel, placement
from .autosave import Autosaver, autosave_folder, offer_recovery, recover
from .bindings import signals_blocked
from .bridge import UiPoster
from .collector import UiThreadCollector
from .dialogs import ShortcutsDialog, recent_labels, start_folder
from .elided import ElidingStatusBar
from .equalizer_panel import QtEqualizerPanel, QtGainMatrix
from .file_dialogs import BVH_FILTER
from .file_watch import FileWatch, reload_clip, tell_file_changed
from .joint_tree import QtJointTree
from .loader import Loader, one_line
from .plots import QtSignalPlots
from .preset_menu import PresetMenu
from .presets import Preset, skipped_note, user_presets_folder
from .progress import BusyIndicator, writing
from .right_column import RightColumn
from .scroller import VerticalScroller
from .shortcuts import redo_keys
from .timeline import QtTimeline
from .undo import push_state
from .viewport import QtViewport

RECIPE_FILTER = "eqapp recipe (*.json);;All files (*)"
MAX_RECENT = 8
IDLE_TRIM_MS = 1000  # after the last result, the heap's free pages go back (core.memory)
WAVELETS = ("db4", "db2", "haar", "sym5", "coif2", "db8")


class MainWindow(QMainWindow):
    def __init__(self, session: Session | None = None, settings: QSettings | None = None):
        super().__init__()
        self.setStatusBar(ElidingStatusBar())
        self.poster = UiPoster(self)
        self.collector = UiThreadCollector(self)
        self.destroyed.connect(self.collector.stop)
        self.session = session or Session(post=self.poster.post)
        self.settings = settings or QSettings("eqapp", "eqapp")
        self.undo = QUndoStack(self)
        self.output_path: Path | None = None
        self.last_error: str | None = None
        self.shortcuts_dialog: ShortcutsDialog | None = None
        self._cuts_noted = None  # the clip whose jumps the status bar told of
        self.copied_gains: dict[str, float] | None = None
        self.loader = Loader(self, self.poster.post)
        self.file_watch = FileWatch(self)
        self.autosave = Autosaver(self)
        self.prompt: QMessageBox | None = None  # the open non-modal question, if any
        self._error_box: QMessageBox | None = None  # the error shown last, while open
        self._terminating = False
        self._shown = False
        self.setWindowTitle("eqapp")
        placement.place(self, self.settings)
        self.setAcceptDrops(True)
        self._build_widgets()
        self._build_menus()
        operations_panel.install(self)  # the operation stack, texture, blend, A/B
        self.right_column = RightColumn(self)
        self._connect()
        self._update_title()

    # -- construction ----------------------------------------------------------------------

    def _build_widgets(self) -> None:
        s = self.session
        self.viewport = QtViewport(s)
        self.joint_tree = QtJointTree(s)
        self.viewport.linked = self.joint_tree.linked  # a click in the view links as the tree
        self.equalizer = QtEqualizerPanel(s, self.undo)
        self.matrix = QtGainMatrix(s)
        self.plots = QtSignalPlots(s)
        self.timeline = QtTimeline(s)
        self.timeline.playing_changed.connect(lambda on: setattr(self.viewport, "animating", on))
        self.decomposition = self._decomposition_form()
        # The stage gets most of the room; curves below it; the timeline spans the bottom.
        split = QSplitter(Qt.Orientation.Vertical)
        split.addWidget(self.viewport)
        split.addWidget(self.plots)
        split.setStretchFactor(0, 3)
        split.setStretchFactor(1, 2)
        split.setChildrenCollapsible(False)
        self.setCentralWidget(split)
        eq_tabs = QTabWidget()
        eq_tabs.addTab(self.equalizer, "Equalizer")
        eq_tabs.addTab(self.matrix, "All gains")
        eq_tabs.addTab(self.decomposition, "Bands")
        joints = self._dock("Joints", self.joint_tree, Qt.DockWidgetArea.LeftDockWidgetArea)
        right = Qt.DockWidgetArea.RightDockWidgetArea
        self.equalizer_dock = self._dock("Equalizer", VerticalScroller(eq_tabs), right)
        # The timeline spans the whole width, under the docks, as in Maya or Blender: in the
        # middle column alone its scrub bar shrank to nothing on a 1024-px screen.
        timeline = self._dock("Timeline", self.timeline, Qt.DockWidgetArea.BottomDockWidgetArea)
        timeline.setTitleBarWidget(QWidget())
        timeline.setFeatures(QDockWidget.DockWidgetFeature.NoDockWidgetFeatures)
        # Its own height, never more: the room a contact strip or the warp pins leave when
        # they hide goes back to the 3D view (it went to the timeline, an empty band)
        fixed = QSizePolicy.Policy.Fixed
        self.timeline.setSizePolicy(self.timeline.sizePolicy().horizontalPolicy(), fixed)
        for corner in (Qt.Corner.BottomLeftCorner, Qt.Corner.BottomRightCorner):
            self.setCorner(corner, Qt.DockWidgetArea.BottomDockWidgetArea)
        # Docks open at their minimum width; the tree gets room for typical joint names.
        self.resizeDocks([joints], [230], Qt.Orientation.Horizontal)
        self.status_units = QLabel("")
        self.status_busy = BusyIndicator()
        self.status_busy.cancel_requested.connect(self.cancel_computation)
        self.statusBar().addPermanentWidget(self.status_busy)
        self.statusBar().addPermanentWidget(self.status_units)

    def _dock(self, title: str, widget: QWidget, area: Qt.DockWidgetArea) -> QDockWidget:
        dock = QDockWidget(title, self)
        dock.setObjectName(f"dock_{title.lower()}")
        dock.setWidget(widget)
        dock.setFeatures(
            QDockWidget.DockWidgetFeature.DockWidgetMovable
            | QDockWidget.DockWidgetFeature.DockWidgetFloatable
        )
        # Bottom docks (contacts, time-warp pins) stack over the timeline at its full width;
        # Qt's default puts them beside it, where the pins and rows were cramped into a corner.
        if area == Qt.DockWidgetArea.BottomDockWidgetArea:
            self.addDockWidget(area, dock, Qt.Orientation.Vertical)
        else:
            self.addDockWidget(area, dock)
        return dock

    def _decomposition_form(self) -> QWidget:
        widget = QWidget()
        form = QFormLayout(widget)
        self.wavelet_box = QComboBox()
        self.wavelet_box.addItems(WAVELETS)
        self.wavelet_box.setEditable(True)
        self.wavelet_box.setToolTip(
            "The wavelet the bands are cut with (PyWavelets name): db4 is Daubechies' 4-tap "
            "wavelet (smooth, the default); haar is the simplest; sym/coif are near-symmetric"
        )
        self.transform_box = QComboBox()
        self.transform_box.addItems(["swt", "dwt"])
        self.transform_box.setToolTip(
            "swt: undecimated, shift-invariant (default); dwt: the paper's"
        )
        self.rotations_box = QComboBox()
        self.rotations_box.addItems(["rotvec", "euler"])
        self.rotations_box.setToolTip("rotvec: rotations filtered as 3-vectors; euler: per channel")
        self.levels_box = QSpinBox()
        self.levels_box.setRange(0, 10)
        self.levels_box.setSpecialValueText("auto")
        self.levels_box.setToolTip("Number of detail bands; auto puts the top of A near 4 Hz")
        form.addRow("Wavelet", self.wavelet_box)
        form.addRow("Transform", self.transform_box)
        form.addRow("Rotations", self.rotations_box)
        form.addRow("Levels", self.levels_box)
        note = QLabel("Changing these decomposes the clip once; dragging never does.")
        note.setWordWrap(True)
        form.addRow(note)
        for box in (self.wavelet_box, self.transform_box, self.rotations_box):
            box.activated.connect(self._on_decomposition_edit)
        self.levels_box.editingFinished.connect(self._on_decomposition_edit)
        return widget

    def _action(
        self, menu, text: str, slot, shortcut=None, checkable=False, checked=False, tip: str = ""
    ) -> QAction:
        action = QAction(text, self)
        if shortcut is not None:
            action.setShortcut(QKeySequence(shortcut))
        action.setCheckable(checkable)
        if checkable:
            action.setChecked(checked)
            action.toggled.connect(slot)
        else:
            action.triggered.connect(slot)
        if tip:
            action.setStatusTip(tip)
        menu.addAction(action)
        return action

    def _build_menus(self) -> None:
        bar = self.menuBar()
        self._file_menu(bar.addMenu("&File"))
        self._edit_menu(bar.addMenu("&Edit"))
        self._view_menu(bar.addMenu("&View"))
        self._playback_menu(bar.addMenu("P&layback"))
        self.presets = PresetMenu(self, bar.addMenu("&Presets"))
        t = bar.addMenu("&Tools")
        self.rectify_action = self._action(
            t,
            "&Repair Feet (rectify)",
            self._set_rectify,
            "Ctrl+R",
            True,
            False,
            tip="Keep planted feet on the ground and still, as in the original",
        )
        h = bar.addMenu("&Help")
        self._action(h, "Keyboard Shortcuts", self.show_shortcuts, "F1")
        self._action(h, "&About eqapp", self.show_about)
        self._fill_recent()

    def _file_menu(self, f) -> None:
        self._action(f, "&Open BVH…", self.open_dialog, QKeySequence.StandardKey.Open)
        self.recent_menu = f.addMenu("Open &Recent")
        self._action(f, "Open Re&cipe…", self.open_recipe_dialog)
        f.addSeparator()
        self._action(
            f,
            "&Save Edited BVH…",
            self.save_dialog,
            QKeySequence.StandardKey.Save,
            tip="Save the edited clip (asks where; never overwrites the original)",
        )
        self._action(f, "Save Edited BVH &As…", self.save_as_dialog, "Ctrl+Shift+S")
        self._action(f, "Save Recipe…", self.save_recipe_dialog, "Ctrl+Alt+S")
        self._action(
            f,
            "&Export Frame Range…",
            self.export_range_dialog,
            "Ctrl+E",
            tip="Save the edited frames of the loop region ([ and ] set it) as BVH",
        )
        self.split_action = self._action(
            f,
            "Split Into &Takes…",
            self.split_takes_dialog,
            tip="Write the opened clip's takes (the stretches between the frames its body "
            "jumps to) as clips of their own, to edit each alone",
        )
        self.split_action.setEnabled(False)
        self._action(
            f,
            "Apply Edit to &Clips…",
            self.apply_to_clips_dialog,
            tip="Run this edit over other clips into a folder, as eqapp batch does",
        )
        f.addSeparator()
        self._action(f, "&Quit", self.close, QKeySequence.StandardKey.Quit)

    def _edit_menu(self, e) -> None:
        undo = self.undo.createUndoAction(self, "&Undo")
        undo.setShortcut(QKeySequence.StandardKey.Undo)
        redo = self.undo.createRedoAction(self, "&Redo")
        redo.setShortcuts(redo_keys())
        e.addAction(undo)
        e.addAction(redo)
        e.addSeparator()
        self._action(e, "Reset All Gains", self.reset_all)
        e.addSeparator()
        self._action(
            e,
            "&Copy Gains",
            self.copy_gains,
            "Ctrl+Shift+C",
            tip="Remember the gains of the first selected joint",
        )
        self.paste_action = self._action(
            e,
            "&Paste Gains",
            self.paste_gains,
            "Ctrl+Shift+V",
            tip="Give every selected joint the copied gains",
        )
        self.paste_action.setEnabled(False)
        self._action(
            e,
            "&Mirror Gains to the Other Side",
            self.mirror_gains,
            "Ctrl+M",
            tip="Give each selected joint's left/right twin the same gains",
        )
        e.addSeparator()
        self.trim_action = self._action(
            e,
            "&Trim the T-pose First Frame",
            self.trim_first_frame,
            tip="Drop frame 0 when it is a converter's calibration T-pose (eqapp info warns)",
        )
        self.trim_action.setEnabled(False)

    def _view_menu(self, v) -> None:
        self._action(v, "Show &Original (ghost)", self._set_ghost, "G", True, True)
        self._action(
            v,
            "Original &Beside the Edit",
            self._set_side_by_side,
            "B",
            True,
            True,
            tip="Off: the original is drawn over the edit",
        )
        self._action(v, "&Follow Root", self.viewport.set_follow_root, "R", True, True)
        self._action(v, "&Frame the Character", self.viewport.frame_character, "F")
        cameras = v.addMenu("&Camera")
        for label, name, key in (
            ("&Front", "front", "1"),
            ("&Side", "side", "3"),
            ("&Top", "top", "7"),
            ("&Reset", "reset", "0"),
        ):
            self._action(cameras, label, lambda _=False, n=name: self.viewport.look_from(n), key)
        self._action(v, "Show &Bands in Curves", self.plots.show_bands.setChecked, None, True)

    def _playback_menu(self, menu) -> None:
        """The timeline's keys, each also a menu entry: the loop region that File › Export
        Frame Range saves is found here, not only by its keys. Bound on the whole window,
        as a menu's keys are."""
        t = self.timeline
        entries = (
            ("&Play / Pause", t.toggle, Qt.Key.Key_Space),
            None,
            ("&First Frame", lambda: t.go_to(0), Qt.Key.Key_Home),
            ("Pre&vious Frame", lambda: t.step(-1), Qt.Key.Key_Left),
            ("&Next Frame", lambda: t.step(1), Qt.Key.Key_Right),
            ("&Last Frame", lambda: t.go_to(-1), Qt.Key.Key_End),
            None,
            ("Loop Region &Starts Here", t.mark_in, "["),
            ("Loop Region &Ends Here", t.mark_out, "]"),
            ("&Clear Loop Region", t.clear_region, "Alt+["),
        )
        for entry in entries:
            if entry is None:
                menu.addSeparator()
                continue
            text, slot, key = entry
            action = self._action(menu, text, lambda _=False, f=slot: f(), QKeySequence(key))
            action.setShortcutContext(Qt.ShortcutContext.WindowShortcut)

    def _connect(self) -> None:
        s = self.session
        s.dirty_changed.connect(lambda _d: self._update_title())
        s.clip_changed.connect(self._on_clip)
        s.decomposition_changed.connect(self._show_decomposition)
        s.gains_changed.connect(self._show_flags)
        s.busy_changed.connect(self._on_busy)
        # The heap's free pages back to the system a second after the last result: a long
        # clip's slider moves otherwise leave RSS at their transient peak (see core.memory).
        self._trim_timer = QTimer(self)
        self._trim_timer.setSingleShot(True)
        self._trim_timer.setInterval(IDLE_TRIM_MS)
        self._trim_timer.timeout.connect(lambda: memory.release_free_memory())
        s.failed.connect(lambda msg: self.show_error("Computation failed", msg))
        self.joint_tree.placeholder.clicked.connect(self.open_dialog)
        self.viewport.gl_failed.connect(lambda msg: self.show_error("No 3D view", msg))
        self.file_watch.changed.connect(self._on_file_changed)
        self.undo.cleanChanged.connect(self._update_title)
        s.operations_changed.connect(self.right_column.fit)

    def showEvent(self, event) -> None:
        super().showEvent(event)
        if not self._shown:
            self._shown = True
            # The splitter shared the column out before the window had its size (the empty
            # plots at their minimum while a clip loads): then the curves kept 100 px of a
            # 700-px screen. Shared once the window is laid out: stage 3, curves 2.
            QTimer.singleShot(0, self, self._share_stage)  # not after the window is gone

    def _share_stage(self) -> None:
        split = self.centralWidget()
        total = sum(split.sizes())
        split.setSizes([total * 3 // 5, total - total * 3 // 5])

    # -- opening -----------------------------------------------------------------------------

    def open_dialog(self) -> None:
        if not self._may_discard("open another clip"):
            return
        path = file_dialogs.open_path(self, "Open BVH", self._last_folder(), BVH_FILTER)
        self._repaint_after_dialog()
        if path:
            self.open_path(path, background=True)

    def open_path(self, path: str | Path, ask: bool = False, background: bool = False) -> bool:
        """Open a clip or a recipe; on bad input show the error and keep what was open.
        ``background``: read it off the UI thread (with a Cancel after half a second)."""
        path = Path(path)
        if path.suffix.lower() == ".json" and is_preset_file(path):
            return self.presets.apply_file(path)  # gains for the clip on screen, not a new one
        if ask and not self._may_discard("open another clip"):
            return False
        if path.suffix.lower() == ".json":
            return self.open_recipe(path, background)
        return self._open(path, self._load_clip, "Cannot open the clip", background)

    def _load_clip(self, path: Path):
        """A new clip starts with Repair Feet off, as every other edit starts neutral: left
        on from the previous clip it changed an unedited clip with no "*" in the title.
        (May run off the UI thread: it only reads.)"""
        return replace(self.session.load(path), rectify=False)

    def _repaint_after_dialog(self) -> None:
        """A closed dialog's pixels stay on the native 3D view (and on the plot) until
        their next paint, and the load that follows keeps the event loop busy: paint now."""
        self.repaint()
        self.viewport.update()
        QApplication.processEvents(QEventLoop.ProcessEventsFlag.ExcludeUserInputEvents)

    def open_recipe_dialog(self) -> None:
        if not self._may_discard("open a recipe"):
            return
        path = file_dialogs.open_path(self, "Open recipe", self._last_folder(), RECIPE_FILTER)
        self._repaint_after_dialog()
        if path:
            self.open_recipe(Path(path), background=True)

    def open_recipe(self, path: Path, background: bool = False) -> bool:
        from ..core.document.session_io import recipe_state

        read = lambda p: recipe_state(self.session, p)  # noqa: E731
        return self._open(path, read, "Cannot open the recipe", background)

    def _open(self, path: Path, read, failure: str, background: bool = False) -> bool:
        """One undoable open; on bad input the error is shown and nothing changes."""
        if background:
            self.loader.start(
                f"Opening {path.name}…",
                lambda: read(path),
                lambda after: self._opened(path, after),
                lambda exc: self.show_error(failure, one_line(exc)),
            )
            return True
        try:
            after = read(path)
        except Exception as exc:  # the window never crashes on a file
            self.show_error(failure, one_line(exc))
            return False
        return self._opened(path, after)

    def _opened(self, path: Path, after) -> bool:
        if isinstance(after, tuple):  # a recipe: (state, sources changed since it was saved)
            after, changes = after
            question = "\n".join(changes) + "\n\nOpen the recipe on the changed clip anyway?"
            if changes and not self.confirm("The clip changed", question):
                self.statusBar().showMessage(f"Not opened: {changes[0]}", 8000)
                return False
        problem = _feet_problem(after.clip) if after.rectify else None
        if problem is not None:  # the recipe's edit still opens, unrepaired
            after = replace(after, rectify=False)
            self.show_error("Repair Feet is off", f"Repair Feet needs two legs: {problem}.")
        elif self.session.state.rectify and not after.rectify:
            self.statusBar().showMessage("Repair Feet is off for the new clip (Ctrl+R)", 8000)
        push_state(self.undo, self.session, after, f"Open {path.name}", saved=True)
        self.output_path = None
        self._remember(path)
        return True

    def _on_clip(self) -> None:
        units = self.session.units
        clip = self.session.clip
        self.file_watch.watch(self.session.clip_path, self.session.state.clip_stamp)
        if clip is None or units is None:
            self.status_units.setText("")
        else:
            # Short, so messages and errors on the left keep their room; the rest on hover.
            frames = f"{clip.n_frames} frame{'s' if clip.n_frames != 1 else ''}"
            self.status_units.setText(f"{frames} · {clip.fps:.4g} fps · {units.unit}")
            self.status_units.setToolTip(units.describe())
            for warning in clip.warnings:
                self.statusBar().showMessage(f"Note: {warning}", 8000)
            tpose = calibration_jump(clip) is not None
            self.trim_action.setEnabled(tpose)
            if tpose:
                self.statusBar().showMessage(
                    "Frame 0 looks like a calibration T-pose: Edit › Trim the T-pose First Frame",
                    15000,
                )
        self._update_title()
        if clip is not None and not self.session.selection:
            self.joint_tree.select_group("legs")

    # -- saving ------------------------------------------------------------------------------

    def save_dialog(self) -> bool:
        if self.output_path is not None:
            return self.save_to(self.output_path)
        return self.save_as_dialog()

    def save_as_dialog(self) -> bool:
        if self.session.clip is None:
            self.show_error("Nothing to save", "Open a clip first.")
            return False
        suggestion = self._suggested_output()
        path = file_dialogs.save_path(
            self, "Save edited BVH", str(suggestion), BVH_FILTER, self._is_opened_clip
        )
        self._repaint_after_dialog()
        return bool(path) and self.save_to(Path(path))

    def _suggested_output(self) -> Path:
        clip_path = self.session.clip_path
        if clip_path is None:
            return Path(self._last_folder()) / "edited.bvh"
        folder = start_folder(clip_path.parent, self._last_folder())
        return folder / f"{clip_path.stem}_eq.bvh"

    def _is_opened_clip(self, path: Path) -> bool:
        opened = self.session.clip_path
        return opened is not None and _same_file(path, opened)

    def save_to(self, path: Path) -> bool:
        """Write the edited clip; asks before replacing the clip that was opened."""
        path = Path(path)
        if self.session.clip is None:
            self.show_error("Nothing to save", "Open a clip first.")
            return False
        if self._is_opened_clip(path) and not self.confirm(
            "Overwrite the original?",
            f"{path.name} is the clip you opened. Replace it with the edited motion?",
        ):
            return False
        # Exactly the state on screen: if the worker is still computing it (a save during a
        # drag), it is computed here; the state saved is the one marked clean, nothing newer.
        state = self.session.state
        try:
            with writing(self, f"Saving {path}…"):
                save_bvh(self.session.current_result().motion, path)
        except (OSError, ValueError) as exc:
            self.show_error("Cannot save", f"{path}: {getattr(exc, 'strerror', None) or exc}")
            return False
        self.output_path = path
        self.file_watch.expect(path)
        self.session.mark_saved(state)
        self.undo.setClean()
        self.statusBar().showMessage(f"Saved {path}", 5000)
        return True

    def save_recipe_dialog(self) -> bool:
        suggestion = self._suggested_output().with_suffix(".json")
        path = file_dialogs.save_path(
            self,
            "Save recipe",
            str(suggestion),
            RECIPE_FILTER,
            lambda p: _holds_motion(p, self.session.clip_path),  # save_recipe_to asks
        )
        self._repaint_after_dialog()
        return bool(path) and self.save_recipe_to(Path(path))

    def save_recipe_to(self, path: Path) -> bool:
        """Write the edit as a recipe; asks before replacing a BVH clip (the opened one, or any
        file that reads as BVH) with JSON."""
        path = Path(path)
        if _holds_motion(path, self.session.clip_path) and not self.confirm(
            "Replace a clip with a recipe?",
            f"{path.name} is a BVH clip. Replace it with the recipe (JSON text)?",
        ):
            return False
        try:
            recipe = self.session.to_recipe(path)
            atomic_write_text(Path(path), json.dumps(recipe, indent=2) + "\n")
        except (ValueError, OSError) as exc:
            self.show_error("Cannot save the recipe", str(exc))
            return False
        self.statusBar().showMessage(f"Saved recipe {path}", 5000)
        return True

    def export_range_dialog(self) -> bool:
        if self.session.clip is None:
            self.show_error("Nothing to export", "Open a clip first.")
            return False
        first, last = self.timeline.clock.bounds(self.session.clip.n_frames)
        suggestion = self._suggested_output().with_name(
            f"{self._suggested_output().stem}_{first}-{last}.bvh"
        )
        path = file_dialogs.save_path(
            self,
            f"Export frames {first}–{last}",
            str(suggestion),
            BVH_FILTER,
            self._is_opened_clip,  # refused by export_range_to, not asked about
        )
        self._repaint_after_dialog()
        return bool(path) and self.export_range_to(Path(path))

    def export_range_to(self, path: Path) -> bool:
        """Write the edited frames of the loop region (the whole clip without one), of
        exactly the state on screen, as a save does (computed here if the worker has not
        delivered it: a long clip's shown result keeps only its points meanwhile)."""
        if self.session.clip is None:
            self.show_error("Nothing to export", "Open a clip first.")
            return False
        if self._is_opened_clip(Path(path)):
            self.show_error("Not over the original", f"{Path(path).name} is the clip you opened.")
            return False
        try:
            with writing(self, f"Exporting to {path}…"):
                output = self.session.current_result().motion
                first, last = self.timeline.clock.bounds(output.n_frames)
                save_bvh(output.with_channels(output.channels[first : last + 1]), Path(path))
        except (OSError, ValueError) as exc:
            self.show_error("Cannot export", f"{path}: {getattr(exc, 'strerror', None) or exc}")
            return False
        self.statusBar().showMessage(f"Exported frames {first}–{last} to {path}", 5000)
        return True

    def split_takes_dialog(self) -> list[Path]:
        contacts = self.session.contacts
        if self.session.clip is None or contacts is None or not contacts.cuts:
            self.show_error("No takes to split", "The body of this clip jumps nowhere.")
            return []
        folder = file_dialogs.folder_path(self, "Folder for the takes", self._last_folder())
        self._repaint_after_dialog()
        return self.split_takes_to(Path(folder)) if folder else []

    def split_takes_to(self, folder: Path) -> list[Path]:
        """The opened clip (as read, its trim kept) cut at its cuts into stem_takeNN.bvh in
        ``folder``; asks before replacing files there, never writes over the opened one."""
        clip, cuts = self.session.clip, self.session.contacts.cuts
        stem = self.session.clip_path.stem if self.session.clip_path else "clip"
        spans = takes(clip.n_frames, cuts)
        paths = take_paths(folder, stem, len(spans))
        if any(self._is_opened_clip(p) for p in paths):
            self.show_error(
                "Not over the original", f"{self.session.clip_path.name} is the clip you opened."
            )
            return []
        there = [p for p in paths if p.exists()]
        if there and not self.confirm(
            "Replace the takes?",
            f"{len(there)} of the {len(paths)} take files exist in {folder}. Replace them?",
        ):
            return []
        try:
            with writing(self, f"Writing {len(paths)} takes to {folder}…"):
                folder.mkdir(parents=True, exist_ok=True)
                for (first, last), path in zip(spans, paths, strict=True):
                    save_bvh(clip.with_channels(clip.channels[first : last + 1]), path)
        except (OSError, ValueError) as exc:
            self.show_error(
                "Cannot write the takes", f"{folder}: {getattr(exc, 'strerror', None) or exc}"
            )
            return []
        self.statusBar().showMessage(
            f"Wrote {len(paths)} takes to {folder}; File ▸ Apply Edit to Clips edits each alone",
            10000,
        )
        return paths

    def apply_to_clips_dialog(self):
        """Choose clips and an output folder, then run the edit over them (library_run)."""
        if self.session.clip is None:
            self.show_error("Nothing to apply", "Open a clip and edit it first.")
            return None
        paths = file_dialogs.open_paths(
            self, "Clips to apply the edit to", self._last_folder(), BVH_FILTER
        )
        self._repaint_after_dialog()
        if not paths:
            return None
        out = file_dialogs.folder_path(
            self, "Folder for the edited clips", str(Path(paths[0]).parent)
        )
        self._repaint_after_dialog()
        if not out:
            return None
        return library_run.start(self, [Path(p) for p in paths], Path(out))

    # -- editing -----------------------------------------------------------------------------

    def copy_gains(self) -> None:
        joints = list(self.session.selection)
        if not joints:
            self.statusBar().showMessage("Select a joint to copy its gains", 4000)
            return
        self.copied_gains = dict(self.session.gains.get(joints[0], {}))
        self.paste_action.setEnabled(True)
        self.statusBar().showMessage(f"Copied the gains of {joints[0]}", 4000)

    def paste_gains(self) -> None:
        joints = list(self.session.selection)
        if self.copied_gains is None or not joints:
            return
        gains = self.session.gains
        for joint in joints:
            gains[joint] = dict(self.copied_gains)
        after = self.session.with_all_gains(gains)
        push_state(self.undo, self.session, after, f"Paste gains to {len(joints)} joint(s)")

    def mirror_gains(self) -> None:
        from ..core.motion.roles import mirror_joint

        clip = self.session.clip
        joints = list(self.session.selection)
        if clip is None or not joints:
            return
        gains = self.session.gains
        twins = {j: mirror_joint(clip.skeleton, j) for j in joints}
        for joint, twin in twins.items():
            if twin and twin not in joints:
                gains[twin] = dict(gains.get(joint, {}))
        after = self.session.with_all_gains(gains)
        push_state(self.undo, self.session, after, "Mirror gains")

    def trim_first_frame(self) -> None:
        """Drop frame 0 (a cgspeed calibration T-pose): the clip is replaced by its frames
        1… and the edit recomputes; undo brings the frame back."""
        state = self.session.state
        clip = state.clip
        if clip is None or clip.n_frames < 3:
            return
        first, last = state.clip_frames or (0, clip.n_frames - 1)
        # Recorded as the file's frames, so a saved recipe (and `eqapp apply`) trims too.
        trimmed = clip.with_channels(clip.channels[1:])
        after = replace(state, clip=trimmed, clip_frames=(first + 1, last))
        push_state(self.undo, self.session, after, "Trim the first frame")
        self.trim_action.setEnabled(False)
        self.statusBar().showMessage("Trimmed frame 0; saving writes the trimmed clip", 8000)

    def reset_all(self) -> None:
        push_state(self.undo, self.session, self.session.with_all_gains({}, {}), "Reset all gains")

    @property
    def preset_actions(self) -> list[tuple[QAction, Preset]]:
        """The Presets menu's presets: (action, preset), built-in ones first."""
        return self.presets.actions

    def ask_preset(self, preset: Preset) -> str:
        """ "replace", "merge" or "cancel" when gains are already set (overridden in tests)."""
        box = QMessageBox(
            QMessageBox.Icon.Question,
            f"Preset {preset.name}",
            f"Some joints already have gains. Replace them with {preset.name}'s, or lay "
            f"{preset.name} over them?",
            parent=self,
        )
        replace_button = box.addButton("Replace", QMessageBox.ButtonRole.AcceptRole)
        merge_button = box.addButton("Merge", QMessageBox.ButtonRole.ActionRole)
        box.addButton(QMessageBox.StandardButton.Cancel)
        box.setDefaultButton(replace_button)
        box.exec()
        clicked = box.clickedButton()
        return {replace_button: "replace", merge_button: "merge"}.get(clicked, "cancel")

    def apply_preset(self, preset: Preset) -> None:
        mode = "replace"
        equalize = self.session.state.equalize
        if equalize.gains or equalize.root_gains:
            mode = self.ask_preset(preset)
            if mode == "cancel":
                return
        try:
            after = self.session.with_preset(preset, merge=mode == "merge")
        except ValueError as exc:
            self.show_error("Cannot apply the preset", str(exc))
            return
        before = self.session.state
        push_state(self.undo, self.session, after, f"Preset {preset.name}")
        skipped = skipped_note(self.session, preset)
        if skipped:
            self.statusBar().showMessage(skipped, 10000)
        # Show what the preset did: its joints selected, so the sliders read its gains.
        touched = [
            j
            for j in self.session.clip.skeleton.names
            if before.equalize.gains_dict().get(j) != after.equalize.gains_dict().get(j)
        ]
        travel = before.equalize.root_gains != after.equalize.root_gains
        if touched or travel:
            self.session.set_selection(touched, root_travel=travel and not touched)

    def _set_rectify(self, on: bool) -> None:
        if on and not _rectify_available():
            self.show_error("Not available", "Foot repair is not available in this build.")
            self.rectify_action.setChecked(False)
            return
        problem = _feet_problem(self.session.clip) if on else None
        if problem is not None:
            self.show_error("Cannot repair feet", f"Repair Feet needs two legs: {problem}.")
            self.rectify_action.setChecked(False)
            return
        if self.session.state.rectify != on:
            push_state(
                self.undo,
                self.session,
                self.session.with_flags(rectify=on),
                "Repair feet" if on else "Stop repairing feet",
            )

    def _on_decomposition_edit(self, *_args) -> None:
        levels = self.levels_box.value() or None
        change = {
            "wavelet": self.wavelet_box.currentText().strip(),
            "transform": self.transform_box.currentText(),
            "rotations": self.rotations_box.currentText(),
            "levels": levels,
        }
        after = self.session.with_decomposition(**change)
        if after.decomposition != self.session.state.decomposition:
            push_state(self.undo, self.session, after, "Change bands")

    def _show_decomposition(self) -> None:
        d = self.session.state.decomposition
        self.wavelet_box.setCurrentText(str(d.wavelet))
        self.transform_box.setCurrentText(d.transform)
        self.rotations_box.setCurrentText(d.rotations)
        with signals_blocked(self.levels_box):
            self.levels_box.setValue(d.levels or 0)
        self._show_flags()
        self._note_cuts()

    def _note_cuts(self) -> None:
        """Once a clip, where its body jumps (found with its contacts, on the worker)."""
        contacts, clip = self.session.contacts, self.session.clip
        self.split_action.setEnabled(bool(contacts is not None and contacts.cuts))
        if contacts is None or not contacts.cuts or self._cuts_noted is clip:
            return
        self._cuts_noted = clip
        self.statusBar().showMessage(
            f"Note: {cut_warning(contacts.cuts)} (File ▸ Split Into Takes)", 15000
        )

    def _show_flags(self) -> None:
        """The Repair Feet check follows the state (an undo can turn it off)."""
        with signals_blocked(self.rectify_action):
            self.rectify_action.setChecked(self.session.state.rectify)

    def _set_ghost(self, on: bool) -> None:
        self.viewport.show_ghost = on
        self.viewport.update()

    def _set_side_by_side(self, on: bool) -> None:
        self.viewport.side_by_side = on
        self.viewport.update()

    def _on_busy(self, busy: bool) -> None:
        what = "decomposing…" if self.session.equalizer is None else "computing…"
        if busy and self.session.state.rectify:
            what = "repairing feet…"
        self.status_busy.set_busy(busy, what)
        if busy:
            self._trim_timer.stop()
        else:
            self._trim_timer.start()

    def cancel_computation(self) -> None:
        """Back to before the change being computed (its result is then never shown)."""
        if self.session.busy and self.undo.canUndo():
            label = self.undo.undoText()
            self.undo.undo()
            self.statusBar().showMessage(f"Cancelled: {label}", 5000)

    # -- talking to the user ---------------------------------------------------------------

    def show_error(self, title: str, message: str) -> None:
        """Non-blocking, so a background failure never stalls playback (or a test)."""
        self.last_error = message
        if self._showing_error(title, message):
            return  # a failure repeated by every slider move: one box, not a pile
        box = QMessageBox(
            QMessageBox.Icon.Warning, title, message, QMessageBox.StandardButton.Ok, self
        )
        box.setWindowModality(Qt.WindowModality.WindowModal)
        box.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
        box.open()
        self._error_box = box
        self.statusBar().showMessage(f"{title}: {message}", 10000)
        self.statusBar().setToolTip(f"{title}: {message}")  # the whole line, if cut off

    def _showing_error(self, title: str, message: str) -> bool:
        box = self._error_box
        if box is None or not shiboken6.isValid(box) or not box.isVisible():
            return False
        return (box.windowTitle(), box.text()) == (title, message)

    def confirm(self, title: str, question: str) -> bool:
        answer = QMessageBox.question(self, title, question)
        return answer == QMessageBox.StandardButton.Yes

    def ask_save(self, doing: str) -> QMessageBox.StandardButton:
        """Save / Discard / Cancel for unsaved edits."""
        buttons = (
            QMessageBox.StandardButton.Save
            | QMessageBox.StandardButton.Discard
            | QMessageBox.StandardButton.Cancel
        )
        return QMessageBox.question(
            self,
            "Unsaved edits",
            f"The edited clip has unsaved changes. Save them before you {doing}?",
            buttons,
            QMessageBox.StandardButton.Save,
        )

    def _may_discard(self, doing: str) -> bool:
        if not self.session.dirty:
            return True
        answer = self.ask_save(doing)
        if answer == QMessageBox.StandardButton.Save:
            return self.save_dialog()
        return answer == QMessageBox.StandardButton.Discard

    def show_shortcuts(self) -> None:
        if self.shortcuts_dialog is None:
            self.shortcuts_dialog = ShortcutsDialog(self)
        self.shortcuts_dialog.show()
        self.shortcuts_dialog.raise_()

    def locate_clip(self, name: str) -> str:
        """Where the clip ``name`` is now (a recovery's clip was moved), or "" if not said."""
        caption = f"Where is {name} now? (moved since eqapp closed)"
        path = file_dialogs.open_path(self, caption, self._last_folder(), BVH_FILTER)
        self._repaint_after_dialog()
        return path

    def about_text(self) -> str:
        """What eqapp is, its version, where it keeps the animator's files, the sample's
        credit."""
        return (
            f"<b>eqapp {__version__}</b> — a motion equalizer for BVH clips.<br><br>"
            f"Your presets: {user_presets_folder()}<br>"
            f"Autosaves (recovered after a crash): {autosave_folder()}<br><br>"
            "The sample walk is CMU motion-capture subject 02, trial 01 (mocap.cs.cmu.edu, "
            "created with funding from NSF EIA-0196217; BVH conversion by Bruce Hahne)."
        )

    def show_about(self) -> None:
        QMessageBox.about(self, "About eqapp", self.about_text())

    def closeEvent(self, event) -> None:
        if self._terminating or self._may_discard("close"):
            self.timeline.set_playing(False)
            self.session.runner.shutdown()
            self.contact_editor.runner.shutdown()
            if not self._terminating:
                self.autosave.discard()  # a clean close: nothing to recover next time
            placement.remember(self, self.settings)
            self.collector.stop()
            event.accept()
        else:
            event.ignore()

    def terminate(self) -> None:
        """SIGTERM or SIGHUP: autosave, then quit without asking (the next start offers
        to recover)."""
        self.autosave.save_now()
        self._terminating = True
        self.close()

    # -- files changed on disk, recovery -----------------------------------------------------

    def _on_file_changed(self, path: str, what: str) -> None:
        tell_file_changed(self, path, what)

    def reload_clip(self) -> None:
        reload_clip(self)

    def offer_recovery(self, folder: Path | None = None) -> QMessageBox | None:
        return offer_recovery(self, folder)

    def recover(self, path: Path) -> bool:
        return recover(self, path)

    def ask_later(self, title: str, text: str, actions: dict) -> QMessageBox:
        """A non-modal question: ``actions`` maps button texts to what they do; Ignore
        (or OK when there are none) closes it."""
        if self.prompt is not None:
            self.prompt.close()
        box = QMessageBox(QMessageBox.Icon.Question, title, text, parent=self)
        box.setWindowModality(Qt.WindowModality.NonModal)
        box.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
        for label, action in actions.items():
            button = box.addButton(label, QMessageBox.ButtonRole.AcceptRole)
            button.clicked.connect(lambda *_args, act=action: act())
        box.addButton("Ignore" if actions else "OK", QMessageBox.ButtonRole.RejectRole)
        box.destroyed.connect(lambda *_: setattr(self, "prompt", None))
        box.show()
        self.prompt = box
        return box

    def _update_title(self, *_args) -> None:
        path = self.session.clip_path
        name = path.name if path else "no clip"
        self.setWindowModified(self.session.dirty)
        self.setWindowTitle(f"{name}[*] — eqapp")

    # -- drag and drop, recent files ----------------------------------------------------------

    def dragEnterEvent(self, event) -> None:
        urls = event.mimeData().urls()
        if urls and urls[0].isLocalFile():
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:
        urls = event.mimeData().urls()
        if urls and urls[0].isLocalFile():
            self.open_path(urls[0].toLocalFile(), ask=True, background=True)
            event.acceptProposedAction()

    def _recent(self) -> list[str]:
        value = self.settings.value("recent", [])
        if isinstance(value, str):
            value = [value]
        return [v for v in (value or []) if isinstance(v, str)]

    def _remember(self, path: Path) -> None:
        entry = str(Path(path).resolve())
        recent = [entry] + [p for p in self._recent() if p != entry]
        self.settings.setValue("recent", recent[:MAX_RECENT])
        self.settings.setValue("last_folder", str(Path(entry).parent))
        self._fill_recent()

    def _fill_recent(self) -> None:
        self.recent_menu.clear()
        recent = self._recent()
        for entry, label in zip(recent, recent_labels(recent), strict=True):
            action = self.recent_menu.addAction(label)
            action.setStatusTip(entry)
            action.triggered.connect(
                lambda _=False, e=entry: self.open_path(e, ask=True, background=True)
            )
        self.recent_menu.setEnabled(bool(recent))

    def _last_folder(self) -> str:
        """Where Open dialogs start: the last folder used, or the open clip's, or the
        working folder; never inside the Python installation (the bundled sample's)."""
        clip_path = self.session.clip_path
        last = self.settings.value("last_folder", "")
        candidates = [last if isinstance(last, str) else None, Path.cwd()]
        if clip_path is not None:
            candidates.insert(1, clip_path.parent)
        return str(start_folder(*candidates))


def _same_file(a: Path, b: Path) -> bool:
    """The same file by path, symlink or hard link."""
    try:
        if a.resolve() == Path(b).resolve():
            return True
        sa, sb = a.stat(), Path(b).stat()
    except OSError:
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def _holds_motion(path: Path, opened: Path | None) -> bool:
    """Whether ``path`` is the opened clip or an existing file that starts like BVH."""
    if opened is not None and _same_file(path, opened):
        return True
    if not path.is_file():  # new, a folder, a FIFO (opening one would block): nothing to read
        return False
    try:
        with open(path, "rb") as f:
            head = f.read(64).lstrip(b"\xef\xbb\xbf \t\r\n")
    except OSError:  # unreadable: nothing we could tell
        return False
    return head.upper().startswith(b"HIERARCHY")


def _feet_problem(clip) -> str | None:
    """Why ``clip`` has no feet to repair, or None when it has two legs."""
    from ..core.motion.roles import FeetError, find_feet

    try:
        find_feet(clip)
    except FeetError as exc:
        return exc.reason
    return None


def _rectify_available() -> bool:
    try:
        from ..core.feet.rectify import solve_rectify  # noqa: F401
    except ImportError:
        return False
    return True

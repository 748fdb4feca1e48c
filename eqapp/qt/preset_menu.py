"""The Presets menu: the built-in presets, the animator's own (read again each time the menu
opens, so a file copied into the folder shows), and saving, opening and removing them.
Applying one is the window's (:meth:`MainWindow.apply_preset` asks replace or merge)."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtGui import QAction
from PySide6.QtWidgets import QInputDialog, QMenu

from ..core.document.presets import load_preset
from . import file_dialogs
from .presets import (
    Preset,
    builtin_presets,
    preset_path,
    preset_summary,
    save_user_preset,
    user_presets,
    user_presets_folder,
)

PRESET_FILTER = "eqapp preset (*.json);;All files (*)"


class PresetMenu:
    def __init__(self, window, menu: QMenu):
        self.window, self.menu = window, menu
        menu.setToolTipsVisible(True)
        self.actions: list[tuple[QAction, Preset]] = []
        for preset in builtin_presets():
            action = self._listed(preset)
            action.setStatusTip(preset.description)
            menu.addAction(action)
        self._builtin_count = len(self.actions)
        menu.addSeparator()  # the animator's own presets come between the two separators
        self._user_separator = menu.addSeparator()
        save = menu.addAction("&Save Gains as Preset…", self.save)
        save.setStatusTip("Keep the gains on screen as a preset of your own, for any rig")
        menu.addAction("&Open Preset File…", self.open)
        self.remove_menu = menu.addMenu("&Remove Saved Preset")
        menu.aboutToShow.connect(self.refresh)

    def _listed(self, preset: Preset) -> QAction:
        action = QAction(preset.name, self.window)
        action.triggered.connect(lambda _=False, pr=preset: self.window.apply_preset(pr))
        self.actions.append((action, preset))
        return action

    def refresh(self) -> None:
        """The saved presets listed again, and each preset's tooltip naming the joints and
        bands it changes on the clip on screen."""
        for action, _preset in self.actions[self._builtin_count :]:
            self.menu.removeAction(action)
            action.deleteLater()
        del self.actions[self._builtin_count :]
        presets, problems = user_presets()
        self.remove_menu.clear()
        self.remove_menu.setEnabled(bool(presets))
        for path, preset in presets:
            self.menu.insertAction(self._user_separator, self._listed(preset))
            remove = self.remove_menu.addAction(preset.name)
            remove.setStatusTip(str(path))
            remove.triggered.connect(lambda _=False, f=path, n=preset.name: self.remove(f, n))
        if problems:
            self.window.statusBar().showMessage(
                f"A saved preset cannot be read: {problems[0]}", 10000
            )
        for action, preset in self.actions:
            action.setToolTip(preset_summary(self.window.session, preset))

    def ask_name(self) -> str:
        """The new preset's name, "" when cancelled (overridden in tests)."""
        name, ok = QInputDialog.getText(self.window, "Save Gains as Preset", "Preset name:")
        return name.strip() if ok else ""

    def save(self) -> None:
        window = self.window
        name = self.ask_name()
        if not name:
            return
        path = preset_path(name)  # two names can make one file name: ask before either
        if path.exists() and not window.confirm(
            "Replace the preset?", f"{path.name} holds a preset already. Replace it?"
        ):
            return
        try:
            preset, path = save_user_preset(window.session, name)
        except (ValueError, OSError) as exc:
            window.show_error("Cannot save the preset", str(exc))
            return
        window.statusBar().showMessage(f"Saved preset {preset.name} to {path}", 8000)

    def open(self) -> None:
        folder = str(user_presets_folder())
        path = file_dialogs.open_path(self.window, "Open preset", folder, PRESET_FILTER)
        self.window._repaint_after_dialog()
        if path:
            self.apply_file(Path(path))

    def apply_file(self, path: Path) -> bool:
        try:
            preset = load_preset(path)
        except ValueError as exc:
            self.window.show_error("Cannot open the preset", str(exc))
            return False
        self.window.apply_preset(preset)
        return True

    def remove(self, path: Path, name: str) -> bool:
        window = self.window
        if not window.confirm(
            "Remove the preset?", f"Remove the saved preset {name} ({path.name})?"
        ):
            return False
        try:
            path.unlink()
        except OSError as exc:
            window.show_error("Cannot remove the preset", f"{path}: {exc.strerror or exc}")
            return False
        window.statusBar().showMessage(f"Removed preset {name}", 5000)
        return True

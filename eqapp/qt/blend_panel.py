"""Multiresolution blending: N clips, one weight per band per clip in [-0.5, 1.5].

The "sum to 1" rule is kept visibly: the last clip's weight follows the others (greyed, not
draggable); a row that does not sum to 1 (from a recipe) shows red until Normalise.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from PySide6.QtWidgets import (
    QComboBox,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from ..core.document import stack
from ..core.document.operations import Blend
from . import file_dialogs
from .bindings import signals_blocked
from .elided import ElidedLabel
from .file_dialogs import BVH_FILTER
from .settle import AfterResult
from .texture_panel import WARPS, clip_label, open_source, warp_choice
from .weight_slider import WeightSlider, hz_label


class QtBlendPanel(QWidget):
    def __init__(self, window, edits, parent: QWidget | None = None):
        super().__init__(parent)
        self.window = window
        self.session = window.session
        self.edits = edits
        self.sliders: dict[tuple[str, int], WeightSlider] = {}
        self._shape: tuple = ()
        self.setToolTip("Blend: the clips mixed band by band; the last clip's weight follows")
        self.add_button = QPushButton("Add Clip…")
        self.add_button.setToolTip("Read another BVH and blend it in (weight 0 to start)")
        self.add_button.clicked.connect(self.open_dialog)
        self.normalise_button = QPushButton("Normalise")
        self.normalise_button.setToolTip("Scale every band's weights to sum to 1")
        self.normalise_button.clicked.connect(self.normalise)
        self.warp_box = QComboBox()
        self.warp_box.addItems(WARPS)
        self.warp_box.setToolTip("How the other clips are put in phase with the first")
        self.warp_box.activated.connect(self._on_warp)
        top = QHBoxLayout()
        top.addWidget(self.add_button)
        top.addWidget(self.normalise_button)
        top.addWidget(QLabel("Warp"))
        top.addWidget(self.warp_box)
        self.grid = QGridLayout()
        self.grid.setHorizontalSpacing(6)
        self.grid.setVerticalSpacing(2)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addLayout(top)
        layout.addLayout(self.grid)
        layout.addStretch(1)
        self.session.decomposition_changed.connect(self.refresh)
        self.session.operations_changed.connect(AfterResult(self.session, self.refresh, self))

    @property
    def op(self) -> Blend | None:
        op = self.edits.op
        return op if isinstance(op, Blend) else None

    # -- showing ------------------------------------------------------------------------------

    def _rebuild(self, op: Blend, bands) -> None:
        while self.grid.count():
            item = self.grid.takeAt(0)
            if item.widget() is not None:
                item.widget().deleteLater()
        self.sliders = {}
        eq = self.session.equalizer
        last = len(op.clips) - 1
        for k, name in enumerate(op.clips):
            title = ElidedLabel(clip_label(name), " (follows)" if k == last else "", bold=True)
            self.grid.addWidget(title, 0, k + 1)
        for row, band in enumerate(bands, 1):
            self.grid.addWidget(QLabel(hz_label(band, eq.band_hz[band])), row, 0)
            for k in range(len(op.clips)):
                slider = WeightSlider("", f"{band}: weight of {clip_label(op.clips[k])}")
                slider.setEnabled(k != last or last == 0)
                slider.drag_started.connect(self.edits.begin)
                slider.weight_dragged.connect(lambda w, b=band, c=k: self._drag(b, c, w))
                slider.drag_finished.connect(lambda b=band: self.edits.end(f"Blend {b}"))
                slider.weight_set.connect(lambda w, b=band, c=k: self._set(b, c, w))
                self.grid.addWidget(slider, row, k + 1)
                self.sliders[band, k] = slider
        self._shape = (op.clips, tuple(bands))

    def refresh(self) -> None:
        op, eq = self.op, self.session.equalizer
        if op is None or eq is None:
            return
        if self._shape != (op.clips, tuple(eq.bands)):
            self._rebuild(op, eq.bands)
        with signals_blocked(self.warp_box):
            self.warp_box.setCurrentText(warp_choice(op.warp))
        for band in eq.bands:
            row, valid = op.row(band), op.row_valid(band)
            for k, weight in enumerate(row):
                self.sliders[band, k].set_weight(weight, valid)
        self.normalise_button.setEnabled(not all(op.row_valid(b) for b in eq.bands))

    # -- editing ------------------------------------------------------------------------------

    def _drag(self, band: str, clip: int, weight: float) -> None:
        if self.op is not None:
            self.edits.drag(self.op.with_weight(band, clip, weight))

    def _set(self, band: str, clip: int, weight: float) -> None:
        if self.op is not None:
            self.edits.set(self.op.with_weight(band, clip, weight), f"Blend {band}")

    def normalise(self) -> None:
        op = self.op
        if op is None:
            return
        for band in self.session.bands:
            if not op.row_valid(band):
                op = op.normalised(band)
        self.edits.set(op, "Normalise blend weights")

    def _on_warp(self, index: int) -> None:
        op, choice = self.op, WARPS[index]
        if op is None or choice == warp_choice(op.warp):
            return
        if choice == "pins":
            pins = getattr(self.window, "warp_pins", None)
            if pins is not None:
                pins.edit()
            return
        self.edits.set(replace(op, warp=None if choice == "none" else "auto"), f"Warp {choice}")

    def open_dialog(self) -> None:
        path = file_dialogs.open_path(
            self, "Add a clip to the blend", self.window._last_folder(), BVH_FILTER
        )
        if path:
            self.add_clip(Path(path))

    def add_clip(self, path: Path) -> None:
        """Read ``path`` off the UI thread and add it to this blend."""

        def use(after, op, source):
            after = stack.with_replaced(after, after.active, op.with_clip(source.name))
            return after, f"Blend in {source.name}"

        open_source(self, path, use)

"""Style texturing: the texture clip, the joints, one weight per band (in Hz) and the warp."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from PySide6.QtWidgets import (
    QComboBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from ..core.document import stack
from ..core.document.operations import BASE, Texture
from ..core.edit.matching import joint_matches
from ..core.motion.info import calibration_jump
from . import file_dialogs
from .bindings import signals_blocked
from .elided import ElidedLabel
from .file_dialogs import BVH_FILTER
from .settle import AfterResult
from .weight_slider import WeightSlider, align_labels, hz_label

WARPS = ("none", "auto", "pins")


def warp_choice(warp) -> str:
    return "none" if warp is None else "auto" if warp == "auto" else "pins"


def clip_label(name: str) -> str:
    return "this clip" if name == BASE else name


class QtTexturePanel(QWidget):
    """Edits the active texture operation (through ``edits``, one undo step per change)."""

    def __init__(self, window, edits, parent: QWidget | None = None):
        super().__init__(parent)
        self.window = window
        self.session = window.session
        self.edits = edits
        self.sliders: dict[str, WeightSlider] = {}
        self.clip_box = QComboBox()
        self.clip_box.setToolTip("The clip whose details are put onto this one")
        self.clip_box.activated.connect(self._on_clip)
        self.open_button = QPushButton("Open…")
        self.open_button.setToolTip("Read another BVH as the texture clip")
        self.open_button.clicked.connect(self.open_dialog)
        clip_row = QHBoxLayout()
        clip_row.addWidget(self.clip_box, 1)
        clip_row.addWidget(self.open_button)
        self.warp_box = QComboBox()
        self.warp_box.addItems(WARPS)
        self.warp_box.setToolTip(
            "none: clips already in phase; auto: dynamic time warping; pins: your pairs"
        )
        self.warp_box.activated.connect(self._on_warp)
        clip_row.addWidget(QLabel("Warp"))
        clip_row.addWidget(self.warp_box)
        self.joints_label = ElidedLabel()
        self.joints_button = QPushButton("Use Selected")
        self.joints_button.setToolTip("Texture the joints selected in the tree or the 3D view")
        self.joints_button.clicked.connect(self.use_selection)
        joints_row = QHBoxLayout()
        joints_row.addWidget(self.joints_label, 1)
        joints_row.addWidget(self.joints_button)
        # One row each, the weights right under them: at 1024x700 the panel has ~180 px.
        form = QFormLayout()
        form.addRow("Texture", clip_row)
        form.addRow("Joints", joints_row)
        self.bands = QVBoxLayout()
        self.bands.setSpacing(2)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.setToolTip("Style texturing: the texture clip's details, band by band, on the joints")
        layout.addLayout(form)
        layout.addLayout(self.bands)
        layout.addStretch(1)
        self.session.decomposition_changed.connect(self._rebuild)
        self.session.operations_changed.connect(AfterResult(self.session, self.refresh, self))
        self._rebuild()

    @property
    def op(self) -> Texture | None:
        op = self.edits.op
        return op if isinstance(op, Texture) else None

    # -- showing ------------------------------------------------------------------------------

    def _rebuild(self) -> None:
        for slider in self.sliders.values():
            self.bands.removeWidget(slider)
            slider.deleteLater()
        self.sliders = {}
        eq = self.session.equalizer
        for band in [] if eq is None else eq.bands:
            label = hz_label(band, eq.band_hz[band])
            slider = WeightSlider(label, f"{band}: 0 keeps this clip's, 1 takes the texture's")
            slider.drag_started.connect(self.edits.begin)
            slider.weight_dragged.connect(lambda w, b=band: self._drag(b, w))
            slider.drag_finished.connect(lambda b=band: self.edits.end(f"Texture {b}"))
            slider.weight_set.connect(lambda w, b=band: self._set(b, w))
            self.bands.addWidget(slider)
            self.sliders[band] = slider
        align_labels(self.sliders.values())
        self.refresh()

    def refresh(self) -> None:
        op = self.op
        if op is None:
            return
        with signals_blocked(self.clip_box, self.warp_box):
            self.clip_box.clear()
            names = [BASE, *(s.name for s in self.session.state.sources)]
            for name in names:
                self.clip_box.addItem(clip_label(name), name)
            self.clip_box.setCurrentIndex(names.index(op.texture) if op.texture in names else 0)
            # the box is narrow: the whole name on hover
            self.clip_box.setToolTip(
                f"{self.clip_box.currentText()}: the clip whose details are put onto this one"
            )
            self.warp_box.setCurrentText(warp_choice(op.warp))
        self._show_joints(op.joints)
        for band, slider in self.sliders.items():
            slider.set_weight(op.weight(band))

    def _show_joints(self, joints: tuple[str, ...]) -> None:
        """One line, elided to the room there is; every name in the tooltip."""
        if not joints:
            tip = "Select joints in the tree or the 3D view, then use them"
            self.joints_label.set_full_text("none yet", tip=tip)
        else:
            text = f"{len(joints)}: {', '.join(joints)}"
            self.joints_label.set_full_text(text, tip="\n".join(joints))

    # -- editing ------------------------------------------------------------------------------

    def _drag(self, band: str, weight: float) -> None:
        if self.op is not None:
            self.edits.drag(self.op.with_weight(band, weight))

    def _set(self, band: str, weight: float) -> None:
        if self.op is not None:
            self.edits.set(self.op.with_weight(band, weight), f"Texture {band} {weight:.2f}")

    def _on_clip(self, index: int) -> None:
        name = self.clip_box.itemData(index)
        if self.op is not None and name != self.op.texture:
            self.edits.set(replace(self.op, texture=name), f"Texture from {clip_label(name)}")

    def _on_warp(self, index: int) -> None:
        choice = WARPS[index]
        op = self.op
        if op is None or choice == warp_choice(op.warp):
            return
        if choice == "pins":
            pins = getattr(self.window, "warp_pins", None)
            if pins is not None:
                pins.edit()  # the pins editor fills them (Suggest runs DTW)
            return
        self.edits.set(replace(op, warp=None if choice == "none" else "auto"), f"Warp {choice}")

    def use_selection(self) -> None:
        op = self.op
        if op is None:
            return
        base = self.session.clip
        # the texture clip supplies a joint the same name or role has there: another rig's
        # names differ (CC_Base_L_Thigh is lThigh on Daz), so its names alone find none
        matches = joint_matches(base, self._clip(op.texture))
        index = {n: j for j, n in enumerate(base.skeleton.names)}
        selected = [n for n in self.session.selection if n in index]
        joints = tuple(n for n in selected if index[n] in matches)
        self.edits.set(replace(op, joints=joints), f"Texture {len(joints)} joints")
        if len(joints) < len(selected):
            lacking = len(selected) - len(joints)
            self.window.statusBar().showMessage(
                f"{clip_label(op.texture)} has no joint matching {lacking} of the selected "
                "joints (by name or role): they keep their own motion",
                8000,
            )

    def _clip(self, name: str):
        sources = stack.sources_of(self.session.state)
        return self.session.clip if name == BASE else sources[name]

    def open_dialog(self) -> None:
        path = file_dialogs.open_path(
            self, "Open texture clip", self.window._last_folder(), BVH_FILTER
        )
        if path:
            self.open_clip(Path(path))

    def open_clip(self, path: Path) -> None:
        """Read ``path`` off the UI thread and make it this operation's texture clip."""

        def use(after, op, source):
            after = stack.with_replaced(after, after.active, replace(op, texture=source.name))
            return after, f"Texture from {source.name}"

        open_source(self, path, use)


def open_source(panel, path: Path, use) -> None:
    """Read ``path`` off the UI thread as a source clip of the stack, then push
    ``use(state with the source, the panel's operation, source)`` → (state, undo label) as
    one undo step (nothing when the panel's operation is gone meanwhile)."""
    state = panel.session.state

    def opened(source) -> None:
        op = panel.op
        if op is None:
            return
        after, label = use(stack.with_source(panel.session.state, source), op, source)
        panel.edits.push(after, label)
        if calibration_jump(source.motion) is not None:
            _trim_calibration_frame(panel, source)

    panel.window.loader.start(
        f"Opening {Path(path).name}…",
        lambda: stack.load_source(state, path),
        opened,
        lambda exc: panel.window.show_error("Cannot open the clip", str(exc).splitlines()[0]),
    )


def _trim_calibration_frame(panel, source) -> None:
    """Drop a source's calibration T-pose frame 0 as an undo step of its own: its jump into
    the first real pose is all detail bands, so a texture or blend took it onto frame 0.
    Recorded as the file's frames, as the opened clip's trim is."""
    motion = source.motion
    trimmed = replace(
        source, motion=motion.with_channels(motion.channels[1:]), frames=(1, motion.n_frames - 1)
    )
    panel.edits.push(stack.with_source(panel.session.state, trimmed), f"Trim {source.name}")
    panel.window.statusBar().showMessage(
        f"{source.name}: frame 0 was a calibration T-pose and is trimmed (Undo keeps it)", 8000
    )

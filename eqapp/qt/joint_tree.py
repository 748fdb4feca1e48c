"""The joint tree: the skeleton's hierarchy, multi-select, group buttons, a left/right link."""

from __future__ import annotations

from PySide6.QtCore import QSize, Qt
from PySide6.QtWidgets import (
    QAbstractItemView,
    QCheckBox,
    QGridLayout,
    QHeaderView,
    QLineEdit,
    QPushButton,
    QSizePolicy,
    QTreeWidget,
    QTreeWidgetItem,
    QVBoxLayout,
    QWidget,
)

from ..core.document.session import ROOT_TRAVEL, Session
from .names import shown_names

GROUP_BUTTONS = (
    ("All", "all"),
    ("Legs", "legs"),
    ("Arms", "arms"),
    ("Spine", "spine"),
    ("L leg", "left leg"),
    ("R leg", "right leg"),
    ("L arm", "left arm"),
    ("R arm", "right arm"),
)


class QtJointTree(QWidget):
    def __init__(self, session: Session, parent: QWidget | None = None):
        super().__init__(parent)
        self.session = session
        self.items: dict[str, QTreeWidgetItem] = {}
        self.root_item: QTreeWidgetItem | None = None
        self._syncing = False
        self.tree = QTreeWidget()
        self.tree.setHeaderHidden(True)
        # Deep names (Perception Neuron's fingers) scroll sideways instead of being cut.
        self.tree.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAsNeeded)
        self.tree.header().setSectionResizeMode(0, QHeaderView.ResizeMode.ResizeToContents)
        self.tree.header().setStretchLastSection(False)
        self.tree.setIndentation(12)
        self.filter = QLineEdit()
        self.filter.setPlaceholderText("Filter joints…")
        self.filter.setClearButtonEnabled(True)
        self.filter.setToolTip("Show only joints whose name contains this text")
        self.filter.textChanged.connect(self.apply_filter)
        self.tree.setSelectionMode(QAbstractItemView.SelectionMode.ExtendedSelection)
        self.tree.itemSelectionChanged.connect(self._on_tree_selection)
        self.mirror = QCheckBox("Link left/right")
        self.mirror.setToolTip("Selecting a joint also selects its mirror on the other side")
        self.mirror.setChecked(True)
        grid = QGridLayout()
        grid.setSpacing(2)
        self.group_buttons: dict[str, QPushButton] = {}
        for k, (label, key) in enumerate(GROUP_BUTTONS):
            button = QPushButton(label)
            button.setToolTip(f"Select the {key} joints")
            button.setMinimumWidth(30)
            button.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Fixed)
            button.clicked.connect(lambda _=False, key=key: self.select_group(key))
            grid.addWidget(button, k // 4, k % 4)
            self.group_buttons[key] = button
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addLayout(grid)
        layout.addWidget(self.mirror)
        layout.addWidget(self.filter)
        layout.addWidget(self.tree, 1)
        self.placeholder = QPushButton("Open a clip…  (Ctrl+O)")
        self.placeholder.setToolTip("Open a BVH clip, or drop one on the window")
        # the tree's room while it is hidden (no clip yet: a long one takes seconds to open):
        # else the buttons and the filter spread down the whole panel
        layout.addWidget(self.placeholder, 1, Qt.AlignmentFlag.AlignVCenter)
        self._groups: dict[str, list[str]] = {}
        session.clip_changed.connect(self._rebuild)
        session.selection_changed.connect(self._show_selection)
        self._rebuild()

    def sizeHint(self) -> QSize:
        return QSize(210, 400)

    def minimumSizeHint(self) -> QSize:
        return QSize(150, 200)

    def apply_filter(self, text: str) -> None:
        """Hide joints whose name lacks ``text`` (case-insensitive); a match's ancestors stay
        shown so the hierarchy still reads."""
        needle = text.strip().lower()
        for item in self.items.values():
            item.setHidden(bool(needle))
        for name, item in self.items.items():
            if needle in name.lower():  # the name shown is a part of it
                while item is not None:
                    item.setHidden(False)
                    item = item.parent()

    def _rebuild(self) -> None:
        self.tree.clear()
        self.items = {}
        self.root_item = None
        clip = self.session.clip
        self.placeholder.setVisible(clip is None)
        self.tree.setVisible(clip is not None)
        if clip is None:
            return
        self.root_item = QTreeWidgetItem([ROOT_TRAVEL])
        self.root_item.setToolTip(0, "The root's translation: height and travel")
        self.tree.addTopLevelItem(self.root_item)
        sk = clip.skeleton
        short = shown_names(sk.names)
        for j, name in enumerate(sk.names):
            item = QTreeWidgetItem([short[name]])
            item.setData(0, Qt.ItemDataRole.UserRole, name)
            parent = sk.parents[j]
            # a finger ten joints deep is cut at the panel's edge: its whole name and chain
            chain = [sk.names[k] for k in reversed([j, *sk.ancestors(j)])]
            item.setToolTip(0, f"{name}\n{' › '.join(chain)}")
            if parent < 0:
                self.tree.addTopLevelItem(item)
            else:
                self.items[sk.names[parent]].addChild(item)
            self.items[name] = item
        self.tree.expandAll()
        self.apply_filter(self.filter.text())
        self._groups = _groups(clip)  # the clip: its motion finds unnamed legs
        for key, button in self.group_buttons.items():
            button.setEnabled(bool(self._groups.get(key)))

    def select_group(self, key: str) -> None:
        self.session.set_selection(self._groups.get(key, []))

    def linked(self, names: list[str]) -> list[str]:
        """``names`` and, with "Link left/right" on, their mirrors."""
        if self.mirror.isChecked() and self.session.clip is not None:
            return _with_mirrors(self.session.clip.skeleton, names)
        return list(names)

    def _on_tree_selection(self) -> None:
        if self._syncing:
            return
        items = self.tree.selectedItems()
        names = [it.data(0, Qt.ItemDataRole.UserRole) for it in items if it is not self.root_item]
        names = self.linked(names)
        ordered = [n for n in self.items if n in set(names)]
        self.session.set_selection(ordered, root_travel=self.root_item in items)

    def _show_selection(self) -> None:
        self._syncing = True
        try:
            selected = set(self.session.selection)
            for name, item in self.items.items():
                item.setSelected(name in selected)
            if self.root_item is not None:
                self.root_item.setSelected(self.session.selected.root_travel)
            first = next((self.items[n] for n in self.session.selection if n in self.items), None)
            if first is not None:
                self.tree.scrollToItem(first)
        finally:
            self._syncing = False


def _groups(clip) -> dict[str, list[str]]:
    from ..core.motion.roles import joint_groups

    return joint_groups(clip)


def _with_mirrors(skeleton, names: list[str]) -> list[str]:
    from ..core.motion.roles import mirror_joint

    out = list(names)
    for name in names:
        twin = mirror_joint(skeleton, name)
        if twin and twin not in out:
            out.append(twin)
    return out

"""The timeline's library panel: where the muscles come from and which are shown."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import Qt
from PySide6.QtGui import QBrush, QColor
from PySide6.QtWidgets import QGroupBox, QHBoxLayout, QLabel, QListWidget, QListWidgetItem, QPushButton, QVBoxLayout


class LibraryPanel(QGroupBox):
    """The library's folder, its muscles with check boxes and its broken files with their errors."""

    def __init__(self, parent=None):
        super().__init__("Library", parent)
        self.library_label = QLabel("(no library)", self)
        self.library_label.setWordWrap(True)
        self.study_button = QPushButton("Study library", self)
        self.open_button = QPushButton("Open folder...", self)
        self.synthetic_button = QPushButton("Make synthetic library (31 muscles)", self)
        self.muscle_list = QListWidget(self)
        self.all_button = QPushButton("All", self)
        self.none_button = QPushButton("None", self)
        self.broken_label = QLabel(self)
        self.broken_label.setWordWrap(True)
        self.broken_label.setStyleSheet("color: #c03030;")

        lib = QVBoxLayout(self)
        lib.addWidget(self.library_label)
        row = QHBoxLayout()
        row.addWidget(self.study_button)
        row.addWidget(self.open_button)
        lib.addLayout(row)
        lib.addWidget(self.synthetic_button)
        lib.addWidget(self.muscle_list, 1)
        row = QHBoxLayout()
        row.addWidget(self.all_button)
        row.addWidget(self.none_button)
        lib.addLayout(row)
        lib.addWidget(self.broken_label)

    def show_library(self, path: Path, muscles, broken) -> None:
        """List ``muscles`` (all checked, the first current) and the ``broken`` files' errors."""
        self.library_label.setText(f"{path}\n{len(muscles)} muscles" + (f", {len(broken)} broken" if broken else ""))
        self.broken_label.setText("\n".join(f"broken: {e}" for e in broken))
        self.muscle_list.blockSignals(True)
        self.muscle_list.clear()
        for m in muscles:
            item = QListWidgetItem(m.name)
            item.setFlags(item.flags() | Qt.ItemFlag.ItemIsUserCheckable)
            item.setCheckState(Qt.CheckState.Checked)
            self.muscle_list.addItem(item)
        for e in broken:
            item = QListWidgetItem(f"{Path(e.path).name}  (broken)")
            item.setFlags(Qt.ItemFlag.ItemIsEnabled)
            item.setForeground(QBrush(QColor(200, 50, 50)))
            item.setToolTip(str(e))
            self.muscle_list.addItem(item)
        if muscles:
            self.muscle_list.setCurrentRow(0)
        self.muscle_list.blockSignals(False)

    def _muscle_items(self):
        for k in range(self.muscle_list.count()):
            item = self.muscle_list.item(k)
            if item.flags() & Qt.ItemFlag.ItemIsUserCheckable:
                yield item

    def checked(self) -> list[str]:
        """The names of the checked muscles, in list order."""
        return [item.text() for item in self._muscle_items() if item.checkState() == Qt.CheckState.Checked]

    def set_checked(self, names) -> None:
        """Check exactly ``names`` without emitting ``itemChanged``."""
        wanted = set(names)
        self.muscle_list.blockSignals(True)
        for item in self._muscle_items():
            item.setCheckState(Qt.CheckState.Checked if item.text() in wanted else Qt.CheckState.Unchecked)
        self.muscle_list.blockSignals(False)

    def set_all_checked(self, checked: bool) -> None:
        """Check or uncheck every muscle without emitting ``itemChanged``."""
        self.set_checked([item.text() for item in self._muscle_items()] if checked else [])

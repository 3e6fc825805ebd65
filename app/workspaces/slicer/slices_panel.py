"""The slicer's Slices tab: the plane and slice buttons, the slices' table and their areas."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QAbstractItemView,
    QComboBox,
    QDoubleSpinBox,
    QGridLayout,
    QHeaderView,
    QLabel,
    QProgressBar,
    QPushButton,
    QSpinBox,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from widgets.area_plot import AreaPlot

#: Choices of the first centreline's direction for Auto-slice: (label, axis).
AUTO_SLICE_AXES = (
    ("runs along z (limb)", (0.0, 0.0, 1.0)),
    ("principal axis", None),
    ("runs along x", (1.0, 0.0, 0.0)),
    ("runs along y", (0.0, 1.0, 0.0)),
)
#: The table's column of the editable tendon fraction.
TENDON_COLUMN = 4


class SlicesPanel(QWidget):
    """Add, move, delete, step, auto-slice, reverse, tendon and export buttons over the slices' table and plot."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.add_button = QPushButton("Add slice (A)", self)
        self.move_button = QPushButton("Move selected here (M)", self)
        self.delete_button = QPushButton("Delete (Del)", self)
        self.snap_button = QPushButton("Snap ⟂ line (P)", self)
        self.back_button = QPushButton("◀ Step (Shift+N)", self)
        self.forward_button = QPushButton("Step ▶ (N)", self)
        self.step_spin = QDoubleSpinBox(self)
        self.step_spin.setRange(0.1, 200.0)
        self.step_spin.setDecimals(1)
        self.step_spin.setSuffix(" mm")
        self.step_spin.setValue(5.0)
        self.auto_spin = QSpinBox(self)
        self.auto_spin.setRange(2, 200)
        self.auto_spin.setValue(12)
        self.auto_button = QPushButton("Auto-slice N", self)
        self.axis_combo = QComboBox(self)
        for text, axis in AUTO_SLICE_AXES:
            self.axis_combo.addItem(text, axis)
        self.axis_combo.setToolTip(
            "The direction the muscle runs across, for the first centreline: the stack's "
            "z axis suits limb muscles; the principal axis, muscles that run across the slices"
        )
        self.reverse_button = QPushButton("Swap origin / insertion", self)
        self.tendon_button = QPushButton("Tendon from outlines", self)
        self.export_button = QPushButton("Export .points", self)
        self.progress = QProgressBar(self)
        self.progress.setRange(0, 0)
        self.progress.setVisible(False)

        self.table = QTableWidget(0, 5, self)
        self.table.setHorizontalHeaderLabels(["#", "position (mm)", "area (mm²)", "points", "tendon"])
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        self.table.verticalHeader().setVisible(False)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.area_plot = AreaPlot(self)

        grid = QGridLayout()
        grid.addWidget(self.add_button, 0, 0)
        grid.addWidget(self.move_button, 0, 1)
        grid.addWidget(self.delete_button, 0, 2)
        grid.addWidget(self.snap_button, 1, 0)
        grid.addWidget(self.back_button, 1, 1)
        grid.addWidget(self.forward_button, 1, 2)
        grid.addWidget(QLabel("step", self), 2, 0, Qt.AlignmentFlag.AlignRight)
        grid.addWidget(self.step_spin, 2, 1)
        grid.addWidget(self.axis_combo, 2, 2)
        grid.addWidget(self.auto_spin, 3, 0)
        grid.addWidget(self.auto_button, 3, 1)
        grid.addWidget(self.reverse_button, 3, 2)
        grid.addWidget(self.tendon_button, 4, 0)
        grid.addWidget(self.export_button, 4, 1, 1, 2)
        layout = QVBoxLayout(self)
        layout.addLayout(grid)
        layout.addWidget(self.progress)
        layout.addWidget(self.table, 2)
        layout.addWidget(self.area_plot, 1)

    def fill_table(self, slices, positions) -> None:
        """One row per slice: number, position along the line, area, points and the editable tendon fraction."""
        self.table.setRowCount(len(slices))
        for row, (s, pos) in enumerate(zip(slices, positions)):
            values = (str(row + 1), f"{pos:.1f}", f"{s.cut.area_mm2:.1f}", str(len(s.points)), f"{s.tendon:.3f}")
            for col, text in enumerate(values):
                item = QTableWidgetItem(text)
                item.setTextAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
                flags = Qt.ItemFlag.ItemIsSelectable | Qt.ItemFlag.ItemIsEnabled
                if col == TENDON_COLUMN:
                    flags |= Qt.ItemFlag.ItemIsEditable
                    item.setToolTip("tendon fraction: 0 all muscle, 1 all tendon (double-click to edit)")
                item.setFlags(flags)
                self.table.setItem(row, col, item)

    def selected_index(self) -> int | None:
        """The selected slice's row, or None."""
        rows = self.table.selectionModel().selectedRows()
        return rows[0].row() if rows else None

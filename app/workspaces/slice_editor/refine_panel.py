"""The slice editor's Step 3 page: refinement settings, the tendon lightness
tool, what this slice's outline is, and the last propagation's report."""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QBrush
from PySide6.QtWidgets import (
    QAbstractItemView,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPushButton,
    QSlider,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from app.workspaces.slice_editor.messages import one_based_message
from pipeline.outline.tendon import TENDON_LIGHTNESS
from widgets.outline_items import STATUS_COLOURS


class TendonBox(QGroupBox):
    """The lightness above which pixels of the outline are marked as tendon."""

    def __init__(self, parent=None):
        super().__init__("Tendon", parent)
        rows = QFormLayout(self)
        self.tendon_lightness = QSlider(Qt.Orientation.Horizontal, self)
        self.tendon_lightness.setRange(5, 95)
        self.tendon_lightness.setValue(round(TENDON_LIGHTNESS))
        self.tendon_lightness_label = QLabel(self)
        self.tendon_lightness_label.setMinimumWidth(48)
        self.tendon_lightness.valueChanged.connect(lambda v: self.tendon_lightness_label.setText(f"L* ≥ {v}"))
        self.tendon_lightness_label.setText(f"L* ≥ {self.tendon_lightness.value()}")
        slider_row = QHBoxLayout()
        slider_row.addWidget(self.tendon_lightness, 1)
        slider_row.addWidget(self.tendon_lightness_label)
        self.tendon_lightness_button = QPushButton("Mark tendon by lightness", self)
        self.tendon_lightness_button.setToolTip(
            "Mark as tendon the pixels inside this slice's outline at least "
            "as light as the slider (CIE L*); lasso with T to adjust"
        )
        rows.addRow("Lightness", slider_row)
        rows.addRow(self.tendon_lightness_button)


class ReportBox(QGroupBox):
    """The per-slice reports of the last propagation or interpolation; a double click goes to the slice."""

    #: A report's row was double-clicked: its 0-based slice.
    sliceActivated = Signal(int)

    def __init__(self, parent=None):
        super().__init__("Last propagation / interpolation", parent)
        rows = QVBoxLayout(self)
        self.report_title = QLabel("nothing run yet", self)
        self.report_table = QTableWidget(0, 4, self)
        self.report_table.setHorizontalHeaderLabels(["Slice", "Status", "Area mm²", "Message"])
        self.report_table.verticalHeader().setVisible(False)
        self.report_table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.report_table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        header = self.report_table.horizontalHeader()
        for col in range(3):
            header.setSectionResizeMode(col, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(3, QHeaderView.ResizeMode.Stretch)
        self.report_table.setMinimumHeight(140)
        self.report_table.cellDoubleClicked.connect(self._on_double_clicked)
        rows.addWidget(self.report_title)
        rows.addWidget(self.report_table)

    def show_reports(self, title: str, reports: list[dict]) -> None:
        """List a propagation's or interpolation's per-slice reports (slice, status, area, message)."""
        self.report_title.setText(title)
        self.report_table.setRowCount(len(reports))
        for row, report in enumerate(reports):
            message = report["message"]
            prefix = f"slice {report['slice']}: "
            if message.startswith(prefix):  # the slice column says it already
                message = message[len(prefix) :]
            message = one_based_message(message)
            values = (str(report["slice"] + 1), report["status"], f"{report['area_mm2']:.1f}", message)
            for col, value in enumerate(values):
                item = QTableWidgetItem(value)
                item.setData(Qt.ItemDataRole.UserRole, int(report["slice"]))
                if col == 1:
                    colour = STATUS_COLOURS.get(report["status"])
                    if colour is not None:
                        item.setForeground(QBrush(colour))
                if col == 3:
                    item.setToolTip(value)
                self.report_table.setItem(row, col, item)

    def _on_double_clicked(self, row: int, col: int) -> None:
        item = self.report_table.item(row, 0)
        if item is not None:
            self.sliceActivated.emit(int(item.data(Qt.ItemDataRole.UserRole)))


class RefinePanel(QWidget):
    """Brush, smoothing and simplification settings, the tendon box, this slice's outline and the reports."""

    def __init__(self, brush_radius: float, parent=None):
        super().__init__(parent)
        form = QFormLayout(self)
        self.smooth_radius = QDoubleSpinBox(self)
        self.smooth_radius.setRange(0.3, 10.0)
        self.smooth_radius.setValue(1.5)
        self.smooth_radius.setSuffix(" px")
        self.simplify_tolerance = QDoubleSpinBox(self)
        self.simplify_tolerance.setRange(0.0, 10.0)
        self.simplify_tolerance.setValue(0.7)
        self.simplify_tolerance.setSuffix(" px")
        self.brush_radius = QDoubleSpinBox(self)
        self.brush_radius.setRange(0.5, 60.0)
        self.brush_radius.setSingleStep(0.5)
        self.brush_radius.setValue(brush_radius)
        self.brush_radius.setSuffix(" px")
        self.brush_radius.setToolTip("Radius of the brush (B paints, Shift+B erases)")
        self.outline_info = QLabel(self)
        self.outline_info.setWordWrap(True)
        legend = QLabel(
            " ".join(f"<span style='color:{c.name()}'>■</span> {s}" for s, c in STATUS_COLOURS.items() if s != "truth"),
            self,
        )
        hint = QLabel(
            "Vertices (V): drag a handle, double-click an edge to insert, Ctrl+click to delete. "
            "Lasso (L, Shift+L): draw around an area. Brush (B, Shift+B): paint or erase along "
            "the stroke. Cut (C): draw across the join; the seed's side is kept (without a seed "
            "on this slice, click the side to keep). Tendon (T): draw around the tendon part. "
            "] and [ propagate, I interpolates.",
            self,
        )
        hint.setWordWrap(True)
        self.tendon_box = TendonBox(self)
        self.report_box = ReportBox(self)
        form.addRow(hint)
        form.addRow("Brush radius", self.brush_radius)
        form.addRow("Smoothing", self.smooth_radius)
        form.addRow("Simplify tolerance", self.simplify_tolerance)
        form.addRow(self.tendon_box)
        form.addRow("This slice", self.outline_info)
        form.addRow("Status", legend)
        form.addRow(self.report_box)

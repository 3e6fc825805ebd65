"""The timeline's trajectory panel: the form of a SPEC 11 trajectory and whom it is for."""

from __future__ import annotations

from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QPushButton,
)

from pipeline.errors import MuscleBenchError

ALL_MUSCLES = "All muscles"


def _spec_floats(text: str, count: int, what: str) -> str:
    parts = [p for p in text.replace(" ", "").split(",") if p]
    if len(parts) != count:
        raise MuscleBenchError(f"trajectory: expected {what} as {count} comma-separated numbers, got {text!r}")
    return ",".join(parts)


class TrajectoryPanel(QGroupBox):
    """Stretch, flex or keyframe-CSV trajectory, for all muscles or one."""

    def __init__(self, parent=None):
        super().__init__("Trajectory", parent)
        self.target_box = QComboBox(self)
        self.kind_box = QComboBox(self)
        self.kind_box.addItems(["stretch", "flex", "keyframe CSV"])
        self.stretch_a = QDoubleSpinBox(self)
        self.stretch_b = QDoubleSpinBox(self)
        for spin, value in ((self.stretch_a, 1.0), (self.stretch_b, 0.75)):
            spin.setRange(0.05, 5.0)
            spin.setSingleStep(0.05)
            spin.setDecimals(3)
            spin.setValue(value)
        self.pivot_edit = QLineEdit("0,0,0", self)
        self.axis_edit = QLineEdit("1,0,0", self)
        self.degrees_spin = QDoubleSpinBox(self)
        self.degrees_spin.setRange(-360.0, 360.0)
        self.degrees_spin.setValue(60.0)
        self.csv_edit = QLineEdit(self)
        self.csv_button = QPushButton("...", self)
        self.apply_button = QPushButton("Apply trajectory", self)
        self.edit_keys_button = QPushButton("Edit keyframes", self)
        self.trajectory_label = QLabel(self)
        self.trajectory_label.setWordWrap(True)
        tf = QFormLayout(self)
        tf.addRow("For", self.target_box)
        tf.addRow("Kind", self.kind_box)
        tf.addRow("Stretch A", self.stretch_a)
        tf.addRow("Stretch B", self.stretch_b)
        tf.addRow("Pivot (mm)", self.pivot_edit)
        tf.addRow("Axis", self.axis_edit)
        tf.addRow("Angle (deg)", self.degrees_spin)
        csv_row = QHBoxLayout()
        csv_row.addWidget(self.csv_edit, 1)
        csv_row.addWidget(self.csv_button)
        tf.addRow("CSV", csv_row)
        row = QHBoxLayout()
        row.addWidget(self.apply_button)
        row.addWidget(self.edit_keys_button)
        tf.addRow(row)
        tf.addRow(self.trajectory_label)
        self.kind_box.currentIndexChanged.connect(self._on_kind_changed)
        self._on_kind_changed()

    def _on_kind_changed(self, *_):
        kind = self.kind_box.currentText()
        for w in (self.stretch_a, self.stretch_b):
            w.setEnabled(kind == "stretch")
        for w in (self.pivot_edit, self.axis_edit, self.degrees_spin):
            w.setEnabled(kind == "flex")
        for w in (self.csv_edit, self.csv_button):
            w.setEnabled(kind == "keyframe CSV")

    def set_targets(self, names) -> None:
        """Offer "all muscles" and each of ``names`` as the trajectory's target."""
        self.target_box.blockSignals(True)
        self.target_box.clear()
        self.target_box.addItem(ALL_MUSCLES)
        self.target_box.addItems(list(names))
        self.target_box.blockSignals(False)

    def target(self) -> str | None:
        """The muscle the trajectory is for, None for all."""
        target = self.target_box.currentText()
        return None if target == ALL_MUSCLES else target

    def spec(self) -> str:
        """The SPEC 11 trajectory the form describes."""
        kind = self.kind_box.currentText()
        if kind == "stretch":
            return f"stretch:{self.stretch_a.value():g}:{self.stretch_b.value():g}"
        if kind == "flex":
            pivot = _spec_floats(self.pivot_edit.text(), 3, "the pivot")
            axis = _spec_floats(self.axis_edit.text(), 3, "the axis")
            return f"flex:{pivot}:{axis}:{self.degrees_spin.value():g}"
        path = self.csv_edit.text().strip()
        if not path:
            raise MuscleBenchError("trajectory: expected a keyframe CSV file, got none chosen")
        return path

"""File > New study from import: the form for :func:`pipeline.io.importing.import_study`."""

from __future__ import annotations

from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QLineEdit,
    QPushButton,
    QSpinBox,
    QWidget,
)

from pipeline.io.images import RawLayout
from pipeline.io.importing import ImportParams, import_study
from pipeline.io.study import Study


class ImportDialog(QDialog):
    """Choose the source images, the new study folder and the geometry."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.setWindowTitle("New study from import")
        self.source = QLineEdit(self)
        self.out = QLineEdit(self)
        self.pixel = QDoubleSpinBox(self, decimals=4, minimum=0.001, maximum=100.0, value=0.33, suffix=" mm")
        self.spacing = QDoubleSpinBox(self, decimals=3, minimum=0.001, maximum=100.0, value=1.0, suffix=" mm")
        self.shrink = QCheckBox("keep every 2nd pixel in x and y (as the thesis)", self)
        self.every = QSpinBox(self, minimum=1, maximum=100, value=1)
        self.raw = QComboBox(self)
        self.raw.addItems(["images (PNG, TIFF, JPEG)", "raw RGB, planar", "raw RGB, interleaved"])
        self.raw_width = QSpinBox(self, minimum=1, maximum=100000, value=2048)
        self.raw_height = QSpinBox(self, minimum=1, maximum=100000, value=1216)

        form = QFormLayout(self)
        form.addRow("Source folder or file", self._with_browse(self.source, self._on_browse_source))
        form.addRow("New study folder", self._with_browse(self.out, self._on_browse_out))
        form.addRow("Pixel size", self.pixel)
        form.addRow("Slice spacing", self.spacing)
        form.addRow("Shrink", self.shrink)
        form.addRow("Keep every Nth slice", self.every)
        form.addRow("Source kind", self.raw)
        size = QHBoxLayout()
        size.addWidget(self.raw_width)
        size.addWidget(self.raw_height)
        form.addRow("Raw width x height", size)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel, self)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        form.addRow(buttons)

    def _with_browse(self, edit: QLineEdit, slot) -> QHBoxLayout:
        row = QHBoxLayout()
        row.addWidget(edit, 1)
        button = QPushButton("Browse...", self)
        button.clicked.connect(slot)
        row.addWidget(button)
        return row

    def _on_browse_source(self) -> None:
        path = QFileDialog.getExistingDirectory(self, "Folder of slice images")
        if path:
            self.source.setText(path)

    def _on_browse_out(self) -> None:
        path = QFileDialog.getExistingDirectory(self, "Folder for the new study")
        if path:
            self.out.setText(path)

    def params(self) -> ImportParams:
        raw = None
        if self.raw.currentIndex() > 0:
            raw = RawLayout(self.raw_width.value(), self.raw_height.value(), planar=self.raw.currentIndex() == 1)
        return ImportParams(
            pixel_mm=self.pixel.value(),
            spacing_mm=self.spacing.value(),
            shrink=self.shrink.isChecked(),
            every=self.every.value(),
            raw=raw,
        )

    def run_import(self) -> Study:
        return import_study(self.source.text(), self.out.text(), self.params())

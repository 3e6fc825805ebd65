"""The slice browser: the study's photographs in a real image view, with
slice navigation and what is under the cursor."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import QHBoxLayout, QLabel, QSlider, QVBoxLayout, QWidget

from app.document import StudyDocument
from widgets.slice_view import SliceView


def describe_pixel(study, k: int, col: float, row: float) -> str | None:
    """Status-bar text for image position ``(col, row)`` on slice ``k``, or None outside."""
    c, r = int(np.floor(col)), int(np.floor(row))
    h, w = study.shape
    if not (0 <= c < w and 0 <= r < h):
        return None
    x, y, z = study.pixel_to_world([c], [r], [k])[0]  # the affine maps pixel centres
    rgb = study.image(k)[r, c]
    return f"px ({c}, {r})   mm ({x:.2f}, {y:.2f}, {z:.2f})   RGB ({int(rgb[0])}, {int(rgb[1])}, {int(rgb[2])})"


class SlicesWorkspace(QWidget):
    """Browse the slices: wheel, Page Up/Down or the slider; Ctrl+wheel zooms."""

    title = "Slices"
    statusText = Signal(str)

    def __init__(self, document: StudyDocument, parent: QWidget | None = None):
        super().__init__(parent)
        self.document = document
        study = document.study
        self.view = SliceView(self)
        self.slider = QSlider(Qt.Orientation.Horizontal, self)
        self.slider.setRange(0, study.n_slices - 1)
        self.slider.setPageStep(max(1, study.n_slices // 10))
        self.slice_label = QLabel(self)
        self.slice_label.setMinimumWidth(190)

        bar = QHBoxLayout()
        bar.addWidget(QLabel("Slice", self))
        bar.addWidget(self.slider, 1)
        bar.addWidget(self.slice_label)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(self.view, 1)
        layout.addLayout(bar)

        self.slider.valueChanged.connect(document.set_slice)
        self.view.sliceStepRequested.connect(document.step_slice)
        self.view.cursorMoved.connect(self._on_view_cursor_moved)
        document.sliceChanged.connect(self._on_document_slice_changed)
        self._cursor: tuple[float, float] | None = None
        self._show_slice(document.current_slice)

    def _show_slice(self, k: int) -> None:
        study = self.document.study
        self.view.set_image(study.image(k))
        self.slider.blockSignals(True)
        self.slider.setValue(k)
        self.slider.blockSignals(False)
        self.slice_label.setText(f"{k + 1} / {study.n_slices}   z = {study.z_mm[k]:.1f} mm")
        if self._cursor is not None:
            self._on_view_cursor_moved(*self._cursor)

    def _on_document_slice_changed(self, k: int) -> None:
        self._show_slice(k)

    def _on_view_cursor_moved(self, col: float, row: float) -> None:
        self._cursor = (col, row)
        text = describe_pixel(self.document.study, self.document.current_slice, col, row)
        if text is not None:
            self.statusText.emit(text)

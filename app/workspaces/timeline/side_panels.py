"""The timeline's right-hand tabs: the measure plots, the keyframe editor and the exports."""

from __future__ import annotations

from PySide6.QtWidgets import QHBoxLayout, QLabel, QLineEdit, QProgressBar, QPushButton, QVBoxLayout, QWidget

from app.workspaces.timeline.jobs import default_plotted_slices
from pipeline.errors import MuscleBenchError
from widgets.keyframe_editor import KeyframeEditor
from widgets.measure_plots import MeasurePlots


class PlotsPage(QWidget):
    """The current muscle's measures over the timeline, and which slices' areas are plotted."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.plots = MeasurePlots(self)
        self.slices_edit = QLineEdit(self)
        self.slices_edit.setToolTip("Slices (0 = origin) whose cross-section areas are plotted")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.plots, 1)
        row = QHBoxLayout()
        row.addWidget(QLabel("Area of slices", self))
        row.addWidget(self.slices_edit, 1)
        layout.addLayout(row)

    def slices(self, n_long: int) -> list[int]:
        """Slices whose areas are plotted: the edit's list, else origin, middle and insertion."""
        text = self.slices_edit.text().replace(" ", "")
        if not text:
            return default_plotted_slices(n_long)
        try:
            slices = sorted({int(p) for p in text.split(",") if p})
        except ValueError:
            raise MuscleBenchError(f"plots: expected slice numbers separated by commas, got {text!r}") from None
        bad = [s for s in slices if not 0 <= s < n_long]
        if bad:
            raise MuscleBenchError(f"plots: expected slices in [0, {n_long - 1}], got {bad}")
        return slices


class KeyframesPage(QWidget):
    """The keyframe editor of the current muscle."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.keyframe_editor = KeyframeEditor(self)
        self.keyframe_label = QLabel("Keyframes of: (none)", self)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.keyframe_label)
        layout.addWidget(self.keyframe_editor, 1)


class ExportPage(QWidget):
    """The export buttons, their progress and Cancel."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.png_button = QPushButton("PNG frames...", self)
        self.movie_button = QPushButton("Movie (MP4)...", self)
        self.vtp_button = QPushButton(".vtp series + .pvd...", self)
        self.csv_export_button = QPushButton("Measures CSV...", self)
        self.progress = QProgressBar(self)
        self.progress.setRange(0, 1000)
        self.cancel_button = QPushButton("Cancel", self)
        self.cancel_button.setEnabled(False)
        self.export_label = QLabel(self)
        self.export_label.setWordWrap(True)
        layout = QVBoxLayout(self)
        for w in (
            self.png_button,
            self.movie_button,
            self.vtp_button,
            self.csv_export_button,
            self.progress,
            self.cancel_button,
            self.export_label,
        ):
            layout.addWidget(w)
        layout.addStretch(1)

    @property
    def export_buttons(self) -> tuple[QPushButton, ...]:
        return (self.png_button, self.movie_button, self.vtp_button, self.csv_export_button)

    def set_busy(self, *, ready: bool, busy: bool) -> None:
        """Enable the exports when ``ready`` and none runs; Cancel while one does."""
        for b in self.export_buttons:
            b.setEnabled(ready and not busy)
        self.cancel_button.setEnabled(busy)

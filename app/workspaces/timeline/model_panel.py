"""The timeline's model panel: resolution, mode, frames and the drawn layers."""

from __future__ import annotations

from PySide6.QtWidgets import QCheckBox, QComboBox, QFormLayout, QGroupBox, QSpinBox

from pipeline.playback.scene import PlaybackParams


class ModelPanel(QGroupBox):
    """LATITUDINAL / LONGITUDINAL resolution, thesis or default mode, frames, and the layer check boxes."""

    def __init__(self, parent=None):
        super().__init__("Model", parent)
        self.lat_spin = QSpinBox(self)
        self.long_spin = QSpinBox(self)
        for spin in (self.lat_spin, self.long_spin):
            spin.setRange(3, 80)
            spin.setValue(20)
            spin.setKeyboardTracking(False)
        self.mode_box = QComboBox(self)
        self.mode_box.addItems(["default", "thesis"])
        self.frames_spin = QSpinBox(self)
        self.frames_spin.setRange(2, 5000)
        self.frames_spin.setValue(120)
        self.frames_spin.setKeyboardTracking(False)
        self.wireframe_box = QCheckBox("Wireframe", self)
        self.line_box = QCheckBox("Line of action", self)
        self.line_box.setChecked(True)
        self.paths_box = QCheckBox("Origin / insertion paths", self)
        form = QFormLayout(self)
        form.addRow("LATITUDINAL", self.lat_spin)
        form.addRow("LONGITUDINAL", self.long_spin)
        form.addRow("Mode", self.mode_box)
        form.addRow("Frames", self.frames_spin)
        form.addRow(self.wireframe_box)
        form.addRow(self.line_box)
        form.addRow(self.paths_box)

    def params(self, fps: float) -> PlaybackParams:
        """The playback parameters the panel shows, at ``fps`` frames per second."""
        return PlaybackParams(
            lat=self.lat_spin.value(),
            long=self.long_spin.value(),
            mode=self.mode_box.currentText(),
            frames=self.frames_spin.value(),
            fps=fps,
        )

"""The surface workspace's form: the reconstruction's parameters and presets."""

from __future__ import annotations

import dataclasses

from PySide6.QtWidgets import QComboBox, QDoubleSpinBox, QFormLayout, QGroupBox, QHBoxLayout, QPushButton, QSpinBox

from pipeline.surface.decimation import DECIMATION_METHODS, DecimationParams
from pipeline.surface.extract import SURFACE_METHODS
from pipeline.surface.reconstruct import ReconstructParams
from pipeline.surface.smoothing import SMOOTHING_METHODS
from pipeline.surface.volume import VolumeParams


class ParamsPanel(QGroupBox):
    """Muscle and source choosers, the chain's methods and tolerances, and the two presets."""

    def __init__(self, parent=None):
        super().__init__("Reconstruction", parent)
        self.muscle_combo = QComboBox(self)
        self.source_combo = QComboBox(self)
        self.surface_combo = QComboBox(self)
        self.surface_combo.addItems(SURFACE_METHODS)
        self.interpolation_spin = QSpinBox(self)
        self.interpolation_spin.setRange(1, 9)
        self.interpolation_spin.setSingleStep(2)
        self.interpolation_spin.setToolTip("slices per slice spacing after shape-based interpolation (odd)")
        self.smoothing_combo = QComboBox(self)
        self.smoothing_combo.addItems(SMOOTHING_METHODS)
        self.decimation_combo = QComboBox(self)
        self.decimation_combo.addItems(DECIMATION_METHODS)
        self.high_spin = QDoubleSpinBox(self)
        self.low_spin = QDoubleSpinBox(self)
        for spin in (self.high_spin, self.low_spin):
            spin.setRange(0.01, 5.0)
            spin.setDecimals(2)
            spin.setSingleStep(0.05)
            spin.setSuffix(" mm")
        self.thesis_button = QPushButton("Thesis preset", self)
        self.default_button = QPushButton("Default preset", self)
        form = QFormLayout(self)
        form.addRow("Muscle", self.muscle_combo)
        form.addRow("Source", self.source_combo)
        form.addRow("Surface", self.surface_combo)
        form.addRow("Interpolation", self.interpolation_spin)
        form.addRow("Smoothing", self.smoothing_combo)
        form.addRow("Decimation", self.decimation_combo)
        form.addRow("High tolerance", self.high_spin)
        form.addRow("Low tolerance", self.low_spin)
        presets = QHBoxLayout()
        presets.addWidget(self.default_button)
        presets.addWidget(self.thesis_button)
        form.addRow(presets)
        self.thesis_button.clicked.connect(lambda: self.set_params(ReconstructParams.thesis()))
        self.default_button.clicked.connect(lambda: self.set_params(ReconstructParams()))
        self.set_params(ReconstructParams())

    def params(self) -> ReconstructParams:
        """The form as :class:`ReconstructParams` (raises on a bad combination)."""
        base = ReconstructParams()
        return dataclasses.replace(
            base,
            volume=VolumeParams(margin=base.volume.margin, interpolation=self.interpolation_spin.value()),
            surface=dataclasses.replace(base.surface, method=self.surface_combo.currentText()),
            smoothing=dataclasses.replace(self._smoothing_base, method=self.smoothing_combo.currentText()),
            high=DecimationParams(
                method=self.decimation_combo.currentText(), tolerance_mm=self.high_spin.value(), passes=self._passes
            ),
            low=DecimationParams(
                method=self.decimation_combo.currentText(), tolerance_mm=self.low_spin.value(), passes=self._passes
            ),
        )

    def set_params(self, params: ReconstructParams) -> None:
        """Show ``params`` in the form."""
        self.surface_combo.setCurrentText(params.surface.method)
        self.interpolation_spin.setValue(params.volume.interpolation)
        self.smoothing_combo.setCurrentText(params.smoothing.method)
        self.decimation_combo.setCurrentText(params.low.method)
        self.high_spin.setValue(params.high.tolerance_mm)
        self.low_spin.setValue(params.low.tolerance_mm)
        self._smoothing_base = params.smoothing
        self._passes = params.low.passes

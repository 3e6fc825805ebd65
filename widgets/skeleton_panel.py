"""The skeleton part of the timeline's trajectory panel: the model picker, a
slider per coordinate and the muscle map.

The panel shows a :class:`pipeline.skeleton.model.SkeletonModel` it is
given (:meth:`SkeletonPanel.set_model`); picking a file is asked for with
:attr:`SkeletonPanel.openRequested`, so the owner loads the model (in a
worker) and reports errors. Moving a slider emits ``coordinatesChanged``
with every coordinate's value; changing the map emits ``mapChanged``.
"""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QComboBox,
    QFormLayout,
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

#: What the map offers for a library muscle that rides nothing.
UNMAPPED = "(none)"
#: Slider steps per coordinate unit (tenths of a degree or of a mm).
STEPS_PER_UNIT = 10


class SkeletonPanel(QWidget):
    """Model picker, coordinate sliders and muscle map.

    Signals
    -------
    openRequested()
        The "Open model..." button.
    closeRequested()
        The "No model" button.
    coordinatesChanged(dict)
        ``{coordinate: value}`` (degrees or mm) after a slider moved.
    mapChanged(dict)
        ``{library muscle: OpenSim muscle}`` after the map changed.
    """

    openRequested = Signal()
    closeRequested = Signal()
    coordinatesChanged = Signal(dict)
    mapChanged = Signal(dict)

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.model = None
        self.model_label = QLabel("No model", self)
        self.model_label.setWordWrap(True)
        self.open_button = QPushButton("Open model...", self)
        self.close_button = QPushButton("No model", self)
        self._sliders: dict[str, tuple[QSlider, QLabel]] = {}
        self._coords = QWidget(self)
        self._coord_form = QFormLayout(self._coords)
        self._coord_form.setContentsMargins(0, 0, 0, 0)
        self.map_table = QTableWidget(0, 2, self)
        self.map_table.setHorizontalHeaderLabels(["Library muscle", "OpenSim muscle"])
        self.map_table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.map_table.verticalHeader().setVisible(False)
        self.map_table.verticalHeader().setDefaultSectionSize(22)
        buttons = QHBoxLayout()
        buttons.addWidget(self.open_button)
        buttons.addWidget(self.close_button)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.model_label)
        layout.addLayout(buttons)
        layout.addWidget(self._coords)
        layout.addWidget(self.map_table, 1)
        self.open_button.clicked.connect(self.openRequested)
        self.close_button.clicked.connect(self.closeRequested)
        self.set_model(None, [])

    # -- model ----------------------------------------------------------------
    def set_model(self, model, library: list[str], mapping: dict[str, str] | None = None) -> None:
        """Show ``model`` (None: no model) for a library of muscle names; the
        map starts from ``mapping`` and muscles named like model muscles."""
        self.model = model
        while self._coord_form.rowCount():
            self._coord_form.removeRow(0)
        self._sliders.clear()
        self.close_button.setEnabled(model is not None)
        self.map_table.setEnabled(model is not None)
        if model is None:
            self.model_label.setText("No model: trajectories move the muscles' own ends")
            self.map_table.setRowCount(0)
            return
        self.model_label.setText(
            f"{model.name} ({model.path.name}): {len(model.coordinates)} coordinates, {len(model.muscles)} muscles, "
            f"{len(model.wrap_objects)} wrap objects"
        )
        for c in model.coordinates:
            slider = QSlider(Qt.Orientation.Horizontal, self._coords)
            slider.setRange(round(c.minimum * STEPS_PER_UNIT), round(c.maximum * STEPS_PER_UNIT))
            slider.setValue(round(c.default * STEPS_PER_UNIT))
            slider.setEnabled(not c.locked)
            label = QLabel(self._coords)
            label.setMinimumWidth(60)
            row = QWidget(self._coords)
            h = QHBoxLayout(row)
            h.setContentsMargins(0, 0, 0, 0)
            h.addWidget(slider, 1)
            h.addWidget(label)
            self._sliders[c.name] = (slider, label)
            self._show_value(c.name)
            slider.valueChanged.connect(lambda _v, name=c.name: self._on_slider(name))
            self._coord_form.addRow(c.name, row)
        self.set_library(library, mapping)

    def set_library(self, library: list[str], mapping: dict[str, str] | None = None) -> None:
        """The map's rows: one per library muscle."""
        mapping = dict(mapping or {})
        muscles = list(self.model.muscles) if self.model is not None else []
        self.map_table.setRowCount(len(library))
        for row, name in enumerate(library):
            item = QTableWidgetItem(name)
            item.setFlags(item.flags() & ~Qt.ItemFlag.ItemIsEditable)
            self.map_table.setItem(row, 0, item)
            box = QComboBox(self.map_table)
            box.addItems([UNMAPPED, *muscles])
            box.setCurrentText(mapping.get(name, name if name in muscles else UNMAPPED))
            box.currentTextChanged.connect(lambda *_: self.mapChanged.emit(self.mapping()))
            self.map_table.setCellWidget(row, 1, box)

    # -- values -----------------------------------------------------------------
    def _show_value(self, name: str) -> None:
        slider, label = self._sliders[name]
        unit = self.model.coordinate(name).unit
        label.setText(f"{slider.value() / STEPS_PER_UNIT:g} {unit}")

    def _on_slider(self, name: str) -> None:
        self._show_value(name)
        self.coordinatesChanged.emit(self.coordinates())

    def coordinates(self) -> dict[str, float]:
        """Every coordinate's slider value (degrees or mm)."""
        return {name: slider.value() / STEPS_PER_UNIT for name, (slider, _) in self._sliders.items()}

    def set_coordinates(self, values: dict[str, float]) -> None:
        """Move sliders (no signal per slider; one ``coordinatesChanged`` at the end)."""
        for name, value in values.items():
            slider, _ = self._sliders[name]
            slider.blockSignals(True)
            slider.setValue(round(value * STEPS_PER_UNIT))
            slider.blockSignals(False)
            self._show_value(name)
        self.coordinatesChanged.emit(self.coordinates())

    def mapping(self) -> dict[str, str]:
        """``{library muscle: OpenSim muscle}`` of the mapped rows."""
        out = {}
        for row in range(self.map_table.rowCount()):
            box = self.map_table.cellWidget(row, 1)
            if box is not None and box.currentText() != UNMAPPED:
                out[self.map_table.item(row, 0).text()] = box.currentText()
        return out

    def set_mapping(self, library: str, muscle: str | None) -> None:
        """Map one library muscle (None: to nothing)."""
        for row in range(self.map_table.rowCount()):
            if self.map_table.item(row, 0).text() == library:
                self.map_table.cellWidget(row, 1).setCurrentText(muscle or UNMAPPED)
                return
        raise KeyError(library)

"""The surface workspace's layout: the form, run buttons, progress and stage
table on the left; the layer toggles over the 3D view on the right."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QCheckBox,
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QSplitter,
    QVBoxLayout,
    QWidget,
)

from app.workspaces.reconstruct.batch import BatchRows
from app.workspaces.reconstruct.params_panel import ParamsPanel
from app.workspaces.reconstruct.stages_panel import StageTable
from pipeline.surface.reconstruct import MESH_NAMES
from widgets.mesh_view import MeshView

#: Widgets of the form the workspace names directly.
_PARAMS_SHORTCUTS = (
    "muscle_combo",
    "source_combo",
    "surface_combo",
    "interpolation_spin",
    "smoothing_combo",
    "decimation_combo",
    "high_spin",
    "low_spin",
    "thesis_button",
    "default_button",
)


def build_layout(ws: QWidget) -> None:
    """Build the surface workspace's panels and view into ``ws`` and name them on it."""
    ws.params_panel = ParamsPanel(ws)
    for name in _PARAMS_SHORTCUTS:
        setattr(ws, name, getattr(ws.params_panel, name))
    ws.reconstruct_button = QPushButton("Reconstruct", ws)
    ws.reconstruct_all_button = QPushButton("Reconstruct all", ws)
    ws.cancel_button = QPushButton("Cancel", ws)
    ws.cancel_button.setEnabled(False)
    ws.progress = QProgressBar(ws)
    ws.progress.setRange(0, 1000)
    ws.progress.setFormat("%p%")
    ws.progress_label = QLabel("", ws)
    ws.stage_table = StageTable(ws)
    ws.stage_bars = ws.stage_table.stage_bars
    ws.warnings_label = QLabel(ws)
    ws.warnings_label.setWordWrap(True)
    ws.batch_rows = BatchRows(ws)

    ws.view = MeshView(ws)
    ws.layer_boxes = {name: QCheckBox(name, ws) for name in (*MESH_NAMES, "rings", "truth")}
    ws.layer_boxes["rings"].setText("outline rings")
    ws.layer_boxes["truth"].setText("true surface")
    ws.mesh_info = QLabel(ws)
    ws.mesh_info.setWordWrap(True)

    run = QHBoxLayout()
    run.addWidget(ws.reconstruct_button)
    run.addWidget(ws.reconstruct_all_button)
    run.addWidget(ws.cancel_button)
    controls = QWidget(ws)
    controls_layout = QVBoxLayout(controls)
    controls_layout.setContentsMargins(0, 0, 0, 0)
    controls_layout.addWidget(ws.params_panel)
    controls_layout.addLayout(run)
    controls_layout.addWidget(ws.progress_label)
    controls_layout.addWidget(ws.progress)
    controls_layout.addWidget(ws.stage_table, 1)
    controls_layout.addWidget(ws.batch_rows, 1)
    controls_layout.addWidget(ws.warnings_label)

    toggles = QHBoxLayout()
    toggles.addWidget(QLabel("Show:", ws))
    for box in ws.layer_boxes.values():
        box.setEnabled(False)
        toggles.addWidget(box)
    toggles.addStretch(1)
    right = QWidget(ws)
    right_layout = QVBoxLayout(right)
    right_layout.setContentsMargins(0, 0, 0, 0)
    right_layout.addLayout(toggles)
    right_layout.addWidget(ws.view, 1)
    right_layout.addWidget(ws.mesh_info)
    splitter = QSplitter(Qt.Orientation.Horizontal, ws)
    splitter.addWidget(controls)
    splitter.addWidget(right)
    splitter.setStretchFactor(0, 0)
    splitter.setStretchFactor(1, 1)
    controls.setMinimumWidth(440)
    layout = QVBoxLayout(ws)
    layout.setContentsMargins(4, 4, 4, 4)
    layout.addWidget(splitter)

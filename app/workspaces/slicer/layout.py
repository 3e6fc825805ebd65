"""The slicer's layout: the muscle chooser, the mesh view and the plane's
readout on the left; the Slices and Library tabs on the right."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QComboBox, QHBoxLayout, QLabel, QPushButton, QSplitter, QTabWidget, QVBoxLayout, QWidget

from app.workspaces.slicer.slices_panel import SlicesPanel
from widgets.library_panel import LibraryPanel
from widgets.mesh_view import MeshView

#: Widgets of the Slices tab the workspace names directly.
_PANEL_SHORTCUTS = (
    "add_button",
    "move_button",
    "delete_button",
    "snap_button",
    "back_button",
    "forward_button",
    "step_spin",
    "auto_spin",
    "auto_button",
    "axis_combo",
    "reverse_button",
    "tendon_button",
    "export_button",
    "progress",
    "table",
    "area_plot",
)


def build_layout(ws: QWidget) -> None:
    """Build the slicer's views and panels into ``ws`` and name them on it."""
    ws.view = MeshView(ws)
    ws.muscle_combo = QComboBox(ws)
    ws.muscle_combo.setMinimumWidth(220)
    ws.open_mesh_button = QPushButton("Open mesh...", ws)
    ws.mesh_info = QLabel(ws)
    ws.mesh_info.setWordWrap(True)
    ws.plane_info = QLabel(ws)
    ws.plane_info.setWordWrap(True)
    ws.slices_panel = SlicesPanel(ws)
    for name in _PANEL_SHORTCUTS:
        setattr(ws, name, getattr(ws.slices_panel, name))
    ws.library = LibraryPanel(ws)

    top = QHBoxLayout()
    top.addWidget(QLabel("Muscle", ws))
    top.addWidget(ws.muscle_combo, 1)
    top.addWidget(ws.open_mesh_button)
    left = QWidget(ws)
    left_layout = QVBoxLayout(left)
    left_layout.setContentsMargins(0, 0, 0, 0)
    left_layout.addLayout(top)
    left_layout.addWidget(ws.mesh_info)
    left_layout.addWidget(ws.view, 1)
    left_layout.addWidget(ws.plane_info)

    ws.side_tabs = QTabWidget(ws)
    ws.side_tabs.addTab(ws.slices_panel, "Slices")
    ws.side_tabs.addTab(ws.library, "Library")

    splitter = QSplitter(Qt.Orientation.Horizontal, ws)
    splitter.addWidget(left)
    splitter.addWidget(ws.side_tabs)
    splitter.setStretchFactor(0, 3)
    splitter.setStretchFactor(1, 2)
    layout = QVBoxLayout(ws)
    layout.setContentsMargins(4, 4, 4, 4)
    layout.addWidget(splitter)

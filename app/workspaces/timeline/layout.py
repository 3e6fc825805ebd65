"""The timeline's layout: the panels left, the 3D view over the timeline bar
in the centre, the plots, keyframes, exports and the skeleton (an OpenSim
model, :class:`app.skeleton_timeline.SkeletonController`) in tabs on the right."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QHBoxLayout, QScrollArea, QSplitter, QTabWidget, QVBoxLayout, QWidget

from app.skeleton_timeline import SkeletonController
from app.workspaces.timeline.library_panel import LibraryPanel
from app.workspaces.timeline.model_panel import ModelPanel
from app.workspaces.timeline.side_panels import ExportPage, KeyframesPage, PlotsPage
from app.workspaces.timeline.trajectory_panel import TrajectoryPanel
from widgets.mesh_view import MeshView
from widgets.timeline_bar import TimelineBar

#: Widgets of the panels the workspace names directly, by panel attribute.
_SHORTCUTS = {
    "library_panel": ("library_label", "study_button", "open_button", "synthetic_button", "muscle_list",
                      "all_button", "none_button", "broken_label"),
    "model_panel": ("lat_spin", "long_spin", "mode_box", "frames_spin", "wireframe_box", "line_box", "paths_box"),
    "trajectory_panel": ("target_box", "trajectory_form", "apply_button", "edit_keys_button", "trajectory_label"),
    "plots_page": ("plots", "slices_edit"),
    "keys_page": ("keyframe_editor", "keyframe_label"),
    "export_page": ("png_button", "movie_button", "vtp_button", "csv_export_button", "progress", "cancel_button",
                    "export_label"),
}  # fmt: skip


def build_layout(ws: QWidget) -> None:
    """Build the timeline's panels and views into ``ws`` and name them on it
    (``ws.library_panel``, ``ws.view``, ``ws.bar``, ``ws.lat_spin`` ...)."""
    ws.library_panel = LibraryPanel(ws)
    ws.model_panel = ModelPanel(ws)
    ws.trajectory_panel = TrajectoryPanel(ws)
    left = QWidget(ws)
    lv = QVBoxLayout(left)
    lv.setContentsMargins(0, 0, 0, 0)
    lv.addWidget(ws.library_panel, 1)
    lv.addWidget(ws.model_panel)
    lv.addWidget(ws.trajectory_panel)
    left.setMinimumWidth(270)
    # the panels scroll rather than hold the window taller than a 1366x768 laptop screen
    left_scroll = QScrollArea(ws)
    left_scroll.setWidget(left)
    left_scroll.setWidgetResizable(True)
    left_scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
    left_scroll.setFrameShape(QScrollArea.Shape.NoFrame)
    left_scroll.setMinimumWidth(270 + left_scroll.verticalScrollBar().sizeHint().width())
    left_scroll.setMaximumWidth(400)

    ws.view = MeshView(ws, lighting="headlight", native_window=True, gradient_background=False, multi_samples=0)
    ws.view.setMinimumSize(400, 300)
    ws.plotter = ws.view.plotter
    ws.bar = TimelineBar(ws, n_frames=ws.model_panel.frames_spin.value())
    centre = QWidget(ws)
    cv = QVBoxLayout(centre)
    cv.setContentsMargins(0, 0, 0, 0)
    cv.addWidget(ws.view, 1)
    cv.addWidget(ws.bar)

    ws.plots_page = PlotsPage(ws)
    ws.keys_page = KeyframesPage(ws)
    ws.export_page = ExportPage(ws)
    ws.side_tabs = QTabWidget(ws)
    ws.side_tabs.addTab(ws.plots_page, "Plots")
    ws.side_tabs.addTab(ws.keys_page, "Keyframes")
    ws.side_tabs.addTab(ws.export_page, "Export")
    ws.side_tabs.setMinimumWidth(300)

    splitter = QSplitter(Qt.Orientation.Horizontal, ws)
    splitter.addWidget(left_scroll)
    splitter.addWidget(centre)
    splitter.addWidget(ws.side_tabs)
    splitter.setStretchFactor(1, 1)
    layout = QHBoxLayout(ws)
    layout.setContentsMargins(4, 4, 4, 4)
    layout.addWidget(splitter)
    for panel, names in _SHORTCUTS.items():
        for name in names:
            setattr(ws, name, getattr(getattr(ws, panel), name))
    ws.skeleton = SkeletonController(ws)
    ws.side_tabs.addTab(ws.skeleton.box, "Skeleton")

"""The slice editor's layout: toolbars above, the step's page beside the
slice view, progress and Cancel, and the strip of neighbour slices below;
plus the items drawn over the slice."""

from __future__ import annotations

from PySide6.QtCore import QRectF, Qt
from PySide6.QtGui import QBrush, QColor, QPen
from PySide6.QtWidgets import (
    QGraphicsEllipseItem,
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QScrollArea,
    QSplitter,
    QStackedWidget,
    QVBoxLayout,
    QWidget,
)

from app.workspaces.slice_editor.messages import load_catalogue, study_muscles
from app.workspaces.slice_editor.refine_panel import RefinePanel
from app.workspaces.slice_editor.toolbar import build_toolbar
from pipeline.outline.threshold import study_threshold
from widgets.lasso_tool import StrokeItem
from widgets.muscle_catalogue import MuscleCatalogueWidget
from widgets.outline_items import OutlineItem
from widgets.slice_strip import SliceStripWidget
from widgets.threshold_panel import ThresholdPanel

CURRENT_COLOUR = QColor(60, 230, 90)
NEIGHBOUR_COLOURS = (QColor(120, 200, 255), QColor(255, 170, 90))

#: Widgets of the refine panel the workspace names directly, by the panel's attribute.
_REFINE_SHORTCUTS = {
    "": ("smooth_radius", "simplify_tolerance", "brush_radius", "outline_info"),
    "tendon_box": ("tendon_lightness", "tendon_lightness_label", "tendon_lightness_button"),
    "report_box": ("report_title", "report_table"),
}


def _scene_items(ws) -> None:
    study = ws.document.study
    ws.outline_item = OutlineItem(colour=CURRENT_COLOUR)
    ws.neighbour_items = [OutlineItem(colour=c, faint=True) for c in NEIGHBOUR_COLOURS]
    ws.other_items = []
    ws.stroke = StrokeItem(study.shape)
    ws.seed_marker = QGraphicsEllipseItem(QRectF(-3, -3, 6, 6))
    ws.seed_marker.setPen(QPen(QColor(255, 255, 0), 0))
    ws.seed_marker.setBrush(QBrush(QColor(255, 60, 60)))
    ws.seed_marker.setZValue(20)
    ws.seed_marker.setFlag(QGraphicsEllipseItem.GraphicsItemFlag.ItemIgnoresTransformations)
    ws.seed_marker.setVisible(False)
    scene = ws.view.scene()
    for item in (ws.outline_item, *ws.neighbour_items, ws.stroke, ws.seed_marker):
        scene.addItem(item)


def _threshold_page(ws, panel: ThresholdPanel) -> QWidget:
    page = QWidget(ws)
    box = QVBoxLayout(page)
    box.setContentsMargins(4, 4, 4, 4)
    hint = QLabel(
        "Click inside the muscle (seed tool, S). The ray runs anterior (up) to the first "
        "pixel outside the threshold and follows the border from there. Moving a slider "
        "re-runs the outline from the same seed. Where the muscle has a light tendon, click "
        "it once with the Tendon colour tool (K): outlines then take it in.",
        page,
    )
    hint.setWordWrap(True)
    box.addWidget(hint)
    box.addWidget(panel, 1)
    return page


def build_layout(ws) -> None:
    """Add the editor's items, panels and bars to the slice browser ``ws`` and name them on it."""
    study = ws.document.study
    _scene_items(ws)
    ws.catalogue = MuscleCatalogueWidget(load_catalogue(), ws)
    ws.catalogue.set_study_muscles(study_muscles(study))
    ws.threshold_panel = ThresholdPanel(study_threshold(study), ws)
    ws.refine_panel = RefinePanel(ws.stroke.brush_radius, ws)
    for box, names in _REFINE_SHORTCUTS.items():
        owner = getattr(ws.refine_panel, box) if box else ws.refine_panel
        for name in names:
            setattr(ws, name, getattr(owner, name))
    ws.side = QStackedWidget(ws)
    for page in (ws.catalogue, _threshold_page(ws, ws.threshold_panel), ws.refine_panel):
        ws.side.addWidget(page)
    ws.side.setMinimumWidth(300)
    # the panels scroll rather than hold the window taller than a 1366x768 laptop screen
    ws.side_scroll = QScrollArea(ws)
    ws.side_scroll.setWidget(ws.side)
    ws.side_scroll.setWidgetResizable(True)
    ws.side_scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
    ws.side_scroll.setFrameShape(QScrollArea.Shape.NoFrame)
    ws.side_scroll.setMinimumWidth(ws.side.minimumWidth() + ws.side_scroll.verticalScrollBar().sizeHint().width())
    ws.strip = SliceStripWidget(study.image, study.n_slices, radius=3, parent=ws)
    ws.toolbar = build_toolbar(ws)
    ws.progress = QProgressBar(ws)
    ws.cancel_button = QPushButton("Cancel", ws)
    progress_row = QHBoxLayout()
    progress_row.addWidget(ws.progress, 1)
    progress_row.addWidget(ws.cancel_button)
    ws.progress.setVisible(False)
    ws.cancel_button.setVisible(False)

    layout: QVBoxLayout = ws.layout()
    layout.removeWidget(ws.view)
    ws.splitter = QSplitter(Qt.Orientation.Horizontal, ws)
    ws.splitter.addWidget(ws.side_scroll)
    ws.splitter.addWidget(ws.view)
    ws.splitter.setStretchFactor(1, 1)
    ws.splitter.setSizes([360, 1000])
    layout.insertWidget(0, ws.toolbar)
    layout.insertWidget(1, ws.splitter, 1)
    layout.addLayout(progress_row)
    layout.addWidget(ws.strip)

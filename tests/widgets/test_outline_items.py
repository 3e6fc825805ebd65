"""Outline items, strokes, the slice strip and the threshold panel, on a real SliceView under Xvfb."""

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt

from pipeline.io.outlines import Region, SliceOutline
from pipeline.outline.threshold import DEFAULT_THRESHOLD, LabThreshold, RGBBoxThreshold
from widgets.lasso_tool import StrokeItem
from widgets.outline_items import OutlineItem
from widgets.qt_image import qimage_to_rgb
from widgets.slice_strip import SliceStripWidget
from widgets.slice_view import SliceView
from widgets.threshold_panel import ThresholdPanel

SQUARE = SliceOutline(
    [
        Region(
            np.array([[20, 20], [60, 20], [60, 60], [20, 60]], float),
            [np.array([[35, 35], [45, 35], [45, 45], [35, 45]], float)],
        )
    ],
    tendon=[Region(np.array([[20, 20], [30, 20], [30, 60], [20, 60]], float))],
)


@pytest.fixture
def view(qtbot):
    v = SliceView()
    qtbot.addWidget(v)
    v.resize(400, 400)
    v.set_image(np.zeros((80, 80, 3), np.uint8))
    v.show()
    qtbot.waitExposed(v)
    v.fit()
    return v


def at(view, x, y) -> QPoint:
    p = view.view_pos(x + 0.5, y + 0.5)
    return QPoint(p.x(), p.y())


def test_outline_is_drawn_over_its_pixels_with_its_hole(view, qtbot):
    item = OutlineItem(SQUARE, colour=Qt.GlobalColor.green)
    view.scene().addItem(item)
    qtbot.wait(20)
    shot = qimage_to_rgb(view.viewport().grab().toImage())
    edge = at(view, 40, 20)
    hole = at(view, 40, 40)
    outside = at(view, 70, 70)
    inside = at(view, 50, 28)
    assert shot[edge.y(), edge.x(), 1] > 150  # the green border
    assert shot[inside.y(), inside.x(), 1] > 10  # faint green fill
    assert shot[hole.y(), hole.x()].max() == 0  # the hole is not filled
    assert shot[outside.y(), outside.x()].max() == 0


def test_dragging_a_vertex_reports_moves_and_finishes_once(view, qtbot):
    item = OutlineItem(SQUARE, editable=True)
    view.scene().addItem(item)
    moves, finished = [], []
    item.vertexMoved.connect(lambda *a: moves.append(a))
    item.dragFinished.connect(lambda *a: finished.append(a))
    vp = view.viewport()
    qtbot.mousePress(vp, Qt.MouseButton.LeftButton, pos=at(view, 60, 20))
    for x in (62, 64, 66, 68):
        qtbot.mouseMove(vp, at(view, x, 18))
    qtbot.mouseRelease(vp, Qt.MouseButton.LeftButton, pos=at(view, 68, 18))
    assert len(moves) >= 3 and len(finished) == 1
    region, ring, index, x, y = finished[0]
    assert (region, ring, index) == (0, 0, 1)
    assert abs(x - 68) < 0.5 and abs(y - 18) < 0.5
    assert item.outline is SQUARE  # the item never edits the outline itself
    assert np.allclose(item.ring_vertices(0, 0)[1], (x, y))


def test_clicks_away_from_vertices_reach_the_view(view, qtbot):
    item = OutlineItem(SQUARE, editable=True)
    view.scene().addItem(item)
    clicks = []
    view.pixelClicked.connect(lambda c, r, b: clicks.append((int(c), int(r))))
    qtbot.mouseClick(view.viewport(), Qt.MouseButton.LeftButton, pos=at(view, 50, 50))
    assert clicks == [(50, 50)]


def test_ctrl_click_and_double_click_ask_to_delete_and_insert(view, qtbot):
    item = OutlineItem(SQUARE, editable=True)
    view.scene().addItem(item)
    deleted, inserted = [], []
    item.vertexDeleteRequested.connect(lambda *a: deleted.append(a))
    item.vertexInsertRequested.connect(lambda *a: inserted.append(a))
    qtbot.mouseClick(view.viewport(), Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ControlModifier, at(view, 20, 60))
    assert deleted == [(0, 0, 3)]
    qtbot.mouseDClick(view.viewport(), Qt.MouseButton.LeftButton, pos=at(view, 40, 60))
    assert inserted and inserted[-1][:3] == (0, 0, 2) and abs(inserted[-1][3] - 40) < 0.6


def test_lasso_stroke_is_reported_in_outline_coordinates(view, qtbot):
    stroke = StrokeItem((80, 80))
    view.scene().addItem(stroke)
    stroke.set_mode("lasso")
    got = []
    stroke.strokeFinished.connect(lambda mode, pts: got.append((mode, pts)))
    vp = view.viewport()
    path = [(10, 10), (30, 10), (30, 30), (10, 30)]
    qtbot.mousePress(vp, Qt.MouseButton.LeftButton, pos=at(view, *path[0]))
    for p in path[1:]:
        qtbot.mouseMove(vp, at(view, *p))
    qtbot.mouseRelease(vp, Qt.MouseButton.LeftButton, pos=at(view, *path[-1]))
    assert len(got) == 1 and got[0][0] == "lasso"
    assert np.allclose(got[0][1][[0, 1, 2, 3]], path, atol=0.5)
    stroke.set_mode(None)
    clicks = []
    view.pixelClicked.connect(lambda *a: clicks.append(a))
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=at(view, 5, 5))
    assert len(got) == 1 and len(clicks) == 1


def test_slice_strip_shows_statuses_and_goes_to_a_clicked_slice(qtbot):
    images = [np.full((60, 60, 3), 20 * k, np.uint8) for k in range(10)]
    strip = SliceStripWidget(lambda k: images[k], 10, radius=2)
    qtbot.addWidget(strip)
    strip.resize(700, 140)
    strip.show()
    qtbot.waitExposed(strip)
    strip.set_outlines({4: SQUARE, 5: SQUARE.stamped(status="propagated")})
    strip.set_current(5)
    assert strip.statuses()[3:7] == ["empty", "edited", "propagated", "empty"]
    assert [t.k for t in strip.thumbnails] == [3, 4, 5, 6, 7]
    got = []
    strip.sliceClicked.connect(got.append)
    qtbot.mouseClick(strip.thumbnails[1], Qt.MouseButton.LeftButton)
    bar = strip.status_bar
    qtbot.mouseClick(bar, Qt.MouseButton.LeftButton, pos=QPoint(int(bar.width() * 0.95), 5))
    assert got == [4, 9]
    strip.set_current(0)
    assert [t.k for t in strip.thumbnails] == [-1, -1, 0, 1, 2]


def test_threshold_panel_debounces_and_builds_the_threshold(qtbot):
    panel = ThresholdPanel()
    qtbot.addWidget(panel)
    got = []
    panel.thresholdChanged.connect(got.append)
    for d in (10, 12, 14, 20):
        panel.slider("lab", "distance").set_value(d)
    assert got == []
    qtbot.waitUntil(lambda: len(got) == 1, timeout=10000)
    assert got[0] == LabThreshold(distance=20.0, radius=DEFAULT_THRESHOLD.radius, prefilter=DEFAULT_THRESHOLD.prefilter)
    panel.kind_box.setCurrentIndex(2)
    qtbot.waitUntil(lambda: len(got) == 2, timeout=10000)
    assert got[1] == RGBBoxThreshold(prefilter=DEFAULT_THRESHOLD.prefilter)
    panel.slider("rgb-box", "lo", 0).set_value(90)  # above hi = 50: invalid, nothing emitted
    qtbot.wait(400)
    assert len(got) == 2 and "must not exceed" in panel.error_label.text()

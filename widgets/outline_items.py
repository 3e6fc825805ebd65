"""Graphics items that draw muscle outlines over a :class:`~widgets.slice_view.SliceView`.

An :class:`OutlineItem` draws one :class:`~pipeline.io.outlines.SliceOutline`
in image pixel coordinates: every region's outer ring with its holes
(even-odd fill), the tendon part hatched, and, when editable, a handle on
every vertex. Dragging a handle moves the vertex on screen only and reports
``vertexMoved`` while the mouse moves and ``dragFinished`` once at release,
so the workspace turns one drag into one undo step. The item never changes a
study: it shows state and emits intent.

Outline vertices sit on pixel centres (``x = col``, ``y = row``), while the
scene puts pixel ``(c, r)`` over ``[c, c+1) x [r, r+1)``; the item is drawn
shifted by half a pixel so a polygon lies exactly over the pixels it holds.

Vertices are hit-tested with numpy rather than being one ``QGraphicsItem``
each, so an outline of thousands of vertices stays cheap to drag.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject, QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QBrush, QColor, QPainter, QPainterPath, QPen, QPolygonF
from PySide6.QtWidgets import QGraphicsItem, QGraphicsPathItem, QStyleOptionGraphicsItem

from pipeline.io.outlines import SliceOutline

#: Offset from outline coordinates (pixel centres on integers) to scene coordinates.
PIXEL_CENTRE = 0.5

#: Handle size in screen pixels, and how near (screen pixels) a press must be to grab one.
HANDLE_PX = 5.0
GRAB_PX = 7.0

#: Status colours of a slice's outline, shared by the overlay and the slice strip.
STATUS_COLOURS = {
    "edited": QColor(60, 220, 90),
    "propagated": QColor(70, 160, 255),
    "interpolated": QColor(235, 200, 40),
    "truth": QColor(200, 120, 255),
    "imported": QColor(255, 150, 60),
    "empty": QColor(90, 90, 96),
}

#: Distinct colours for showing every muscle's outline at once.
MUSCLE_PALETTE = [
    QColor(255, 215, 0),
    QColor(0, 220, 255),
    QColor(255, 90, 200),
    QColor(120, 255, 120),
    QColor(255, 140, 40),
    QColor(160, 130, 255),
    QColor(255, 255, 255),
    QColor(60, 255, 200),
    QColor(255, 80, 80),
    QColor(200, 255, 60),
]


def muscle_colour(name: str, names: list[str]) -> QColor:
    """The colour of muscle ``name`` among ``names`` (stable for a sorted list)."""
    i = names.index(name) if name in names else sum(map(ord, name))
    return QColor(MUSCLE_PALETTE[i % len(MUSCLE_PALETTE)])


def ring_polygon(ring: np.ndarray) -> QPolygonF:
    """A closed ``QPolygonF`` of an ``(N, 2)`` ring, in scene coordinates."""
    pts = np.asarray(ring, float) + PIXEL_CENTRE
    poly = QPolygonF([QPointF(float(x), float(y)) for x, y in pts])
    if len(pts):
        poly.append(QPointF(float(pts[0, 0]), float(pts[0, 1])))
    return poly


def regions_path(regions) -> QPainterPath:
    """One even-odd path of regions' outer rings and holes."""
    path = QPainterPath()
    path.setFillRule(Qt.FillRule.OddEvenFill)
    for region in regions:
        for ring in region.rings:
            path.addPolygon(ring_polygon(ring))
            path.closeSubpath()
    return path


class OutlineSignals(QObject):
    """The signals of an :class:`OutlineItem` (a path item cannot be a QObject itself)."""

    vertexMoved = Signal(int, int, int, float, float)
    dragFinished = Signal(int, int, int, float, float)
    vertexInsertRequested = Signal(int, int, int, float, float)
    vertexDeleteRequested = Signal(int, int, int)


class OutlineItem(QGraphicsPathItem):
    """One slice outline: filled regions with holes, hatched tendon, vertex handles.

    Parameters
    ----------
    outline : SliceOutline or None
        What to draw (``None`` draws nothing).
    colour : QColor
        Line colour; the fill is the same colour, mostly transparent.
    editable : bool
        Show vertex handles and let them be dragged; a double click on an
        edge asks to insert a vertex there, Ctrl+click on a vertex asks to
        delete it.
    faint : bool
        Draw thin and dashed, for the neighbouring slices' outlines.

    Signals (on the item, forwarded from :class:`OutlineSignals`)
    ----------------------------------------------------------------
    vertexMoved(region, ring, index, x, y)
        During a drag, in outline coordinates (``x`` = col, ``y`` = row).
    dragFinished(region, ring, index, x, y)
        Once at release, if the vertex moved.
    vertexInsertRequested(region, ring, index, x, y)
        Insert ``(x, y)`` after vertex ``index``.
    vertexDeleteRequested(region, ring, index)
    """

    def __init__(
        self,
        outline: SliceOutline | None = None,
        *,
        colour: QColor = QColor(60, 220, 90),
        editable: bool = False,
        faint: bool = False,
        parent: QGraphicsItem | None = None,
    ):
        super().__init__(parent)
        self.signals = OutlineSignals()
        self.vertexMoved = self.signals.vertexMoved
        self.dragFinished = self.signals.dragFinished
        self.vertexInsertRequested = self.signals.vertexInsertRequested
        self.vertexDeleteRequested = self.signals.vertexDeleteRequested
        self._colour = QColor(colour)
        self._faint = faint
        self._editable = False
        self._outline: SliceOutline | None = None
        self._rings: list[tuple[int, int, np.ndarray]] = []
        self._vertices = np.zeros((0, 2))
        self._vertex_keys = np.zeros((0, 3), int)
        self._tendon_path = QPainterPath()
        self._polygons: list[QPolygonF] = []
        self._drag: tuple[int, int, int] | None = None
        self._drag_moved = False
        self.setZValue(5 if not faint else 2)
        self._apply_style()
        self.set_outline(outline)
        self.set_editable(editable)

    # -- state ------------------------------------------------------------
    @property
    def outline(self) -> SliceOutline | None:
        """The outline as last set (a drag in progress does not change it)."""
        return self._outline

    @property
    def dragging(self) -> bool:
        return self._drag is not None

    def set_outline(self, outline: SliceOutline | None) -> None:
        """Draw ``outline`` (ends any drag in progress)."""
        self._outline = outline
        self._drag = None
        self._rings = []
        if outline is not None:
            for ri, region in enumerate(outline.regions):
                for gi, ring in enumerate(region.rings):
                    self._rings.append((ri, gi, np.array(ring, float)))
        self._rebuild_vertices()
        self._tendon_path = regions_path(outline.tendon) if outline is not None else QPainterPath()
        self._rebuild_path()

    def set_colour(self, colour: QColor) -> None:
        self._colour = QColor(colour)
        self._apply_style()

    def set_editable(self, editable: bool) -> None:
        """Show handles and accept drags (``True``) or draw only."""
        self._editable = bool(editable)
        self.setAcceptedMouseButtons(Qt.MouseButton.LeftButton if editable else Qt.MouseButton.NoButton)
        self.setAcceptHoverEvents(editable)
        self.update()

    @property
    def editable(self) -> bool:
        return self._editable

    def ring_vertices(self, region: int, ring: int) -> np.ndarray:
        """The ring's vertices as shown now (including a drag in progress)."""
        for ri, gi, pts in self._rings:
            if ri == region and gi == ring:
                return pts.copy()
        raise IndexError(f"no ring {ring} in region {region}")

    def _rebuild_vertices(self) -> None:
        if self._rings:
            self._vertices = np.concatenate([pts for _, _, pts in self._rings])
            self._vertex_keys = np.concatenate(
                [
                    np.column_stack([np.full(len(pts), ri), np.full(len(pts), gi), np.arange(len(pts))])
                    for ri, gi, pts in self._rings
                ]
            ).astype(int)
        else:
            self._vertices = np.zeros((0, 2))
            self._vertex_keys = np.zeros((0, 3), int)

    def _rebuild_path(self, polygons: bool = True) -> None:
        if polygons:
            self._polygons = [ring_polygon(pts) for _, _, pts in self._rings]
        path = QPainterPath()
        path.setFillRule(Qt.FillRule.OddEvenFill)
        for poly in self._polygons:
            path.addPolygon(poly)
            path.closeSubpath()
        self.setPath(path)

    def _apply_style(self) -> None:
        pen = QPen(self._colour, 1.0 if self._faint else 2.0)
        pen.setCosmetic(True)
        if self._faint:
            pen.setStyle(Qt.PenStyle.DashLine)
        self.setPen(pen)
        fill = QColor(self._colour)
        fill.setAlpha(0 if self._faint else 40)
        self.setBrush(QBrush(fill))

    # -- drawing ----------------------------------------------------------
    def _scale(self) -> float:
        """Screen pixels per image pixel of the first view showing the item."""
        views = self.scene().views() if self.scene() is not None else []
        return float(views[0].transform().m11()) if views else 1.0

    def boundingRect(self) -> QRectF:
        margin = HANDLE_PX / max(self._scale(), 1e-3) if self._editable else 1.0
        return self.path().boundingRect().adjusted(-margin, -margin, margin, margin)

    def shape(self) -> QPainterPath:
        path = QPainterPath()
        path.addRect(self.boundingRect())
        return path

    def paint(self, painter: QPainter, option: QStyleOptionGraphicsItem, widget=None) -> None:
        super().paint(painter, option, widget)
        if not self._tendon_path.isEmpty():
            hatch = QColor(self._colour).lighter(160)
            hatch.setAlpha(200 if not self._faint else 90)
            brush = QBrush(hatch, Qt.BrushStyle.BDiagPattern)
            brush.setTransform(painter.worldTransform().inverted()[0])
            pen = QPen(hatch, 1.0, Qt.PenStyle.DotLine)
            pen.setCosmetic(True)
            painter.setPen(pen)
            painter.setBrush(brush)
            painter.drawPath(self._tendon_path)
        if self._editable and len(self._vertices):
            self._paint_handles(painter, option)

    def _paint_handles(self, painter: QPainter, option: QStyleOptionGraphicsItem) -> None:
        scale = max(self._scale(), 1e-3)
        size = HANDLE_PX / scale
        pts = self._vertices + PIXEL_CENTRE
        exposed = option.exposedRect
        inside = (
            (pts[:, 0] >= exposed.left() - size)
            & (pts[:, 0] <= exposed.right() + size)
            & (pts[:, 1] >= exposed.top() - size)
            & (pts[:, 1] <= exposed.bottom() + size)
        )
        pts = pts[inside]
        if len(pts) > 4000 and scale < 2:
            pts = pts[:: int(np.ceil(len(pts) / 4000))]
        pen = QPen(QColor(20, 20, 20), 1.0)
        pen.setCosmetic(True)
        painter.setPen(pen)
        painter.setBrush(QBrush(QColor(self._colour).lighter(130)))
        half = size / 2
        painter.drawRects([QRectF(float(x) - half, float(y) - half, size, size) for x, y in pts])

    # -- hit testing --------------------------------------------------------
    def vertex_at(self, scene_pos: QPointF) -> tuple[int, int, int] | None:
        """``(region, ring, index)`` of the vertex under ``scene_pos``, or None."""
        if not len(self._vertices):
            return None
        p = np.array([scene_pos.x(), scene_pos.y()]) - PIXEL_CENTRE
        d = np.hypot(*(self._vertices - p).T)
        i = int(np.argmin(d))
        if d[i] * self._scale() > GRAB_PX:
            return None
        return tuple(int(v) for v in self._vertex_keys[i])

    def edge_at(self, scene_pos: QPointF) -> tuple[int, int, int, float, float] | None:
        """``(region, ring, index, x, y)``: the edge after vertex ``index`` nearest ``scene_pos``,
        with the nearest point on it, when within grabbing distance."""
        p = np.array([scene_pos.x(), scene_pos.y()]) - PIXEL_CENTRE
        best = None
        for ri, gi, pts in self._rings:
            a, b = pts, np.roll(pts, -1, axis=0)
            ab = b - a
            t = np.clip(((p - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-12), 0, 1)
            q = a + t[:, None] * ab
            d = np.hypot(*(q - p).T)
            i = int(np.argmin(d))
            if best is None or d[i] < best[0]:
                best = (d[i], ri, gi, i, float(q[i, 0]), float(q[i, 1]))
        if best is None or best[0] * self._scale() > GRAB_PX:
            return None
        return best[1:]

    # -- mouse ------------------------------------------------------------
    def mousePressEvent(self, event) -> None:
        hit = self.vertex_at(event.scenePos()) if self._editable else None
        if hit is None or event.button() != Qt.MouseButton.LeftButton:
            event.ignore()
            return
        if event.modifiers() & Qt.KeyboardModifier.ControlModifier:
            self.vertexDeleteRequested.emit(*hit)
            event.accept()
            return
        self._drag = hit
        self._drag_moved = False
        event.accept()

    def mouseMoveEvent(self, event) -> None:
        if self._drag is None:
            event.ignore()
            return
        x, y = event.scenePos().x() - PIXEL_CENTRE, event.scenePos().y() - PIXEL_CENTRE
        self.move_vertex_preview(*self._drag, x, y)
        self._drag_moved = True
        self.vertexMoved.emit(*self._drag, x, y)
        event.accept()

    def mouseReleaseEvent(self, event) -> None:
        if self._drag is None:
            event.ignore()
            return
        drag, moved = self._drag, self._drag_moved
        self._drag = None
        event.accept()
        if moved:
            region, ring, index = drag
            x, y = self.ring_vertices(region, ring)[index]
            self.dragFinished.emit(region, ring, index, float(x), float(y))

    def mouseDoubleClickEvent(self, event) -> None:
        hit = self.edge_at(event.scenePos()) if self._editable else None
        if hit is None:
            event.ignore()
            return
        self.vertexInsertRequested.emit(*hit)
        event.accept()

    def move_vertex_preview(self, region: int, ring: int, index: int, x: float, y: float) -> None:
        """Show vertex ``(region, ring, index)`` at ``(x, y)`` without changing :attr:`outline`."""
        for n, (ri, gi, pts) in enumerate(self._rings):
            if ri == region and gi == ring:
                pts[index] = (x, y)
                poly = self._polygons[n]
                point = QPointF(x + PIXEL_CENTRE, y + PIXEL_CENTRE)
                poly[index] = point
                if index == 0:
                    poly[len(pts)] = point
                break
        else:
            return
        keys = self._vertex_keys
        row = np.flatnonzero((keys[:, 0] == region) & (keys[:, 1] == ring) & (keys[:, 2] == index))
        if row.size:
            self._vertices[row[0]] = (x, y)
        self.prepareGeometryChange()
        self._rebuild_path(polygons=False)

"""Freehand strokes over a slice: a lasso polygon, a cut polyline, a brush stroke.

A :class:`StrokeItem` covers the slice image and, while a mode is set,
takes left-button drags: it draws the stroke as the user moves and emits
``strokeFinished(mode, points)`` at release, in outline coordinates (pixel
centres on integers, ``x`` = column, ``y`` = row). It never edits an
outline; the workspace hands the points to the pipeline's refinement
functions, which reject a self-intersecting lasso or a cut that divides
nothing.

Modes: ``"lasso"`` (closed polygon), ``"cut"`` (open polyline; a plain click
then a second click makes a straight line), ``"brush"`` (a polyline drawn
with the brush radius). ``None`` turns the item off so clicks reach the
view (the seed tool) and the outline's vertex handles.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QColor, QPainter, QPainterPath, QPen, QPolygonF
from PySide6.QtWidgets import QGraphicsItem, QGraphicsObject

from widgets.outline_items import PIXEL_CENTRE

MODES = ("lasso", "cut", "brush")

#: Minimum distance (image pixels) between recorded stroke points.
MIN_STEP_PX = 0.75


class StrokeItem(QGraphicsObject):
    """Records one stroke per left-button drag over an image of ``shape``.

    Signals
    -------
    strokeFinished(mode, points)
        ``mode`` is ``"lasso"``, ``"cut"`` or ``"brush"``; ``points`` an
        ``(N, 2)`` float array in outline coordinates.
    """

    strokeFinished = Signal(str, object)

    def __init__(self, shape: tuple[int, int] = (1, 1), parent: QGraphicsItem | None = None):
        super().__init__(parent)
        self._rect = QRectF()
        self._mode: str | None = None
        self._points: list[tuple[float, float]] = []
        self._colour = QColor(255, 255, 0)
        self.brush_radius = 6.0
        self.setZValue(50)
        self.set_shape(shape)
        self.set_mode(None)

    # -- state ------------------------------------------------------------
    def set_shape(self, shape: tuple[int, int]) -> None:
        """Cover an image of ``(rows, cols)`` (clicks outside are still taken, and clipped later)."""
        self.prepareGeometryChange()
        h, w = int(shape[0]), int(shape[1])
        self._rect = QRectF(-0.5 * w, -0.5 * h, 2.0 * w, 2.0 * h)

    @property
    def mode(self) -> str | None:
        return self._mode

    def set_mode(self, mode: str | None, colour: QColor | None = None) -> None:
        """Take strokes of ``mode`` (one of :data:`MODES`) or, with None, none."""
        if mode is not None and mode not in MODES:
            raise ValueError(f"stroke mode must be one of {', '.join(MODES)} or None, got {mode!r}")
        self._mode = mode
        if colour is not None:
            self._colour = QColor(colour)
        self._points = []
        self.setAcceptedMouseButtons(Qt.MouseButton.LeftButton if mode else Qt.MouseButton.NoButton)
        self.update()

    @property
    def points(self) -> np.ndarray:
        """The stroke drawn so far, ``(N, 2)``."""
        return np.array(self._points, float).reshape(-1, 2)

    # -- drawing ----------------------------------------------------------
    def boundingRect(self) -> QRectF:
        return self._rect

    def paint(self, painter: QPainter, option, widget=None) -> None:
        if len(self._points) < 1:
            return
        poly = QPolygonF([QPointF(x + PIXEL_CENTRE, y + PIXEL_CENTRE) for x, y in self._points])
        if self._mode == "brush":
            scale = painter.worldTransform().m11()
            pen = QPen(
                QColor(self._colour.red(), self._colour.green(), self._colour.blue(), 110),
                2 * self.brush_radius * scale,
            )
            pen.setCosmetic(True)
            pen.setCapStyle(Qt.PenCapStyle.RoundCap)
            pen.setJoinStyle(Qt.PenJoinStyle.RoundJoin)
            painter.setPen(pen)
            painter.drawPolyline(poly)
            return
        pen = QPen(self._colour, 1.5, Qt.PenStyle.DashLine)
        pen.setCosmetic(True)
        painter.setPen(pen)
        if self._mode == "lasso":
            path = QPainterPath()
            path.addPolygon(poly)
            path.closeSubpath()
            fill = QColor(self._colour)
            fill.setAlpha(40)
            painter.setBrush(fill)
            painter.drawPath(path)
        else:
            painter.drawPolyline(poly)

    # -- mouse ------------------------------------------------------------
    def _outline_xy(self, event) -> tuple[float, float]:
        p = event.scenePos()
        return p.x() - PIXEL_CENTRE, p.y() - PIXEL_CENTRE

    def mousePressEvent(self, event) -> None:
        if self._mode is None or event.button() != Qt.MouseButton.LeftButton:
            event.ignore()
            return
        self._points = [self._outline_xy(event)]
        self.update()
        event.accept()

    def mouseMoveEvent(self, event) -> None:
        if not self._points:
            event.ignore()
            return
        x, y = self._outline_xy(event)
        lx, ly = self._points[-1]
        if np.hypot(x - lx, y - ly) >= MIN_STEP_PX:
            self._points.append((x, y))
            self.update()
        event.accept()

    def mouseReleaseEvent(self, event) -> None:
        if not self._points:
            event.ignore()
            return
        x, y = self._outline_xy(event)
        if self._points[-1] != (x, y):
            self._points.append((x, y))
        points, mode = self.points, self._mode
        self._points = []
        self.update()
        event.accept()
        self.strokeFinished.emit(mode, points)

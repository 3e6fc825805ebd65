"""A zoomable, pannable view of one slice photograph.

The view shows pixels and reports what the user does (``cursorMoved``,
``pixelClicked``, ``sliceStepRequested``); it never changes a study itself.
Overlays (outlines, seeds, lassos) are ordinary ``QGraphicsItem`` children of
:attr:`SliceView.scene` placed in image pixel coordinates, so the slice editor
adds its items on top without touching this class.

Mouse and keys: the wheel steps through slices; Ctrl+wheel zooms about the
cursor; middle or right drag pans (so does a left drag with Space held);
Page Up/Down and Up/Down step slices; ``F`` fits the slice to the window.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QColor, QMouseEvent, QPainter, QWheelEvent
from PySide6.QtWidgets import QGraphicsPixmapItem, QGraphicsScene, QGraphicsView

from widgets.qt_image import rgb_to_qpixmap


class SliceView(QGraphicsView):
    """Shows an RGB slice; pixel ``(col, row)`` covers ``[col, col+1) x [row, row+1)``."""

    cursorMoved = Signal(float, float)
    cursorLeft = Signal()
    pixelClicked = Signal(float, float, object)
    sliceStepRequested = Signal(int)
    zoomChanged = Signal(float)

    MIN_ZOOM = 0.05
    MAX_ZOOM = 64.0

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setScene(QGraphicsScene(self))
        self._pixmap_item = QGraphicsPixmapItem()
        self._pixmap_item.setTransformationMode(Qt.TransformationMode.FastTransformation)
        self._pixmap_item.setZValue(-100)
        self.scene().addItem(self._pixmap_item)
        self._image: np.ndarray | None = None
        self._pan_origin: QPointF | None = None
        self._space_held = False
        self._fit_pending = True
        self.setMouseTracking(True)
        self.setBackgroundBrush(QColor(30, 30, 34))
        self.setTransformationAnchor(QGraphicsView.ViewportAnchor.AnchorUnderMouse)
        self.setResizeAnchor(QGraphicsView.ViewportAnchor.AnchorViewCenter)
        self.setViewportUpdateMode(QGraphicsView.ViewportUpdateMode.SmartViewportUpdate)
        self.setRenderHint(QPainter.RenderHint.Antialiasing, True)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setDragMode(QGraphicsView.DragMode.NoDrag)
        self.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.setVerticalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)

    # -- image ------------------------------------------------------------
    @property
    def image(self) -> np.ndarray | None:
        """The RGB array shown, or None."""
        return self._image

    def set_image(self, image: np.ndarray) -> None:
        """Show ``image`` ((H, W, 3) uint8); keeps zoom and pan when the size is unchanged."""
        same_size = self._image is not None and self._image.shape == image.shape
        self._image = image
        self._pixmap_item.setPixmap(rgb_to_qpixmap(image))
        self.scene().setSceneRect(
            QRectF(-0.5 * image.shape[1], -0.5 * image.shape[0], 2 * image.shape[1], 2 * image.shape[0])
        )
        if not same_size:
            self._fit_pending = True
            self.fit()

    def fit(self) -> None:
        """Fit the whole slice in the view, and keep it fitted on resize until
        the user zooms or pans."""
        self._fit_pending = True
        if self._image is None:
            return
        h, w = self._image.shape[:2]
        self.fitInView(QRectF(0, 0, w, h), Qt.AspectRatioMode.KeepAspectRatio)
        self.zoomChanged.emit(self.zoom)

    @property
    def zoom(self) -> float:
        """Screen pixels per image pixel."""
        return float(self.transform().m11())

    def set_zoom(self, zoom: float) -> None:
        """Zoom to ``zoom`` screen pixels per image pixel (stops fitting on resize)."""
        self._fit_pending = False
        zoom = float(np.clip(zoom, self.MIN_ZOOM, self.MAX_ZOOM))
        factor = zoom / self.zoom
        self.scale(factor, factor)
        self.zoomChanged.emit(self.zoom)

    def image_pos(self, view_pos) -> QPointF:
        """Image pixel coordinates of a viewport position."""
        return self.mapToScene(view_pos.toPoint() if isinstance(view_pos, QPointF) else view_pos)

    def view_pos(self, col: float, row: float):
        """Viewport position of image coordinates ``(col, row)``."""
        return self.mapFromScene(QPointF(col, row))

    # -- events -----------------------------------------------------------
    def showEvent(self, event) -> None:
        super().showEvent(event)
        if self._fit_pending:
            self.fit()

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        if self._fit_pending:
            self.fit()

    def wheelEvent(self, event: QWheelEvent) -> None:
        delta = event.angleDelta().y()
        if delta == 0:
            return
        if event.modifiers() & Qt.KeyboardModifier.ControlModifier:
            self.set_zoom(self.zoom * (1.25 if delta > 0 else 0.8))
        else:
            self.sliceStepRequested.emit(-1 if delta > 0 else 1)
        event.accept()

    def _panning_button(self, event: QMouseEvent) -> bool:
        b = event.button() if event.type() == QMouseEvent.Type.MouseButtonPress else event.buttons()
        pan = Qt.MouseButton.MiddleButton | Qt.MouseButton.RightButton
        if self._space_held:
            pan |= Qt.MouseButton.LeftButton
        return bool(b & pan)

    def mousePressEvent(self, event: QMouseEvent) -> None:
        if self._panning_button(event):
            self._pan_origin = event.position()
            self._fit_pending = False
            self.viewport().setCursor(Qt.CursorShape.ClosedHandCursor)
            event.accept()
            return
        super().mousePressEvent(event)
        if not event.isAccepted() or self.scene().mouseGrabberItem() is None:
            p = self.image_pos(event.position())
            self.pixelClicked.emit(p.x(), p.y(), event.button())

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        if self._pan_origin is not None:
            d = event.position() - self._pan_origin
            self._pan_origin = event.position()
            self.horizontalScrollBar().setValue(self.horizontalScrollBar().value() - int(d.x()))
            self.verticalScrollBar().setValue(self.verticalScrollBar().value() - int(d.y()))
            event.accept()
            return
        p = self.image_pos(event.position())
        self.cursorMoved.emit(p.x(), p.y())
        super().mouseMoveEvent(event)

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        if self._pan_origin is not None:
            self._pan_origin = None
            self.viewport().unsetCursor()
            event.accept()
            return
        super().mouseReleaseEvent(event)

    def leaveEvent(self, event) -> None:
        self.cursorLeft.emit()
        super().leaveEvent(event)

    def keyPressEvent(self, event) -> None:
        key = event.key()
        if key == Qt.Key.Key_Space and not event.isAutoRepeat():
            self._space_held = True
        elif key in (Qt.Key.Key_PageUp, Qt.Key.Key_Up):
            self.sliceStepRequested.emit(-1)
        elif key in (Qt.Key.Key_PageDown, Qt.Key.Key_Down):
            self.sliceStepRequested.emit(1)
        elif key == Qt.Key.Key_F:
            self.fit()
        elif key in (Qt.Key.Key_Plus, Qt.Key.Key_Equal):
            self.set_zoom(self.zoom * 1.25)
        elif key == Qt.Key.Key_Minus:
            self.set_zoom(self.zoom * 0.8)
        else:
            super().keyPressEvent(event)
            return
        event.accept()

    def keyReleaseEvent(self, event) -> None:
        if event.key() == Qt.Key.Key_Space and not event.isAutoRepeat():
            self._space_held = False
        super().keyReleaseEvent(event)

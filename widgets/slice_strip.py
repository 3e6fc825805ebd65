"""The slice strip: neighbouring superior and inferior slices as thumbnails,
with every slice's outline status.

The top row is the whole stack, one cell per slice coloured by the current
muscle's outline status there (edited, propagated, interpolated, empty), so
the user sees at a glance which slices still need work. Below it are
thumbnails of slices ``k - radius .. k + radius`` (superior to the left),
each framed in its status colour, with the outline drawn over it. A click on
either goes to that slice (``sliceClicked``).

The strip is given images by a callable ``image_source(k) -> (H, W, 3)``
and outlines by ``set_outlines``; it keeps small thumbnails in a bounded
cache so stepping through slices decodes each neighbour once.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Callable

import numpy as np
from PySide6.QtCore import QPointF, QRectF, QSize, Qt, Signal
from PySide6.QtGui import QColor, QPainter, QPen, QPixmap
from PySide6.QtWidgets import QHBoxLayout, QSizePolicy, QVBoxLayout, QWidget

from widgets.outline_items import STATUS_COLOURS, regions_path
from widgets.qt_image import rgb_to_qpixmap

THUMB_HEIGHT = 84
CACHE_SIZE = 64


def thumbnail(image: np.ndarray, height: int = THUMB_HEIGHT) -> np.ndarray:
    """A nearest-neighbour reduction of ``image`` to about ``height`` rows (fast on big slices)."""
    step = max(1, int(np.ceil(image.shape[0] / height)))
    return np.ascontiguousarray(image[::step, ::step])


class StackStatusBar(QWidget):
    """One coloured cell per slice; the current slice is marked; click to go there."""

    sliceClicked = Signal(int)

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.statuses: list[str] = []
        self.current = 0
        self.setMinimumHeight(14)
        self.setMaximumHeight(14)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.setToolTip("Outline status of every slice: green edited, blue propagated, yellow interpolated, grey empty")

    def set_statuses(self, statuses: list[str], current: int) -> None:
        self.statuses, self.current = list(statuses), int(current)
        self.update()

    def slice_at(self, x: float) -> int:
        n = max(1, len(self.statuses))
        return int(np.clip(np.floor(x / max(self.width(), 1) * n), 0, n - 1))

    def paintEvent(self, event) -> None:
        painter = QPainter(self)
        n = len(self.statuses)
        if n == 0:
            return
        w = self.width() / n
        for k, status in enumerate(self.statuses):
            painter.fillRect(
                QRectF(k * w, 0, max(w - (1 if w > 4 else 0), 1), self.height()),
                STATUS_COLOURS.get(status, STATUS_COLOURS["empty"]),
            )
        painter.setPen(QPen(QColor(255, 255, 255), 2))
        painter.drawRect(QRectF(self.current * w, 1, max(w, 2), self.height() - 2))

    def mousePressEvent(self, event) -> None:
        if self.statuses:
            self.sliceClicked.emit(self.slice_at(event.position().x()))


class SliceThumbnail(QWidget):
    """One neighbour slice: image, outline, status frame and label."""

    clicked = Signal(int)

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.k = -1
        self.status = "empty"
        self.current = False
        self.pixmap: QPixmap | None = None
        self.scale = 1.0
        self.outline = None
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.setMinimumHeight(THUMB_HEIGHT + 22)
        self.setCursor(Qt.CursorShape.PointingHandCursor)

    def sizeHint(self) -> QSize:
        return QSize(130, THUMB_HEIGHT + 22)

    def paintEvent(self, event) -> None:
        painter = QPainter(self)
        painter.fillRect(self.rect(), QColor(30, 30, 34))
        if self.k < 0 or self.pixmap is None:
            return
        colour = STATUS_COLOURS.get(self.status, STATUS_COLOURS["empty"])
        area = QRectF(4, 4, self.width() - 8, self.height() - 24)
        pw, ph = self.pixmap.width(), self.pixmap.height()
        fit = min(area.width() / pw, area.height() / ph)
        target = QRectF(area.center().x() - pw * fit / 2, area.top(), pw * fit, ph * fit)
        painter.drawPixmap(target, self.pixmap, QRectF(0, 0, pw, ph))
        if self.outline is not None and self.outline.regions:
            painter.save()
            painter.setRenderHint(QPainter.RenderHint.Antialiasing)
            painter.translate(target.topLeft())
            s = fit * self.scale
            painter.scale(s, s)
            pen = QPen(colour, 1.5)
            pen.setCosmetic(True)
            painter.setPen(pen)
            painter.drawPath(regions_path(self.outline.regions).translated(QPointF(0.5, 0.5)))
            painter.restore()
        painter.setPen(QPen(QColor(255, 255, 255) if self.current else colour, 3 if self.current else 2))
        painter.drawRect(target.adjusted(-1, -1, 1, 1))
        painter.setPen(QColor(230, 230, 230))
        painter.drawText(
            QRectF(0, self.height() - 20, self.width(), 18),
            Qt.AlignmentFlag.AlignCenter,
            f"{self.k + 1}  {self.status}",
        )

    def mousePressEvent(self, event) -> None:
        if self.k >= 0 and event.button() == Qt.MouseButton.LeftButton:
            self.clicked.emit(self.k)


class SliceStripWidget(QWidget):
    """Neighbour thumbnails around the current slice over a whole-stack status bar.

    Parameters
    ----------
    image_source : callable
        ``image_source(k)`` returns slice ``k`` as ``(H, W, 3) uint8``.
    n_slices : int
    radius : int
        Neighbours shown on each side (``k - radius .. k + radius``).
    """

    sliceClicked = Signal(int)

    def __init__(
        self,
        image_source: Callable[[int], np.ndarray],
        n_slices: int,
        *,
        radius: int = 3,
        parent: QWidget | None = None,
    ):
        super().__init__(parent)
        self._source = image_source
        self.n_slices = int(n_slices)
        self.radius = int(radius)
        self.current = 0
        self._statuses = ["empty"] * self.n_slices
        self._outlines: dict[int, object] = {}
        self._cache: OrderedDict[int, tuple[QPixmap, float]] = OrderedDict()
        self.status_bar = StackStatusBar(self)
        self.thumbnails = [SliceThumbnail(self) for _ in range(2 * self.radius + 1)]
        row = QHBoxLayout()
        row.setSpacing(2)
        for t in self.thumbnails:
            row.addWidget(t)
            t.clicked.connect(self.sliceClicked)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.setSpacing(2)
        layout.addWidget(self.status_bar)
        layout.addLayout(row)
        self.status_bar.sliceClicked.connect(self.sliceClicked)

    def statuses(self) -> list[str]:
        return list(self._statuses)

    def set_outlines(self, outlines: dict[int, object]) -> None:
        """The current muscle's ``{k: SliceOutline}``; slices not in it are empty."""
        self._outlines = dict(outlines)
        self._statuses = [
            getattr(self._outlines.get(k), "status", "empty")
            if k in self._outlines and self._outlines[k].regions
            else "empty"
            for k in range(self.n_slices)
        ]
        self._refresh()

    def set_current(self, k: int) -> None:
        self.current = int(k)
        self._refresh()

    def invalidate(self) -> None:
        """Forget the thumbnails (the images changed)."""
        self._cache.clear()
        self._refresh()

    def _pixmap(self, k: int) -> tuple[QPixmap, float]:
        if k in self._cache:
            self._cache.move_to_end(k)
            return self._cache[k]
        image = self._source(k)
        small = thumbnail(image)
        entry = (rgb_to_qpixmap(small), small.shape[0] / image.shape[0])
        self._cache[k] = entry
        while len(self._cache) > CACHE_SIZE:
            self._cache.popitem(last=False)
        return entry

    def _refresh(self) -> None:
        self.status_bar.set_statuses(self._statuses, self.current)
        for i, t in enumerate(self.thumbnails):
            k = self.current - self.radius + i
            if 0 <= k < self.n_slices:
                t.k = k
                t.pixmap, t.scale = self._pixmap(k)
                t.status = self._statuses[k]
                t.outline = self._outlines.get(k)
                t.current = k == self.current
                t.setToolTip(f"slice {k + 1}: {t.status}; click to go there")
            else:
                t.k, t.pixmap, t.outline = -1, None, None
                t.setToolTip("")
            t.update()

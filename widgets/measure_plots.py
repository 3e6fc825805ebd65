"""Plots of a muscle's measures against time, with a playhead.

Three stacked axes: the arc length of the line of action; the volume of the
solid (closed surface with end caps), total and muscle-only; the
cross-section areas of chosen slices. The curves of one timeline are drawn once into a
picture by :func:`render_measure_plots`, a pure function (matplotlib's Agg
canvas, no Qt) that a worker can run: a full matplotlib draw of the three
axes takes a third of a second or more, which on the GUI thread would stall
playback. :class:`MeasurePlots` shows the picture and draws the playhead over
it with Qt, repainting only the band between its old and new place, at a
bounded rate (:data:`MAX_REDRAW_HZ`), on Qt's next paint (so together with
the 3D view's frame).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QRect, QSize, Qt, QTimer, Signal
from PySide6.QtGui import QColor, QImage, QPainter, QPen
from PySide6.QtWidgets import QSizePolicy, QWidget

#: Highest rate at which the playhead is redrawn, Hz.
MAX_REDRAW_HZ = 20.0
#: Playhead colour.
PLAYHEAD_RGB = (0x20, 0x60, 0xC0)
#: Picture resolution, dots per inch.
PLOT_DPI = 90
#: Wait after the last resize before asking for a new picture, ms.
RESIZE_SETTLE_MS = 250


@dataclass(frozen=True, eq=False)
class PlotPicture:
    """The measure plots of one timeline, rendered.

    Attributes
    ----------
    image : (H, W, 4) uint8 ndarray
        RGBA pixels, row 0 at the top.
    series : dict of str to (F,) ndarray
        What is plotted: ``times``, ``length_mm``, ``volume_mm3``,
        ``muscle_volume_mm3`` and ``area <label>``.
    time_to_x : (float, float)
        ``(a, b)``: time ``t`` (s) is at image column ``a + b * t``.
    row_spans : tuple of (int, int)
        Top and bottom image rows of each axes' plotting area.
    """

    image: np.ndarray
    series: dict
    time_to_x: tuple[float, float]
    row_spans: tuple[tuple[int, int], ...]

    def x_of(self, time_s: float) -> float:
        """Image column of time ``time_s``."""
        a, b = self.time_to_x
        return a + b * float(time_s)


def render_measure_plots(
    times: np.ndarray,
    *,
    title: str,
    length_mm: np.ndarray,
    volume_mm3: np.ndarray,
    muscle_volume_mm3: np.ndarray,
    areas_mm2: dict[str, np.ndarray],
    skipped: np.ndarray | None = None,
    size_px: tuple[int, int] = (360, 600),
    dpi: float = PLOT_DPI,
) -> PlotPicture:
    """Draw a muscle's measure curves over a timeline into a picture.

    Pure and Qt-free (a matplotlib Figure on its own Agg canvas), so a worker
    thread may call it.

    Parameters
    ----------
    times : (F,) ndarray
        Frame times, s.
    title : str
        What is plotted (the muscle's name).
    length_mm, volume_mm3, muscle_volume_mm3 : (F,) ndarray
        Per frame (arc length; volumes of the solid, see
        :class:`pipeline.model.measures.Measures`); NaN where a frame was
        skipped.
    areas_mm2 : dict of str to (F,) ndarray
        Cross-section area curves, by label (``"slice 3"``).
    skipped : (F,) bool ndarray, optional
        Frames the model skipped, marked along the time axis.
    size_px : (int, int)
        Width and height of the picture, pixels (at least 120 x 200).
    dpi : float
        Dots per inch (sets the size of the text).

    Returns
    -------
    PlotPicture
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    width, height = (max(int(v), low) for v, low in zip(size_px, (120, 200)))
    times = np.asarray(times, float)
    series = {
        "times": times,
        "length_mm": np.asarray(length_mm, float),
        "volume_mm3": np.asarray(volume_mm3, float),
        "muscle_volume_mm3": np.asarray(muscle_volume_mm3, float),
        **{f"area {k}": np.asarray(v, float) for k, v in areas_mm2.items()},
    }
    if any(len(v) != len(times) for v in series.values()):
        raise ValueError(
            f"plots: expected every series of {len(times)} values, got lengths {[len(v) for v in series.values()]}"
        )
    figure = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(figure)
    figure.subplots_adjust(left=70 / width, right=1 - 12 / width, top=1 - 22 / height, bottom=40 / height, hspace=0.28)
    length_axes = figure.add_subplot(3, 1, 1)
    volume_axes = figure.add_subplot(3, 1, 2, sharex=length_axes)
    area_axes = figure.add_subplot(3, 1, 3, sharex=length_axes)
    axes = (length_axes, volume_axes, area_axes)
    length_axes.plot(times, series["length_mm"], color="#b02020", lw=1.3)
    volume_axes.plot(times, series["volume_mm3"] / 1000.0, color="#b02020", lw=1.3, label="total")
    volume_axes.plot(times, series["muscle_volume_mm3"] / 1000.0, color="#6060a0", lw=1.3, ls="--", label="muscle")
    volume_axes.legend(fontsize=7, loc="best")
    for label, values in areas_mm2.items():
        area_axes.plot(times, values, lw=1.1, label=label)
    if areas_mm2:
        area_axes.legend(fontsize=7, loc="best", ncol=2)
    for ax in axes:
        ax.relim()
        ax.autoscale_view()
        ax.ticklabel_format(axis="y", useOffset=False)
        low, high = ax.get_ylim()
        if high - low < 1e-6 * max(abs(high), abs(low), 1e-12):
            centre = 0.5 * (high + low)
            ax.set_ylim(centre - 0.01 * abs(centre) - 1e-9, centre + 0.01 * abs(centre) + 1e-9)
    if skipped is not None and np.any(skipped):
        skipped_times = times[np.asarray(skipped, bool)]
        for ax in axes:
            ax.scatter(
                skipped_times,
                np.full(len(skipped_times), ax.get_ylim()[0]),
                marker="x",
                color="#d08000",
                s=14,
                clip_on=False,
            )
    if len(times):
        length_axes.set_xlim(times[0], times[-1] if times[-1] > times[0] else times[0] + 1.0)
    length_axes.set_ylabel("arc length (mm)")
    volume_axes.set_ylabel("solid volume (cm³)")
    area_axes.set_ylabel("area (mm²)")
    area_axes.set_xlabel("time (s)")
    length_axes.set_title(title, fontsize=9)
    for ax in axes:
        ax.tick_params(labelsize=8)
        ax.grid(True, alpha=0.3)
    canvas.draw()
    image = np.asarray(canvas.buffer_rgba()).copy()
    h = image.shape[0]
    x0, x1 = length_axes.get_xlim()
    (p0, _), (p1, _) = length_axes.transData.transform([(x0, 0.0), (x1, 0.0)])
    b = (p1 - p0) / (x1 - x0)
    spans = tuple((int(round(h - ax.bbox.y1)), int(round(h - ax.bbox.y0))) for ax in axes)
    return PlotPicture(image, series, (float(p0 - b * x0), float(b)), spans)


class MeasurePlots(QWidget):
    """Length, volumes and slice areas of one muscle against time.

    Signals
    -------
    sizeChanged(QSize)
        The widget settled at a new size (pixels): a new picture of that
        size (:meth:`picture_size`) would be sharper than the scaled one.
    """

    sizeChanged = Signal(QSize)

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.setMinimumSize(260, 300)
        self.setAttribute(Qt.WidgetAttribute.WA_OpaquePaintEvent)
        self.picture: PlotPicture | None = None
        self._qimage: QImage | None = None
        self._playhead_time = 0.0
        self._shown_x: float | None = None
        self._dirty = False
        self._last_redraw = 0.0
        #: Number of playhead redraws asked of Qt (for tests and the benchmark).
        self.redraw_count = 0
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.timeout.connect(self._redraw_playhead)
        self._resize_timer = QTimer(self)
        self._resize_timer.setSingleShot(True)
        self._resize_timer.setInterval(RESIZE_SETTLE_MS)
        self._resize_timer.timeout.connect(lambda: self.sizeChanged.emit(self.picture_size()))

    @property
    def series(self) -> dict:
        """The plotted series (empty before the first picture)."""
        return {} if self.picture is None else self.picture.series

    @property
    def playhead_time(self) -> float:
        """Where the playhead is, s."""
        return self._playhead_time

    def picture_size(self) -> QSize:
        """The size, in device pixels, a picture should have to fill the widget."""
        ratio = self.devicePixelRatioF()
        return QSize(round(self.width() * ratio), round(self.height() * ratio))

    def set_picture(self, picture: PlotPicture) -> None:
        """Show a picture made by :func:`render_measure_plots`."""
        image = np.ascontiguousarray(picture.image)
        h, w = image.shape[:2]
        qimage = QImage(image.data, w, h, 4 * w, QImage.Format.Format_RGBA8888).copy()
        self.picture, self._qimage = picture, qimage
        self._shown_x = None
        self.update()

    def set_series(self, times: np.ndarray, **curves) -> None:
        """Draw and show the curves now, on this thread (see
        :func:`render_measure_plots` for the keywords); a view that must not
        stall renders the picture in a worker and calls :meth:`set_picture`."""
        size = self.picture_size()
        self.set_picture(render_measure_plots(times, size_px=(size.width(), size.height()), **curves))

    def set_playhead(self, time_s: float) -> None:
        """Move the playhead to ``time_s``; redrawn within 1/MAX_REDRAW_HZ s."""
        self._playhead_time = float(time_s)
        self._dirty = True
        if not self._timer.isActive():
            wait = max(0.0, 1.0 / MAX_REDRAW_HZ - (time.perf_counter() - self._last_redraw))
            self._timer.start(int(wait * 1000))

    def playhead_x(self) -> float | None:
        """The playhead's column in the widget (logical pixels), None without a picture."""
        if self.picture is None:
            return None
        scale = self.width() / self.picture.image.shape[1]
        return self.picture.x_of(self._playhead_time) * scale

    def _redraw_playhead(self) -> None:
        if not self._dirty:
            return
        self._dirty = False
        self._last_redraw = time.perf_counter()
        x = self.playhead_x()
        if x is None:
            return
        xs = [x] if self._shown_x is None else [x, self._shown_x]
        self._shown_x = x
        self.update(QRect(int(min(xs)) - 3, 0, int(max(xs) - min(xs)) + 7, self.height()))
        self.redraw_count += 1

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        self._shown_x = None
        self._resize_timer.start()

    def paintEvent(self, event) -> None:
        painter = QPainter(self)
        try:
            if self._qimage is None:
                painter.fillRect(event.rect(), QColor("white"))
                return
            painter.setRenderHint(QPainter.RenderHint.SmoothPixmapTransform)
            painter.drawImage(self.rect(), self._qimage)
            x = self.playhead_x()
            painter.setPen(QPen(QColor(*PLAYHEAD_RGB), 1.5))
            scale = self.height() / self.picture.image.shape[0]
            for top, bottom in self.picture.row_spans:
                painter.drawLine(round(x), round(top * scale), round(x), round(bottom * scale))
            if self._shown_x is None:
                self._shown_x = x
        finally:
            painter.end()

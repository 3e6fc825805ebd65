"""Plots of a muscle's measures against time, with a playhead.

Three stacked axes: length; total and muscle-only volume; the cross-section
areas of chosen slices. The curves are drawn once per timeline
(:meth:`MeasurePlots.set_series`); following the playhead only moves three
vertical lines, redrawn over a cached background at a bounded rate
(:data:`MAX_REDRAW_HZ`), so the plots never stall playback. The redrawn
buffer is shown by asking Qt to repaint the canvas on its next paint
(``update``), not at once (matplotlib's ``blit`` repaints synchronously):
Qt then shows it together with the 3D view's frame in one composition of
the window, instead of composing the whole window a second time. Only the
band between the old and the new playhead is repainted.
"""

from __future__ import annotations

import time

import numpy as np
from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg
from matplotlib.figure import Figure
from PySide6.QtCore import QRect, QTimer
from PySide6.QtWidgets import QSizePolicy, QVBoxLayout, QWidget

#: Highest rate at which the playhead lines are redrawn, Hz.
MAX_REDRAW_HZ = 20.0


class MeasurePlots(QWidget):
    """Length, volumes and slice areas of one muscle against time."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.figure = Figure(figsize=(4, 6), dpi=90, layout="constrained")
        self.canvas = FigureCanvasQTAgg(self.figure)
        self.canvas.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.canvas.setMinimumSize(260, 300)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.canvas)
        self.length_axes = self.figure.add_subplot(3, 1, 1)
        self.volume_axes = self.figure.add_subplot(3, 1, 2, sharex=self.length_axes)
        self.area_axes = self.figure.add_subplot(3, 1, 3, sharex=self.length_axes)
        self.axes = (self.length_axes, self.volume_axes, self.area_axes)
        self.playheads = [ax.axvline(0.0, color="#2060c0", lw=1.2, animated=True) for ax in self.axes]
        self._background = None
        self._playhead_time = 0.0
        self._shown_x: float | None = None
        self._dirty = False
        self._last_blit = 0.0
        #: Number of playhead redraws done (for tests and the benchmark).
        self.blit_count = 0
        self.series: dict[str, np.ndarray] = {}
        self.canvas.mpl_connect("draw_event", self._on_canvas_draw)
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.timeout.connect(self._blit)
        self._label_axes("")

    def _label_axes(self, title: str) -> None:
        self.length_axes.set_ylabel("length (mm)")
        self.volume_axes.set_ylabel("volume (cm³)")
        self.area_axes.set_ylabel("area (mm²)")
        self.area_axes.set_xlabel("time (s)")
        self.length_axes.set_title(title, fontsize=9)
        for ax in self.axes:
            ax.tick_params(labelsize=8)
            ax.grid(True, alpha=0.3)

    @property
    def playhead_time(self) -> float:
        """Where the playhead lines are, s."""
        return self._playhead_time

    def set_series(
        self,
        times: np.ndarray,
        *,
        title: str,
        length_mm: np.ndarray,
        volume_mm3: np.ndarray,
        muscle_volume_mm3: np.ndarray,
        areas_mm2: dict[str, np.ndarray],
        skipped: np.ndarray | None = None,
    ) -> None:
        """Draw the curves of one timeline (a full redraw).

        Parameters
        ----------
        times : (F,) ndarray
            Frame times, s.
        title : str
            What is plotted (the muscle's name).
        length_mm, volume_mm3, muscle_volume_mm3 : (F,) ndarray
            Per frame; NaN where a frame was skipped.
        areas_mm2 : dict of str to (F,) ndarray
            Cross-section area curves, by label (``"slice 3"``).
        skipped : (F,) bool ndarray, optional
            Frames the model skipped, marked along the time axis.
        """
        times = np.asarray(times, float)
        self.series = {"times": times, "length_mm": np.asarray(length_mm, float),
                       "volume_mm3": np.asarray(volume_mm3, float),
                       "muscle_volume_mm3": np.asarray(muscle_volume_mm3, float),
                       **{f"area {k}": np.asarray(v, float) for k, v in areas_mm2.items()}}
        for ax in self.axes:
            for line in [l for l in ax.lines if l not in self.playheads]:
                line.remove()
            for coll in list(ax.collections):
                coll.remove()
            legend = ax.get_legend()
            if legend is not None:
                legend.remove()
        self.length_axes.plot(times, length_mm, color="#b02020", lw=1.3)
        self.volume_axes.plot(times, np.asarray(volume_mm3) / 1000.0, color="#b02020", lw=1.3, label="total")
        self.volume_axes.plot(times, np.asarray(muscle_volume_mm3) / 1000.0, color="#6060a0", lw=1.3, ls="--", label="muscle")
        self.volume_axes.legend(fontsize=7, loc="best")
        for label, values in areas_mm2.items():
            self.area_axes.plot(times, values, lw=1.1, label=label)
        if areas_mm2:
            self.area_axes.legend(fontsize=7, loc="best", ncol=2)
        if skipped is not None and np.any(skipped):
            for ax in self.axes:
                ax.relim()
                ax.autoscale_view()
                skipped_times = times[np.asarray(skipped, bool)]
                ax.scatter(skipped_times, np.full(len(skipped_times), ax.get_ylim()[0]), marker="x", color="#d08000", s=14)
        for ax in self.axes:
            ax.relim()
            ax.autoscale_view()
            ax.ticklabel_format(axis="y", useOffset=False)
            low, high = ax.get_ylim()
            if high - low < 1e-6 * max(abs(high), abs(low), 1e-12):
                centre = 0.5 * (high + low)
                ax.set_ylim(centre - 0.01 * abs(centre) - 1e-9, centre + 0.01 * abs(centre) + 1e-9)
        if len(times):
            self.length_axes.set_xlim(times[0], times[-1] if times[-1] > times[0] else times[0] + 1.0)
        self._label_axes(title)
        self._background = None
        self.canvas.draw_idle()

    def set_playhead(self, time_s: float) -> None:
        """Move the playhead lines to ``time_s``; redrawn within 1/MAX_REDRAW_HZ s."""
        self._playhead_time = float(time_s)
        for line in self.playheads:
            line.set_xdata([self._playhead_time, self._playhead_time])
        self._dirty = True
        if not self._timer.isActive():
            wait = max(0.0, 1.0 / MAX_REDRAW_HZ - (time.perf_counter() - self._last_blit))
            self._timer.start(int(wait * 1000))

    def _playhead_band(self) -> QRect:
        """The canvas strip (Qt logical pixels) holding the playhead where it
        was last shown and where it is now."""
        x = self._playhead_x()
        xs = [x] if self._shown_x is None else [x, self._shown_x]
        self._shown_x = x
        ratio = self.canvas.device_pixel_ratio or 1.0
        left = int(min(xs) / ratio) - 3
        width = int((max(xs) - min(xs)) / ratio) + 7
        return QRect(left, 0, width, self.canvas.height())

    def _playhead_x(self) -> float:
        """The playhead's x on the canvas, display pixels."""
        return float(self.length_axes.transData.transform((self._playhead_time, 0.0))[0])

    def _on_canvas_draw(self, _event) -> None:
        self._background = self.canvas.copy_from_bbox(self.figure.bbox)
        self._shown_x = self._playhead_x()
        self._draw_playheads()

    def _draw_playheads(self) -> None:
        for ax, line in zip(self.axes, self.playheads):
            ax.draw_artist(line)

    def _blit(self) -> None:
        if not self._dirty:
            return
        if self._background is None:
            self.canvas.draw_idle()
        else:
            self.canvas.restore_region(self._background)
            self._draw_playheads()
            self.canvas.update(self._playhead_band())
        self._dirty = False
        self._last_blit = time.perf_counter()
        self.blit_count += 1

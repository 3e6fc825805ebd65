"""A plot of cross-section area against position along the line of action."""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg
from matplotlib.figure import Figure
from PySide6.QtWidgets import QSizePolicy, QVBoxLayout, QWidget

from pipeline.errors import MuscleBenchError


class AreaPlot(QWidget):
    """Area (mm^2) of each slice against its distance from the origin (mm)
    along the line of action; the selected slice is ringed, tendon values
    drawn as a shaded band on a second axis."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.figure = Figure(figsize=(4, 2.2), dpi=100, layout="constrained")
        self.figure.patch.set_facecolor("#f4f4f4")
        self.canvas = FigureCanvasQTAgg(self.figure)
        self.canvas.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.canvas.setMinimumHeight(150)
        self.axes = self.figure.add_subplot(1, 1, 1)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.canvas)
        self.positions = np.zeros(0)
        self.areas = np.zeros(0)
        self.set_data([], [])

    def set_data(self, positions, areas, *, tendon=None, selected: int | None = None) -> None:
        """Plot ``areas`` ((P,), mm^2) at ``positions`` ((P,), mm from the origin).

        ``tendon`` ((P,) in [0, 1]) is drawn on a right-hand axis;
        ``selected`` rings one slice.
        """
        x = np.asarray(positions, float).reshape(-1)
        y = np.asarray(areas, float).reshape(-1)
        if x.shape != y.shape:
            raise MuscleBenchError(f"area plot: expected as many positions as areas, got {x.size} and {y.size}")
        self.positions, self.areas = x, y
        self.figure.clear()
        ax = self.axes = self.figure.add_subplot(1, 1, 1)
        ax.set_xlabel("distance from origin along the line of action (mm)", fontsize=8)
        ax.set_ylabel("area (mm²)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        if x.size:
            ax.plot(x, y, "-o", color="#b3261e", markersize=4, linewidth=1.5)
            if selected is not None and 0 <= selected < x.size:
                ax.plot(
                    [x[selected]],
                    [y[selected]],
                    "o",
                    markersize=10,
                    markerfacecolor="none",
                    markeredgecolor="#1f6feb",
                    markeredgewidth=2,
                )
            ax.set_ylim(0, max(1.0, float(y.max())) * 1.1)
            if tendon is not None:
                t = np.asarray(tendon, float).reshape(-1)
                if t.shape == x.shape and np.any(t > 0):
                    twin = ax.twinx()
                    twin.fill_between(x, 0, t, color="#8888aa", alpha=0.25, step="mid")
                    twin.set_ylim(0, 1)
                    twin.set_ylabel("tendon", fontsize=8)
                    twin.tick_params(labelsize=7)
        else:
            ax.text(0.5, 0.5, "no slices yet", ha="center", va="center", transform=ax.transAxes, color="#777")
        self.canvas.draw_idle()

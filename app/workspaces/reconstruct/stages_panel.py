"""The surface workspace's stage table: each stage's progress, time, size and volume."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QHeaderView, QProgressBar, QTableWidget, QTableWidgetItem

STAGES = ("volume", "surface", "smoothing", "high", "low")


class StageTable(QTableWidget):
    """One row per stage of the reconstruction chain, with a progress bar in each."""

    def __init__(self, parent=None):
        super().__init__(len(STAGES), 6, parent)
        self.setHorizontalHeaderLabels(["stage", "progress", "s", "vertices", "triangles", "volume (mm³)"])
        self.verticalHeader().setVisible(False)
        self.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        self.horizontalHeader().setStretchLastSection(True)
        self.stage_bars = []
        self._stage_seen: list[str] = []
        for row, name in enumerate(STAGES):
            self.setItem(row, 0, QTableWidgetItem(name))
            bar = QProgressBar(self)
            bar.setRange(0, 100)
            bar.setTextVisible(False)
            bar.setMaximumHeight(14)
            self.setCellWidget(row, 1, bar)
            self.stage_bars.append(bar)

    def set_all(self, value: int | None) -> None:
        """Every bar to ``value`` percent (None: keep the value, stop any busy indicator)."""
        for bar in self.stage_bars:
            bar.setRange(0, 100)
            if value is not None:
                bar.setValue(value)

    def start(self) -> None:
        """Empty bars for a new run."""
        self.set_all(0)
        self._stage_seen = []

    def show_progress(self, name: str) -> None:
        """Mark stage ``name`` as running and the ones before it done; ``"writing"`` marks all done.

        A stage earlier than the last one seen means the next muscle of a
        run began: the bars start again."""
        if name in STAGES:
            row = STAGES.index(name)
            if self._stage_seen and self._stage_seen[-1] != name and STAGES.index(self._stage_seen[-1]) > row:
                self.set_all(0)
            for r in range(row):
                self.stage_bars[r].setRange(0, 100)
                self.stage_bars[r].setValue(100)
            self.stage_bars[row].setRange(0, 0)
            self._stage_seen.append(name)
        elif name == "writing":
            self.set_all(100)

    def clear_reports(self) -> None:
        """Empty the time, size and volume columns."""
        for row in range(len(STAGES)):
            for col in range(2, 6):
                self.setItem(row, col, QTableWidgetItem(""))

    def fill(self, stages) -> None:
        """Show the time, size and volume of each :class:`pipeline.surface.reconstruct.Stage`."""
        for stage in stages:
            if stage.name not in STAGES:
                continue
            row = STAGES.index(stage.name)
            values = (f"{stage.seconds:.2f}", str(stage.vertices), str(stage.triangles), f"{stage.volume_mm3:.0f}")
            for col, text in enumerate(values, start=2):
                item = QTableWidgetItem(text)
                item.setTextAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
                self.setItem(row, col, item)

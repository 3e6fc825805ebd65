"""The Library tab: the study's ``.points`` library at a glance.

A table lists every ``.points`` file of ``points/`` with its planes, length
along the centroids, the rest model's volume (total and muscle only) and
its tendon share; files that do not read are listed in red with the reason.
Beside it the library is posed in 3D by the thesis' model with every
insertion moved along its rest line to the chosen stretch, the selected
muscle opaque and the others faint, and the selected muscle's length and
volume at that stretch against its rest values. Every figure comes from
:mod:`pipeline.model.library`. The table follows the study: an export from
the Slice planes tab refreshes it.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QBrush, QColor
from PySide6.QtWidgets import (
    QAbstractItemView,
    QComboBox,
    QDoubleSpinBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPushButton,
    QSplitter,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from app.document import StudyDocument
from pipeline.errors import MuscleBenchError
from pipeline.model.library import Library, pose_library, summarise_library
from pipeline.model.measures import measure_stack, pose_mesh
from pipeline.model.pose import MODES
from pipeline.model.wireframe import build_wireframe
from widgets.mesh_view import MeshView

COLUMNS = ("Muscle", "Planes", "Length mm", "Volume mm³", "Muscle mm³", "Tendon", "File")
#: Lateral and longitudinal resolution of the preview and of the volumes.
RESOLUTION = 20
FAINT = 0.25


class LibraryWorkspace(QWidget):
    """The study's ``.points`` library: a table of its muscles and a posed preview."""

    title = "Library"
    statusText = Signal(str)

    def __init__(self, document: StudyDocument, parent: QWidget | None = None):
        super().__init__(parent)
        self.document = document
        self.library = Library([], [], [])
        self._wireframes: list = []

        self.folder_label = QLabel(self)
        self.folder_label.setWordWrap(True)
        self.refresh_button = QPushButton("Refresh", self)
        self.table = QTableWidget(0, len(COLUMNS), self)
        self.table.setHorizontalHeaderLabels(COLUMNS)
        self.table.verticalHeader().setVisible(False)
        self.table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        header = self.table.horizontalHeader()
        for col in range(len(COLUMNS) - 1):
            header.setSectionResizeMode(col, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(len(COLUMNS) - 1, QHeaderView.ResizeMode.Stretch)
        self.view = MeshView(self, lighting="headlight", gradient_background=False)
        self.view.setMinimumSize(320, 240)
        self.stretch = QDoubleSpinBox(self)
        self.stretch.setRange(0.5, 1.6)
        self.stretch.setSingleStep(0.05)
        self.stretch.setDecimals(2)
        self.stretch.setValue(1.0)
        self.stretch.setSuffix(" × rest length")
        self.stretch.setToolTip("Pose every muscle with its insertion moved along its rest line to this length")
        self.mode = QComboBox(self)
        self.mode.addItems(list(MODES))
        self.mode.setToolTip("default: the tendon keeps its shape; thesis: every slice bulges")
        self.measure_label = QLabel(self)
        self.measure_label.setWordWrap(True)

        left = QWidget(self)
        rows = QVBoxLayout(left)
        rows.setContentsMargins(0, 0, 0, 0)
        top = QHBoxLayout()
        top.addWidget(self.folder_label, 1)
        top.addWidget(self.refresh_button)
        rows.addLayout(top)
        rows.addWidget(self.table, 1)
        right = QWidget(self)
        box = QVBoxLayout(right)
        box.setContentsMargins(0, 0, 0, 0)
        controls = QHBoxLayout()
        controls.addWidget(QLabel("Posed at", right))
        controls.addWidget(self.stretch)
        controls.addWidget(QLabel("mode", right))
        controls.addWidget(self.mode)
        controls.addStretch(1)
        box.addLayout(controls)
        box.addWidget(self.view, 1)
        box.addWidget(self.measure_label)
        splitter = QSplitter(Qt.Orientation.Horizontal, self)
        splitter.addWidget(left)
        splitter.addWidget(right)
        splitter.setStretchFactor(0, 1)
        splitter.setStretchFactor(1, 1)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(splitter)

        self.refresh_button.clicked.connect(self.refresh)
        self.table.itemSelectionChanged.connect(self.show_pose)
        self.stretch.valueChanged.connect(self.show_pose)
        self.mode.currentIndexChanged.connect(self.show_pose)
        document.pointsChanged.connect(lambda _name: self.refresh())
        self.refresh()

    # -- state ------------------------------------------------------------
    def muscle_names(self) -> list[str]:
        """The library's muscles, in the table's order."""
        return [e.name for e in self.library.entries]

    def selected_muscle(self) -> str | None:
        rows = self.table.selectionModel().selectedRows()
        if not rows or rows[0].row() >= len(self.library.entries):
            return None
        return self.library.entries[rows[0].row()].name

    def select_muscle(self, name: str) -> None:
        """Select muscle ``name`` in the table (and so in the preview)."""
        names = self.muscle_names()
        if name not in names:
            raise MuscleBenchError(f"the library has no muscle {name!r} (it has {', '.join(names) or 'none'})")
        self.table.selectRow(names.index(name))

    # -- refresh ----------------------------------------------------------
    def refresh(self) -> None:
        """Read the study's ``points/`` folder again and show it."""
        folder = self.document.study.points_dir
        try:
            self.library = summarise_library(folder, lat=RESOLUTION, long=RESOLUTION)
            self._wireframes = [build_wireframe(m, lat=RESOLUTION, long=RESOLUTION) for m in self.library.muscles]
        except MuscleBenchError as exc:
            self.library, self._wireframes = Library([], [], []), []
            self.document.message.emit(f"Library: {exc}")
        n = len(self.library.entries)
        if n or self.library.errors:
            broken = f", {len(self.library.errors)} that do not read" if self.library.errors else ""
            self.folder_label.setText(f"{folder}: {n} muscle(s){broken}")
        else:
            self.folder_label.setText(
                f"{folder}: no .points files yet. Slice a muscle on the Slice planes tab and export it."
            )
        self._fill_table()
        if n and not self.table.selectionModel().selectedRows():
            self.table.selectRow(0)
        self.show_pose()

    def _fill_table(self) -> None:
        wanted = self.selected_muscle()
        self.table.blockSignals(True)
        self.table.clearSelection()
        entries, errors = self.library.entries, self.library.errors
        self.table.setRowCount(len(entries) + len(errors))
        for r, e in enumerate(entries):
            values = (
                e.name,
                str(e.planes),
                f"{e.length_mm:.1f}",
                f"{e.volume_mm3:,.0f}",
                f"{e.muscle_volume_mm3:,.0f}",
                f"{e.tendon_fraction:.0%}",
                e.path.name,
            )
            for c, text in enumerate(values):
                item = QTableWidgetItem(text)
                if 0 < c < len(values) - 1:
                    item.setTextAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
                item.setToolTip(str(e.path))
                self.table.setItem(r, c, item)
        for r, error in enumerate(errors, start=len(entries)):
            item = QTableWidgetItem(f"{Path(getattr(error, 'path', '?')).name}  (does not read)")
            item.setForeground(QBrush(QColor(200, 50, 50)))
            item.setFlags(Qt.ItemFlag.ItemIsEnabled)
            item.setToolTip(str(error))
            self.table.setItem(r, 0, item)
            message = QTableWidgetItem(str(error))
            message.setFlags(Qt.ItemFlag.ItemIsEnabled)
            self.table.setItem(r, len(COLUMNS) - 1, message)
        if wanted in self.muscle_names():
            self.table.selectRow(self.muscle_names().index(wanted))
        self.table.blockSignals(False)

    # -- preview ----------------------------------------------------------
    def show_pose(self) -> None:
        """Pose the library at the chosen stretch and show it, the selected muscle opaque."""
        for layer in self.view.layers():
            self.view.remove_layer(layer)
        if not self._wireframes:
            self.measure_label.setText("")
            self.view.schedule_render()
            return
        stretch, mode = self.stretch.value(), self.mode.currentText()
        try:
            posed = pose_library(self._wireframes, stretch=stretch, mode=mode)
            rest = pose_library(self._wireframes, stretch=1.0, mode=mode)
        except MuscleBenchError as exc:
            self.measure_label.setText(f"Cannot pose the library: {exc}")
            return
        selected = self.selected_muscle()
        for pose in posed.poses:
            self.view.set_mesh(
                f"muscle: {pose.name}",
                pose_mesh(pose),
                rgb_array="RGB",
                opacity=1.0 if pose.name == selected else FAINT,
            )
        if selected is not None:
            k = self.muscle_names().index(selected)
            now, before = measure_stack(posed)[k], measure_stack(rest)[k]
            change = now.volume_mm3 / before.volume_mm3 - 1
            self.measure_label.setText(
                f"{selected} at {stretch:.2f} × rest length ({mode} mode): length {now.length_mm:.1f} mm "
                f"(rest {before.length_mm:.1f}), volume {now.volume_mm3:,.0f} mm³ "
                f"(rest {before.volume_mm3:,.0f}, {change:+.2%})"
            )
        self.view.reset_camera(view="anterior")

    def close_workspace(self) -> None:
        """Close the 3D view (the study is changing)."""
        self.view.close()

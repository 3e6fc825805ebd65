"""The ``.points`` library of a study: every file with its planes, length and
volume, broken files with their error, and a preview of the muscle model at
rest."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QColor
from PySide6.QtWidgets import (
    QAbstractItemView,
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

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.points import PointsMuscle, read_library

#: Resolution of the rest model used for the volume and the preview.
PREVIEW_LAT = 24
PREVIEW_LONG = 24


@dataclass(frozen=True)
class LibraryEntry:
    """One row of the library: a muscle that loaded, or a file that did not.

    Attributes
    ----------
    name : str
        The muscle (the file's stem).
    path : Path
    muscle : PointsMuscle or None
        None for a broken file.
    volume_mm3 : float
        Volume of the rest model's solid (closed surface with its end caps);
        NaN when the file is broken or the model does not build.
    volume_source : str
        ``"model"``, or ``""`` when there is no volume.
    rest_length_mm : float
        Arc length of the rest model's line of action (NaN when it does not
        build).
    error : str
        Why the file did not load or the model did not build (empty if fine).
    """

    name: str
    path: Path
    muscle: PointsMuscle | None
    volume_mm3: float = float("nan")
    volume_source: str = ""
    error: str = ""
    rest_length_mm: float = float("nan")

    @property
    def n_planes(self) -> int:
        return 0 if self.muscle is None else len(self.muscle.planes)

    @property
    def length_mm(self) -> float:
        """Arc length of the line of action: the rest model's, else the
        polyline through the planes' centroids."""
        if np.isfinite(self.rest_length_mm):
            return self.rest_length_mm
        return float("nan") if self.muscle is None else self.muscle.length_mm


def rest_pose(muscle: PointsMuscle, *, lat: int = PREVIEW_LAT, long: int = PREVIEW_LONG):
    """The muscle model posed at rest (its own origin and insertion)."""
    from pipeline.model.pose import pose
    from pipeline.model.wireframe import build_wireframe

    wireframe = build_wireframe(muscle, lat=lat, long=long)
    return pose(wireframe, wireframe.origin, wireframe.insertion)


def library_entries(folder: str | Path) -> list[LibraryEntry]:
    """Every ``.points`` file of ``folder`` as a :class:`LibraryEntry`, by name.

    A folder that does not exist is an empty library.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    muscles, errors = read_library(folder)
    entries = []
    for muscle in muscles:
        path = folder / f"{muscle.name}.points"
        try:
            from pipeline.model.measures import measure

            rest = measure(rest_pose(muscle))
            entries.append(
                LibraryEntry(muscle.name, path, muscle, rest.volume_mm3, "model", rest_length_mm=rest.length_mm)
            )
        except (MuscleBenchError, ImportError) as exc:
            entries.append(LibraryEntry(muscle.name, path, muscle, error=f"model: {exc}"))
    for exc in errors:
        path = Path(exc.path) if isinstance(exc, FormatError) else folder
        entries.append(LibraryEntry(path.stem, path, None, error=str(exc)))
    return sorted(entries, key=lambda e: e.name.lower())


class LibraryPanel(QWidget):
    """Lists a study's ``.points`` files and previews one as the rest model.

    Signals
    -------
    openRequested(str)
        The user asked to open the muscle of that name (double click or Open).
    """

    openRequested = Signal(str)
    COLUMNS = ("muscle", "planes", "length (mm)", "volume (mm³)", "status")

    def __init__(self, parent: QWidget | None = None, *, preview: bool = True):
        super().__init__(parent)
        self.folder: Path | None = None
        self.entries: list[LibraryEntry] = []
        self.table = QTableWidget(0, len(self.COLUMNS), self)
        self.table.setHorizontalHeaderLabels(self.COLUMNS)
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        self.table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.table.verticalHeader().setVisible(False)
        header = self.table.horizontalHeader()
        header.setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        header.setStretchLastSection(True)
        self.refresh_button = QPushButton("Refresh", self)
        self.open_button = QPushButton("Preview model", self)
        self.summary = QLabel(self)
        self.preview_label = QLabel("Double-click a muscle to preview its model at rest.", self)
        self.preview_label.setWordWrap(True)
        self.preview = None
        if preview:
            from widgets.mesh_view import MeshView

            self.preview = MeshView(self)
            self.preview.setMinimumHeight(180)

        buttons = QHBoxLayout()
        buttons.addWidget(self.refresh_button)
        buttons.addWidget(self.open_button)
        buttons.addStretch(1)
        top = QWidget(self)
        top_layout = QVBoxLayout(top)
        top_layout.setContentsMargins(0, 0, 0, 0)
        top_layout.addWidget(self.table, 1)
        top_layout.addLayout(buttons)
        top_layout.addWidget(self.summary)
        splitter = QSplitter(Qt.Orientation.Vertical, self)
        splitter.addWidget(top)
        bottom = QWidget(self)
        bottom_layout = QVBoxLayout(bottom)
        bottom_layout.setContentsMargins(0, 0, 0, 0)
        bottom_layout.addWidget(self.preview_label)
        if self.preview is not None:
            bottom_layout.addWidget(self.preview, 1)
        splitter.addWidget(bottom)
        splitter.setStretchFactor(0, 1)
        splitter.setStretchFactor(1, 2)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(splitter)

        self.refresh_button.clicked.connect(self.refresh)
        self.open_button.clicked.connect(self._on_open_clicked)
        self.table.cellDoubleClicked.connect(lambda row, _col: self._open_row(row))

    # -- contents ---------------------------------------------------------
    def set_folder(self, folder: str | Path) -> None:
        """List the ``.points`` files of ``folder``."""
        self.folder = Path(folder)
        self.refresh()

    def refresh(self) -> None:
        """Read the folder again."""
        self.entries = library_entries(self.folder) if self.folder is not None else []
        self.table.setRowCount(len(self.entries))
        for row, e in enumerate(self.entries):
            broken = e.muscle is None
            values = (
                e.name,
                "" if broken else str(e.n_planes),
                "" if broken else f"{e.length_mm:.1f}",
                "" if broken or e.volume_source != "model" else f"{e.volume_mm3:.0f}",
                e.error if broken else ("ok" if not e.error else e.error),
            )
            for col, text in enumerate(values):
                item = QTableWidgetItem(text)
                if col in (1, 2, 3):
                    item.setTextAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
                if broken:
                    item.setForeground(QColor(190, 30, 30))
                item.setToolTip(e.error or str(e.path))
                self.table.setItem(row, col, item)
        good = sum(e.muscle is not None for e in self.entries)
        self.summary.setText(f"{good} muscle(s), {len(self.entries) - good} broken file(s) in {self.folder}")

    def entry(self, name: str) -> LibraryEntry | None:
        return next((e for e in self.entries if e.name == name), None)

    # -- preview ----------------------------------------------------------
    def show_model(self, name: str) -> None:
        """Show muscle ``name``'s model posed at rest in the preview.

        Raises
        ------
        MuscleBenchError
            For a broken file or a muscle the model cannot build.
        """
        e = self.entry(name)
        if e is None:
            raise MuscleBenchError(f"library: no muscle named {name!r} in {self.folder}")
        if e.muscle is None:
            raise MuscleBenchError(e.error)
        from pipeline.model.measures import pose_mesh

        mesh = pose_mesh(rest_pose(e.muscle))
        self.preview_label.setText(
            f"{e.name}: model at rest, {PREVIEW_LONG} x {PREVIEW_LAT} vertices, length {e.length_mm:.1f} mm, "
            f"volume {e.volume_mm3:.0f} mm³ (muscle red, tendon grey-blue)"
        )
        if self.preview is not None:
            self.preview.set_mesh("model", mesh, rgb_array="RGB")
            self.preview.set_polyline("line of action", e.muscle.centroids, color=(1.0, 0.85, 0.1), width=3)
            self.preview.reset_camera(view="anterior")

    def _selected_name(self) -> str | None:
        rows = self.table.selectionModel().selectedRows()
        return self.entries[rows[0].row()].name if rows else None

    def _on_open_clicked(self) -> None:
        name = self._selected_name()
        if name is not None:
            self.openRequested.emit(name)

    def _open_row(self, row: int) -> None:
        if 0 <= row < len(self.entries):
            self.openRequested.emit(self.entries[row].name)

    def close_panel(self) -> None:
        """Close the preview's VTK interactor."""
        if self.preview is not None:
            self.preview.close()

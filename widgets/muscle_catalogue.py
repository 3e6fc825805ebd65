"""Step 1 of outlining, the anatomy reference: the muscle catalogue, the user's
notes and reference images for the selected muscle.

The catalogue is the thesis' Tables 1.1 (muscles modelled dynamically) and
1.2 (measured, not modelled), given as entries with ``name``, ``origin``,
``insertion`` and ``modelled``. A study muscle that names a catalogue
muscle (:func:`match_catalogue`: "biceps" is Biceps brachii) takes its row,
and one that names a head of it ("triceps long") is a row under it, so no
muscle is listed twice; the others are added below the catalogue. Selecting a row emits
``muscleSelected``. Notes and reference images belong to the study, so this
widget only shows them and emits what the user asked for
(``notesEdited``, ``referenceImagesAdded``); the workspace stores them.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QSize, Qt, QTimer, Signal
from PySide6.QtGui import QIcon, QPixmap
from PySide6.QtWidgets import (
    QAbstractItemView,
    QDialog,
    QFileDialog,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QPlainTextEdit,
    QPushButton,
    QScrollArea,
    QSplitter,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

COLUMNS = ("Muscle", "Origin", "Insertion", "Modelled")
IMAGE_FILTER = "Images (*.png *.jpg *.jpeg *.tif *.tiff *.bmp)"
NOTES_DEBOUNCE_MS = 600


def match_catalogue(catalogue: list[str], study: list[str]) -> dict[str, tuple[str, str]]:
    """Which catalogue muscle each study muscle is, and which head of it.

    Returns ``{study name: (catalogue name, head)}`` (head ``""`` for the
    whole muscle) for the study muscles that name a catalogue muscle: the
    same name in any case, the catalogue name followed by a head
    ("pectoralis major clavicular"), or its first word when no other
    catalogue muscle starts with it ("biceps", "triceps long"). The others
    are left out.
    """
    lower = {c.lower(): c for c in catalogue}
    first: dict[str, list[str]] = {}
    for c in catalogue:
        first.setdefault(c.lower().split()[0], []).append(c)
    out: dict[str, tuple[str, str]] = {}
    for name in study:
        key = " ".join(name.lower().split())
        if key in lower:
            out[name] = (lower[key], "")
            continue
        prefix = max((c for c in lower if key.startswith(c + " ")), key=len, default=None)
        if prefix is not None:
            out[name] = (lower[prefix], name.split(None, len(prefix.split()))[-1])
            continue
        word, _, rest = key.partition(" ")
        if len(first.get(word, [])) == 1:
            out[name] = (first[word][0], rest)
    return out


class MuscleCatalogueWidget(QWidget):
    """The catalogue table over the notes and reference images of the selected muscle.

    Parameters
    ----------
    entries : list of dict
        Catalogue rows with keys ``name``, ``origin``, ``insertion``,
        ``modelled`` (bool) and optionally ``table`` ("1.1" or "1.2").

    Signals
    -------
    muscleSelected(name)
    notesEdited(name, text)
        Debounced while the user types, and at once when the selection changes.
    referenceImagesAdded(name, paths)
        Image files the user picked to attach to muscle ``name``.
    """

    muscleSelected = Signal(str)
    notesEdited = Signal(str, str)
    referenceImagesAdded = Signal(str, list)

    def __init__(self, entries: list[dict], parent: QWidget | None = None):
        super().__init__(parent)
        self.entries = [dict(e) for e in entries]
        self._study_muscles: list[str] = []
        self._matches: dict[str, tuple[str, str]] = {}
        self._muscle = ""
        self._notes_muscle = ""

        self.table = QTableWidget(0, len(COLUMNS), self)
        self.table.setHorizontalHeaderLabels(COLUMNS)
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        self.table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.table.verticalHeader().setVisible(False)
        self.table.setWordWrap(False)
        header = self.table.horizontalHeader()
        header.setSectionResizeMode(0, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(1, QHeaderView.ResizeMode.Stretch)
        header.setSectionResizeMode(2, QHeaderView.ResizeMode.Stretch)
        header.setSectionResizeMode(3, QHeaderView.ResizeMode.ResizeToContents)

        self.title = QLabel(self)
        self.title.setStyleSheet("font-weight: bold")
        self.notes = QPlainTextEdit(self)
        self.notes.setPlaceholderText(
            "Your notes on this muscle: where it starts, what it touches, what to watch for (saved in the study)"
        )
        self.images = QListWidget(self)
        self.images.setViewMode(QListWidget.ViewMode.IconMode)
        self.images.setIconSize(QSize(96, 96))
        self.images.setResizeMode(QListWidget.ResizeMode.Adjust)
        self.images.setMaximumHeight(124)
        self.images.setToolTip("Your reference images for this muscle (double-click to enlarge)")
        self.add_images_button = QPushButton("Add reference images...", self)

        lower = QWidget(self)
        box = QVBoxLayout(lower)
        box.setContentsMargins(0, 0, 0, 0)
        box.addWidget(self.title)
        box.addWidget(QLabel("Notes", lower))
        box.addWidget(self.notes, 1)
        row = QHBoxLayout()
        row.addWidget(QLabel("Reference images", lower))
        row.addStretch(1)
        row.addWidget(self.add_images_button)
        box.addLayout(row)
        box.addWidget(self.images)
        splitter = QSplitter(Qt.Orientation.Vertical, self)
        splitter.addWidget(self.table)
        splitter.addWidget(lower)
        splitter.setStretchFactor(0, 3)
        splitter.setStretchFactor(1, 2)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(splitter)

        self._notes_timer = QTimer(self)
        self._notes_timer.setSingleShot(True)
        self._notes_timer.setInterval(NOTES_DEBOUNCE_MS)
        self._notes_timer.timeout.connect(self._emit_notes)
        self.notes.textChanged.connect(self._notes_timer.start)
        self.table.itemSelectionChanged.connect(self._on_table_selection_changed)
        self.add_images_button.clicked.connect(self._on_add_images_clicked)
        self.images.itemDoubleClicked.connect(self._on_image_double_clicked)
        self._fill()
        self._set_enabled_for_muscle()

    # -- rows -------------------------------------------------------------
    def muscle_names(self) -> list[str]:
        """Every row's muscle, catalogue first (a head under its muscle), then the study's own."""
        return [self._row_muscle(r) for r in range(self.table.rowCount())]

    def _row_muscle(self, row: int) -> str:
        return self.table.item(row, 0).data(Qt.ItemDataRole.UserRole)

    def set_study_muscles(self, names: list[str]) -> None:
        """Show the study's muscles: in their catalogue row, as a head under it, or below the catalogue.

        A study muscle that is a whole catalogue muscle takes its row under
        the study's name (which names its outline file).
        """
        names = sorted(set(names))
        self._matches = match_catalogue([e["name"] for e in self.entries], names)
        self._study_muscles = [n for n in names if n not in self._matches]
        self._fill()

    def _fill(self) -> None:
        self.table.blockSignals(True)
        whole = {c: n for n, (c, head) in self._matches.items() if not head}
        heads: dict[str, list[tuple[str, str]]] = {}
        for n, (c, head) in sorted(self._matches.items()):
            if head:
                heads.setdefault(c, []).append((n, head))
        rows = []  # (muscle, shown name, origin, insertion, modelled, table)
        for e in self.entries:
            name = e["name"]
            muscle = whole.get(name, name)
            shown = name if muscle == name else f"{name} ({muscle})"
            modelled = "yes" if e.get("modelled") else "no"
            rows.append((muscle, shown, e.get("origin", ""), e.get("insertion", ""), modelled, e.get("table", "")))
            for n, head in heads.get(name, []):
                rows.append((n, f"    {head} head ({n})", f"(a head of {name})", "", "", ""))
        rows += [(n, n, "(in this study)", "", "", "") for n in self._study_muscles]
        self.table.setRowCount(len(rows))
        for r, (muscle, shown, origin, insertion, modelled, table) in enumerate(rows):
            for c, text in enumerate((shown, origin, insertion, modelled)):
                item = QTableWidgetItem(str(text))
                item.setData(Qt.ItemDataRole.UserRole, muscle)
                item.setToolTip(
                    f"{shown}: origin {origin}; insertion {insertion}" + (f" (thesis Table {table})" if table else "")
                )
                self.table.setItem(r, c, item)
        self.table.blockSignals(False)
        self._select_row(self._muscle)

    def _select_row(self, name: str) -> None:
        self.table.blockSignals(True)
        self.table.clearSelection()
        for r in range(self.table.rowCount()):
            if self._row_muscle(r) == name:
                self.table.selectRow(r)
                self.table.scrollToItem(self.table.item(r, 0))
                break
        self.table.blockSignals(False)

    def select_muscle(self, name: str) -> None:
        """Show ``name`` as selected (emits nothing)."""
        self.flush_notes()
        self._muscle = name
        self._select_row(name)
        self.title.setText(name or "No muscle selected")
        self._set_enabled_for_muscle()

    @property
    def muscle(self) -> str:
        return self._muscle

    def _set_enabled_for_muscle(self) -> None:
        on = bool(self._muscle)
        self.notes.setEnabled(on)
        self.add_images_button.setEnabled(on)

    # -- notes and images -------------------------------------------------
    def set_notes(self, text: str) -> None:
        """Show the notes of the selected muscle (emits nothing)."""
        self._notes_timer.stop()
        self.notes.blockSignals(True)
        self.notes.setPlainText(text)
        self.notes.blockSignals(False)
        self._notes_muscle = self._muscle

    def flush_notes(self) -> None:
        """Emit the notes being typed now, if any are pending."""
        if self._notes_timer.isActive():
            self._notes_timer.stop()
            self._emit_notes()

    def _emit_notes(self) -> None:
        if self._notes_muscle:
            self.notesEdited.emit(self._notes_muscle, self.notes.toPlainText())

    def set_reference_images(self, paths: list[Path]) -> None:
        """Show ``paths`` as thumbnails."""
        self.images.clear()
        for path in paths:
            pixmap = QPixmap(str(path))
            icon = (
                QIcon(
                    pixmap.scaled(
                        96, 96, Qt.AspectRatioMode.KeepAspectRatio, Qt.TransformationMode.SmoothTransformation
                    )
                )
                if not pixmap.isNull()
                else QIcon()
            )
            item = QListWidgetItem(icon, Path(path).name)
            item.setData(Qt.ItemDataRole.UserRole, str(path))
            item.setToolTip(str(path))
            self.images.addItem(item)

    # -- slots ------------------------------------------------------------
    def _on_table_selection_changed(self) -> None:
        rows = self.table.selectionModel().selectedRows()
        if rows:
            name = self._row_muscle(rows[0].row())
            if name != self._muscle:
                self.muscleSelected.emit(name)

    def _on_add_images_clicked(self) -> None:
        paths, _ = QFileDialog.getOpenFileNames(self, f"Reference images for {self._muscle}", "", IMAGE_FILTER)
        if paths and self._muscle:
            self.referenceImagesAdded.emit(self._muscle, list(paths))

    def _on_image_double_clicked(self, item: QListWidgetItem) -> None:
        path = item.data(Qt.ItemDataRole.UserRole)
        dialog = QDialog(self)
        dialog.setWindowTitle(Path(path).name)
        dialog.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
        label = QLabel(dialog)
        label.setPixmap(QPixmap(path))
        scroll = QScrollArea(dialog)
        scroll.setWidget(label)
        QVBoxLayout(dialog).addWidget(scroll)
        dialog.resize(900, 700)
        dialog.open()

"""A table editor for the keyframes of a trajectory, and a form for any
registered trajectory type (:class:`TrajectoryForm`).

One row per keyframe: its time and the origin and insertion positions (mm),
plus the two patch rotations (x-y-z Euler degrees) when the keyframes have
them. Rows are added, deleted, and moved by editing their values. Every
valid edit emits :attr:`KeyframeEditor.keyframesChanged` with the new list;
an invalid one (a non-number, times out of order, fewer than two rows) is
named in the editor's message line and nothing is emitted, so the last
valid trajectory keeps playing.

Loading and saving CSV files is asked for with :attr:`loadRequested` and
:attr:`saveRequested`; the owner picks the file and calls
:meth:`KeyframeEditor.load_csv` / :meth:`KeyframeEditor.save_csv`, which
raise :class:`pipeline.errors.MuscleBenchError` on bad files.
"""

from __future__ import annotations

import math
from pathlib import Path

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QAbstractItemView,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QLineEdit,
    QPushButton,
    QStackedWidget,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from pipeline.errors import MuscleBenchError
from pipeline.model.trajectory import (
    POSITION_COLUMNS,
    REGISTRY,
    ROTATION_COLUMNS,
    Field,
    Keyframe,
    Trajectory,
    TrajectoryChoice,
    build_trajectory,
    read_keyframes_csv,
    trajectory_types,
    write_keyframes_csv,
)


def _cells(k: Keyframe, rotations: bool) -> list[float]:
    values = [k.time, *k.origin, *k.insertion]
    if rotations:
        values += [*(k.origin_euler_deg or (0.0, 0.0, 0.0)), *(k.insertion_euler_deg or (0.0, 0.0, 0.0))]
    return values


class KeyframeEditor(QWidget):
    """Edit keyframes in a table.

    Signals
    -------
    keyframesChanged(list)
        A valid list of :class:`pipeline.model.trajectory.Keyframe` after an edit.
    currentKeyframeChanged(int)
        The selected row (-1: none), for a view to highlight.
    loadRequested(), saveRequested()
        The Load / Save CSV buttons.
    """

    keyframesChanged = Signal(list)
    currentKeyframeChanged = Signal(int)
    loadRequested = Signal()
    saveRequested = Signal()

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self._rotations = False
        self._filling = False
        self.table = QTableWidget(0, len(POSITION_COLUMNS), self)
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.table.verticalHeader().setDefaultSectionSize(20)
        self.add_button = QPushButton("Add", self)
        self.add_button.setToolTip("Add a keyframe after the selected one (half-way to the next)")
        self.delete_button = QPushButton("Delete", self)
        self.load_button = QPushButton("Load CSV...", self)
        self.save_button = QPushButton("Save CSV...", self)
        self.message = QLabel(self)
        self.message.setWordWrap(True)
        self.message.setStyleSheet("color: #c03030;")
        buttons = QHBoxLayout()
        for b in (self.add_button, self.delete_button, self.load_button, self.save_button):
            buttons.addWidget(b)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.table, 1)
        layout.addLayout(buttons)
        layout.addWidget(self.message)
        self.add_button.clicked.connect(self.add_keyframe)
        self.delete_button.clicked.connect(self.delete_keyframe)
        self.load_button.clicked.connect(self.loadRequested)
        self.save_button.clicked.connect(self.saveRequested)
        self.table.itemChanged.connect(self._on_table_item_changed)
        self.table.currentCellChanged.connect(lambda row, *_: self.currentKeyframeChanged.emit(row))

    # -- contents -----------------------------------------------------------
    @property
    def columns(self) -> tuple[str, ...]:
        return POSITION_COLUMNS + (ROTATION_COLUMNS if self._rotations else ())

    def set_keyframes(self, keyframes: list[Keyframe]) -> None:
        """Show ``keyframes`` (no signal)."""
        self._rotations = bool(keyframes) and keyframes[0].origin_euler_deg is not None
        self._filling = True
        try:
            self.table.setColumnCount(len(self.columns))
            self.table.setHorizontalHeaderLabels(list(self.columns))
            self.table.setRowCount(len(keyframes))
            for row, k in enumerate(keyframes):
                self._fill_row(row, _cells(k, self._rotations))
        finally:
            self._filling = False
        self.message.clear()

    def _fill_row(self, row: int, values: list[float]) -> None:
        for col, value in enumerate(values):
            self.table.setItem(row, col, QTableWidgetItem(f"{value:.6g}"))

    def keyframes(self) -> list[Keyframe]:
        """The table's keyframes.

        Raises
        ------
        MuscleBenchError
            Naming the row and column of a non-number, or the rows whose
            times are not increasing, or fewer than two rows.
        """
        rows = []
        for row in range(self.table.rowCount()):
            values = []
            for col, name in enumerate(self.columns):
                item = self.table.item(row, col)
                text = item.text().strip() if item is not None else ""
                try:
                    value = float(text)
                except ValueError:
                    raise MuscleBenchError(
                        f"keyframe {row + 1}: expected a number in column {name!r}, got {text!r}"
                    ) from None
                if not math.isfinite(value):
                    raise MuscleBenchError(
                        f"keyframe {row + 1}: expected a finite number in column {name!r}, got {text!r}"
                    )
                values.append(value)
            rows.append(values)
        if len(rows) < 2:
            raise MuscleBenchError(f"keyframes: expected at least 2 keyframes, got {len(rows)}")
        for row in range(1, len(rows)):
            if rows[row][0] <= rows[row - 1][0]:
                raise MuscleBenchError(
                    f"keyframe {row + 1}: expected a time after {rows[row - 1][0]:g} (keyframe {row}), got "
                    f"{rows[row][0]:g}"
                )
        return [
            Keyframe(
                time=v[0],
                origin=tuple(v[1:4]),
                insertion=tuple(v[4:7]),
                origin_euler_deg=tuple(v[7:10]) if self._rotations else None,
                insertion_euler_deg=tuple(v[10:13]) if self._rotations else None,
            )
            for v in rows
        ]

    # -- edits --------------------------------------------------------------
    def add_keyframe(self) -> None:
        """Insert a keyframe after the selected row: half-way (in time and
        position) to the next one, or one time step after the last."""
        n = self.table.rowCount()
        row = self.table.currentRow() if self.table.currentRow() >= 0 else n - 1
        values = [self._value(row, c) for c in range(len(self.columns))] if n else [0.0] * len(self.columns)
        if 0 <= row < n - 1:
            following = [self._value(row + 1, c) for c in range(len(self.columns))]
            values = [0.5 * (a + b) for a, b in zip(values, following)]
        elif n >= 2:
            values[0] += self._value(n - 1, 0) - self._value(n - 2, 0)
        elif n == 1:
            values[0] += 1.0
        self._filling = True
        try:
            self.table.insertRow(row + 1)
            self._fill_row(row + 1, values)
        finally:
            self._filling = False
        self.table.setCurrentCell(row + 1, 0)
        self._emit_if_valid()

    def delete_keyframe(self) -> None:
        """Delete the selected row."""
        row = self.table.currentRow()
        if row < 0:
            return
        self.table.removeRow(row)
        self._emit_if_valid()

    def _value(self, row: int, col: int) -> float:
        item = self.table.item(row, col)
        try:
            return float(item.text())
        except (AttributeError, ValueError):
            return 0.0

    def _on_table_item_changed(self, _item) -> None:
        if not self._filling:
            self._emit_if_valid()

    def _emit_if_valid(self) -> None:
        try:
            keyframes = self.keyframes()
        except MuscleBenchError as exc:
            self.message.setText(str(exc))
            return
        self.message.clear()
        self.keyframesChanged.emit(keyframes)

    # -- files --------------------------------------------------------------
    def load_csv(self, path: str | Path) -> list[Keyframe]:
        """Read a keyframe CSV into the table and emit ``keyframesChanged``."""
        keyframes = read_keyframes_csv(path)
        self.set_keyframes(keyframes)
        self.keyframesChanged.emit(keyframes)
        return keyframes

    def save_csv(self, path: str | Path) -> Path:
        """Write the table's keyframes as CSV (atomic)."""
        return write_keyframes_csv(path, self.keyframes())


class TrajectoryForm(QWidget):
    """A form for any registered trajectory type (:data:`pipeline.model.trajectory.REGISTRY`).

    A kind box lists the types (those that drive what :meth:`set_drives`
    says); the rows below are the chosen type's fields, made from their
    :class:`~pipeline.model.trajectory.Field` kinds. :meth:`values` gives
    the typed field values and :meth:`trajectory` builds the trajectory from
    them, with no SPEC string in between.

    Signals
    -------
    kindChanged(str)
        The chosen type's registry name.
    browseRequested(str)
        A file field's "..." button, with the field's name: the owner picks a
        file and calls :meth:`set_value`.
    """

    kindChanged = Signal(str)
    browseRequested = Signal(str)

    def __init__(self, parent: QWidget | None = None, *, drives: str = "ends"):
        super().__init__(parent)
        self.kind_box = QComboBox(self)
        self._stack = QStackedWidget(self)
        self._editors: dict[str, dict[str, QWidget]] = {}
        self._coordinates: list[str] = []
        layout = QFormLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addRow("Kind", self.kind_box)
        layout.addRow(self._stack)
        for kind in REGISTRY.values():
            page = QWidget(self._stack)
            form = QFormLayout(page)
            form.setContentsMargins(0, 0, 0, 0)
            editors = {}
            for f in kind.fields:
                editor, row = self._editor(f, page)
                editors[f.name] = editor
                form.addRow(f.label, row)
            self._editors[kind.name] = editors
            self._stack.addWidget(page)
        self.kind_box.currentIndexChanged.connect(self._on_kind_changed)
        self.set_drives(drives)

    def _editor(self, f: Field, parent: QWidget):
        if f.kind == "float":
            spin = QDoubleSpinBox(parent)
            spin.setDecimals(3)
            spin.setRange(f.minimum if f.minimum is not None else -1e6, f.maximum if f.maximum is not None else 1e6)
            spin.setSingleStep(0.05 if (f.maximum or 0) <= 10 else 5.0)
            spin.setValue(float(f.default))
            return spin, spin
        if f.kind == "bool":
            box = QCheckBox(parent)
            box.setChecked(bool(f.default))
            return box, box
        if f.kind == "coordinate":
            box = QComboBox(parent)
            return box, box
        edit = QLineEdit(",".join(f"{v:g}" for v in f.default) if f.kind == "vec3" else str(f.default), parent)
        if f.kind != "file":
            return edit, edit
        row = QWidget(parent)
        h = QHBoxLayout(row)
        h.setContentsMargins(0, 0, 0, 0)
        browse = QPushButton("...", row)
        browse.clicked.connect(lambda *_, name=f.name: self.browseRequested.emit(name))
        h.addWidget(edit, 1)
        h.addWidget(browse)
        return edit, row

    # -- kinds ----------------------------------------------------------------
    def set_drives(self, drives: str) -> None:
        """List the types that drive ``drives`` ("ends" or "coordinates")."""
        current = self.kind()
        self.kind_box.blockSignals(True)
        self.kind_box.clear()
        for kind in trajectory_types(drives):
            self.kind_box.addItem(kind.name, kind.name)
            self.kind_box.setItemData(self.kind_box.count() - 1, kind.summary, Qt.ItemDataRole.ToolTipRole)
        index = self.kind_box.findData(current)
        self.kind_box.setCurrentIndex(max(index, 0))
        self.kind_box.blockSignals(False)
        self._on_kind_changed()

    def kind(self) -> str | None:
        return self.kind_box.currentData()

    def set_kind(self, name: str) -> None:
        index = self.kind_box.findData(name)
        if index < 0:
            raise MuscleBenchError(f"trajectory: expected a kind among {[k for k in self._editors]}, got {name!r}")
        self.kind_box.setCurrentIndex(index)

    def _on_kind_changed(self, *_):
        name = self.kind()
        if name is not None:
            self._stack.setCurrentIndex(list(self._editors).index(name))
            self.kindChanged.emit(name)

    def set_coordinates(self, names: list[str]) -> None:
        """The coordinates a ``coordinate`` field offers (a model's)."""
        self._coordinates = list(names)
        for editors in self._editors.values():
            for name, editor in editors.items():
                if isinstance(editor, QComboBox):
                    current = editor.currentText()
                    editor.clear()
                    editor.addItems(self._coordinates)
                    if current in self._coordinates:
                        editor.setCurrentText(current)

    # -- values -------------------------------------------------------------
    def editor(self, field: str) -> QWidget:
        """The current type's editor of ``field``."""
        return self._editors[self.kind()][field]

    def set_value(self, field: str, value) -> None:
        """Set a field of the current type."""
        editor = self.editor(field)
        if isinstance(editor, QDoubleSpinBox):
            editor.setValue(float(value))
        elif isinstance(editor, QCheckBox):
            editor.setChecked(bool(value))
        elif isinstance(editor, QComboBox):
            editor.setCurrentText(str(value))
        elif isinstance(value, (list, tuple)):
            editor.setText(",".join(f"{v:g}" for v in value))
        else:
            editor.setText(str(value))

    def values(self) -> dict:
        """The current type's field values, typed.

        Raises
        ------
        MuscleBenchError
            A vector that is not three finite numbers, an empty file or coordinate.
        """
        kind = REGISTRY[self.kind()]
        out = {}
        for f in kind.fields:
            editor = self._editors[kind.name][f.name]
            if isinstance(editor, QDoubleSpinBox):
                out[f.name] = editor.value()
            elif isinstance(editor, QCheckBox):
                out[f.name] = editor.isChecked()
            elif isinstance(editor, QComboBox):
                if not editor.currentText():
                    raise MuscleBenchError(
                        f"trajectory {kind.name}: expected a {f.label.lower()}, got none (open a model)"
                    )
                out[f.name] = editor.currentText()
            elif f.kind == "vec3":
                text = editor.text()
                try:
                    vector = [float(v) for v in text.split(",")]
                except ValueError:
                    vector = []
                if len(vector) != 3 or not all(math.isfinite(v) for v in vector):
                    raise MuscleBenchError(f"trajectory {kind.name}: expected {f.label} as x,y,z numbers, got {text!r}")
                out[f.name] = tuple(vector)
            else:
                if not editor.text().strip():
                    raise MuscleBenchError(f"trajectory {kind.name}: expected a {f.label} file, got none chosen")
                out[f.name] = editor.text().strip()
        return out

    def choice(self) -> TrajectoryChoice:
        """The type and values, to build per muscle (:class:`~pipeline.model.trajectory.TrajectoryChoice`)."""
        return TrajectoryChoice(self.kind(), self.values())

    def trajectory(self, *, rest_origin=None, rest_insertion=None) -> Trajectory:
        """The trajectory the form describes (for ends: about the given rest ends)."""
        return build_trajectory(self.kind(), self.values(), rest_origin=rest_origin, rest_insertion=rest_insertion)

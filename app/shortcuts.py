"""The keyboard shortcuts of the slice editor, and the sheet under Help that lists them.

:data:`SHORTCUTS` is the single source: the workspace builds its actions'
shortcuts from it, and :class:`ShortcutsDialog` shows it, so the sheet
cannot disagree with the keys.
"""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtGui import QKeySequence
from PySide6.QtWidgets import (
    QAbstractItemView,
    QDialog,
    QDialogButtonBox,
    QHeaderView,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

#: (action name, key sequence, group, what it does)
SHORTCUTS: list[tuple[str, str, str, str]] = [
    ("seed", "S", "Tools", "Seed: click inside a muscle for its rough outline"),
    (
        "tendon_colour",
        "K",
        "Tools",
        "Tendon colour: click the light tendon; outlines and propagation take that colour in too (Step 2)",
    ),
    ("vertex", "V", "Tools", "Edit vertices: drag a handle; double-click an edge to insert; Ctrl+click to delete"),
    ("lasso_add", "L", "Tools", "Lasso add: draw around an area to add (lighter tendon)"),
    ("lasso_subtract", "Shift+L", "Tools", "Lasso subtract: draw around an area to remove (a vessel)"),
    ("brush", "B", "Tools", "Brush: paint the stroke into the outline (radius in the Refine panel)"),
    ("brush_erase", "Shift+B", "Tools", "Brush erase: rub the stroke out of the outline"),
    ("cut", "C", "Tools", "Cut: draw a line across a join; the seed's side is kept"),
    ("tendon", "T", "Tools", "Tendon: draw around the tendon part of the outline"),
    ("propagate_forward", "]", "Outline", "Propagate the outline to the next (inferior) slice"),
    ("propagate_backward", "[", "Outline", "Propagate the outline to the previous (superior) slice"),
    ("interpolate", "I", "Outline", "Interpolate the slices between edited ones"),
    ("erase_islands", "E", "Outline", "Erase islands: keep the largest part"),
    ("fill_holes", "H", "Outline", "Fill holes"),
    ("smooth", "M", "Outline", "Smooth the border"),
    ("simplify", "Y", "Outline", "Simplify the polygon"),
    ("delete_outline", "Ctrl+Delete", "Outline", "Delete this slice's outline"),
    ("show_all", "A", "View", "Show every muscle's outline, each in its colour"),
    ("previous_slice", "PgUp", "View", "Previous slice (also Up, or the wheel)"),
    ("next_slice", "PgDown", "View", "Next slice (also Down, or the wheel)"),
    ("fit", "F", "View", "Fit the slice to the window; Ctrl+wheel zooms, right-drag pans"),
    ("undo", "Ctrl+Z", "Edit", "Undo (every edit, whatever the workspace)"),
    ("redo", "Ctrl+Shift+Z", "Edit", "Redo"),
]


def shortcut(name: str) -> QKeySequence:
    """The key sequence of action ``name`` in :data:`SHORTCUTS`."""
    for action, keys, _, _ in SHORTCUTS:
        if action == name:
            return QKeySequence(keys)
    raise KeyError(f"no shortcut named {name!r}")


class ShortcutsDialog(QDialog):
    """A table of every shortcut: key, group, what it does."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.setWindowTitle("Keyboard shortcuts")
        self.table = QTableWidget(len(SHORTCUTS), 3, self)
        self.table.setHorizontalHeaderLabels(["Key", "Group", "Action"])
        self.table.verticalHeader().setVisible(False)
        self.table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        for row, (_, keys, group, text) in enumerate(SHORTCUTS):
            native = QKeySequence(keys).toString(QKeySequence.SequenceFormat.NativeText) or keys
            for col, value in enumerate((native, group, text)):
                item = QTableWidgetItem(value)
                if col == 0:
                    item.setTextAlignment(Qt.AlignmentFlag.AlignCenter)
                self.table.setItem(row, col, item)
        header = self.table.horizontalHeader()
        header.setSectionResizeMode(0, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(1, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(2, QHeaderView.ResizeMode.Stretch)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Close, self)
        buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addWidget(self.table)
        layout.addWidget(buttons)
        self.resize(640, 620)


def show_shortcuts(parent: QWidget | None = None) -> ShortcutsDialog:
    """Open the shortcuts sheet (non-modal) and return it."""
    dialog = ShortcutsDialog(parent)
    dialog.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
    dialog.show()
    return dialog

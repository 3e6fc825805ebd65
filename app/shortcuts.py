"""The keyboard shortcuts of the workbench, and the sheet under Help (F1) that lists them.

:data:`SHORTCUTS` is the single source: the window and the workspaces build
their actions' shortcuts from it, and :class:`ShortcutsDialog` shows it, so
the sheet cannot disagree with the keys. A key belongs to one tab or to
every tab; within one, it means one thing.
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

#: Where a key works: the tab it belongs to, or everywhere. One key may mean
#: two things only in two different tabs.
EVERYWHERE = "Everywhere"
OUTLINE = "Outline tab"
PLANES = "Slice planes tab"
TIMELINE = "Timeline tab"

#: (action name, key sequence, where: group, what it does)
SHORTCUTS: list[tuple[str, str, str, str]] = [
    ("seed", "S", f"{OUTLINE}: tools", "Seed: click inside a muscle for its rough outline"),
    (
        "tendon_colour",
        "K",
        f"{OUTLINE}: tools",
        "Tendon colour: click the light tendon; outlines and propagation take that colour in too (Step 2)",
    ),
    (
        "vertex",
        "V",
        f"{OUTLINE}: tools",
        "Edit vertices: drag a handle; double-click an edge to insert; Ctrl+click to delete",
    ),
    ("lasso_add", "L", f"{OUTLINE}: tools", "Lasso add: draw around an area to add (lighter tendon)"),
    ("lasso_subtract", "Shift+L", f"{OUTLINE}: tools", "Lasso subtract: draw around an area to remove (a vessel)"),
    ("brush", "B", f"{OUTLINE}: tools", "Brush: paint the stroke into the outline (radius in the Refine panel)"),
    ("brush_erase", "Shift+B", f"{OUTLINE}: tools", "Brush erase: rub the stroke out of the outline"),
    ("cut", "C", f"{OUTLINE}: tools", "Cut: draw a line across a join; the seed's side is kept"),
    ("tendon", "T", f"{OUTLINE}: tools", "Tendon: draw around the tendon part of the outline"),
    ("propagate_forward", "]", f"{OUTLINE}: edits", "Propagate the outline to the next (inferior) slice"),
    ("propagate_backward", "[", f"{OUTLINE}: edits", "Propagate the outline to the previous (superior) slice"),
    ("interpolate", "I", f"{OUTLINE}: edits", "Interpolate the slices between edited ones"),
    ("erase_islands", "E", f"{OUTLINE}: edits", "Erase islands: keep the largest part"),
    ("fill_holes", "H", f"{OUTLINE}: edits", "Fill holes"),
    ("smooth", "M", f"{OUTLINE}: edits", "Smooth the border"),
    ("simplify", "Y", f"{OUTLINE}: edits", "Simplify the polygon"),
    ("delete_outline", "Ctrl+Delete", f"{OUTLINE}: edits", "Delete this slice's outline"),
    ("show_all", "A", f"{OUTLINE}: view", "All muscles: show every muscle's outline, each in its colour"),
    ("fit", "F", f"{OUTLINE}: view", "Fit the slice to the window; Ctrl+wheel zooms, right-drag pans"),
    ("zoom_in", "+", f"{OUTLINE}: view", "Zoom in (also Ctrl+wheel)"),
    ("zoom_out", "-", f"{OUTLINE}: view", "Zoom out"),
    ("slice_down", "Down", f"{OUTLINE}: view", "Next slice, where no list or field takes the key (also the wheel)"),
    ("slice_up", "Up", f"{OUTLINE}: view", "Previous slice, where no list or field takes the key"),
    ("add_plane", "A", PLANES, "Add a slice at the plane"),
    ("snap_plane", "P", PLANES, "Snap the plane perpendicular to the line of action"),
    ("move_plane_slice", "M", PLANES, "Move the selected slice to the plane"),
    ("next_plane", "N", PLANES, "Step the plane along the line, towards the insertion (also Alt+Down)"),
    ("previous_plane", "Shift+N", PLANES, "Step the plane along the line, towards the origin (also Alt+Up)"),
    ("next_plane_alt", "Alt+Down", PLANES, "Step the plane towards the insertion"),
    ("previous_plane_alt", "Alt+Up", PLANES, "Step the plane towards the origin"),
    ("delete_plane_slice", "Del", PLANES, "Delete the selected slice"),
    ("play", "Ctrl+Space", TIMELINE, "Play or pause"),
    ("previous_slice", "PgUp", EVERYWHERE, "Previous slice, in the tabs that show slices (Slice menu)"),
    ("next_slice", "PgDown", EVERYWHERE, "Next slice, in the tabs that show slices (Slice menu)"),
    ("undo", "Ctrl+Z", EVERYWHERE, "Undo (every edit, whatever the tab)"),
    ("redo", "Ctrl+Shift+Z", EVERYWHERE, "Redo (also Ctrl+Y)"),
    ("redo_alt", "Ctrl+Y", EVERYWHERE, "Redo"),
    ("open", "Ctrl+O", EVERYWHERE, "Open a study folder"),
    ("import", "Ctrl+Shift+N", EVERYWHERE, "New study from import"),
    ("quit", "Ctrl+Q", EVERYWHERE, "Quit"),
    ("shortcuts", "F1", EVERYWHERE, "This sheet"),
]


def place(group: str) -> str:
    """The tab (or :data:`EVERYWHERE`) of a shortcut group such as ``"Outline tab: tools"``."""
    return group.split(":")[0]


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
        self.table.setHorizontalHeaderLabels(["Key", "Where", "Action"])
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
        self.resize(720, 640)


def show_shortcuts(parent: QWidget | None = None) -> ShortcutsDialog:
    """Open the shortcuts sheet (non-modal) and return it."""
    dialog = ShortcutsDialog(parent)
    dialog.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
    dialog.show()
    return dialog

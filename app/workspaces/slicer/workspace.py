"""The slice-plane workspace (thesis section 3.3): place planes
across a muscle's reduced mesh, list and edit the slices, and export them as
``points/<muscle>.points``; the study's ``.points`` library beside it.

Keys (while the workspace has focus): A adds a slice at the plane, P snaps
the plane perpendicular to the line of action, N / Shift+N (or Alt+Down /
Alt+Up) step the plane along the line, M moves the selected slice to the
plane, Delete deletes the selected slice.
"""

from __future__ import annotations

import pyvista as pv
from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import QWidget

from app.document import StudyDocument
from app.slicer_commands import SliceSet
from app.workspaces.slicer.controller import SlicerController
from app.workspaces.slicer.layout import build_layout
from app.workspaces.slicer.slice_edits import SliceEdits
from widgets.plane_widget import PlaneWidget


class SlicerWorkspace(SlicerController, SliceEdits, QWidget):
    """Slice a muscle's mesh with planes and export its ``.points``.

    The widgets come from :func:`~app.workspaces.slicer.layout.build_layout`;
    the actions from the controller and slice-edit mixins.
    """

    title = "Slice planes"
    statusText = Signal(str)

    def __init__(self, document: StudyDocument, parent: QWidget | None = None):
        super().__init__(parent)
        self.document = document
        self.mesh: pv.PolyData | None = None
        self.mesh_label = ""
        self.slice_sets: dict[str, SliceSet] = {}
        self.slice_set = SliceSet("", self)
        self.plane: PlaneWidget | None = None
        self.preview = None
        self.preview_error = ""
        self._task = None
        self._truth = None
        self._truth_loaded = False
        self._filling_table = False

        build_layout(self)

        self._preview_timer = QTimer(self)
        self._preview_timer.setSingleShot(True)
        self._preview_timer.setInterval(40)
        self._preview_timer.timeout.connect(self._update_preview)

        self.add_button.clicked.connect(self.add_slice)
        self.move_button.clicked.connect(self.move_selected_slice)
        self.delete_button.clicked.connect(self.delete_selected_slice)
        self.snap_button.clicked.connect(self.snap_perpendicular)
        self.forward_button.clicked.connect(lambda: self.step_plane(+1))
        self.back_button.clicked.connect(lambda: self.step_plane(-1))
        self.auto_button.clicked.connect(lambda: self.start_auto_slice(self.auto_spin.value()))
        self.reverse_button.clicked.connect(self.reverse_slices)
        self.tendon_button.clicked.connect(self.tendon_from_outlines)
        self.export_button.clicked.connect(self.export_points)
        self.open_mesh_button.clicked.connect(self._on_open_mesh_clicked)
        self.muscle_combo.activated.connect(self._on_muscle_combo_activated)
        self.table.itemSelectionChanged.connect(self._on_table_selection_changed)
        self.table.itemChanged.connect(self._on_table_item_changed)
        self.library.openRequested.connect(self._on_library_open_requested)
        document.meshesChanged.connect(self._on_document_meshes_changed)
        document.pointsChanged.connect(lambda _name: self.library.refresh())
        document.muscleChanged.connect(self._on_document_muscle_changed)

        for keys, slot in (
            ("A", self.add_slice),
            ("P", self.snap_perpendicular),
            ("M", self.move_selected_slice),
            ("N", lambda: self.step_plane(+1)),
            ("Shift+N", lambda: self.step_plane(-1)),
            ("Alt+Down", lambda: self.step_plane(+1)),
            ("Alt+Up", lambda: self.step_plane(-1)),
            ("Delete", self.delete_selected_slice),
        ):
            shortcut = QShortcut(QKeySequence(keys), self)
            shortcut.setContext(Qt.ShortcutContext.WidgetWithChildrenShortcut)
            shortcut.activated.connect(slot)

        self.library.set_folder(document.study.points_dir)
        self.refresh_muscles()
        if self.muscle_combo.count():
            wanted = self.muscle_combo.findData(document.current_muscle) if document.current_muscle else -1
            self._load_combo_index(max(wanted, 0))
        self._refresh_slices()

    def close_workspace(self) -> None:
        """Stop the preview timer and close the VTK views."""
        self._preview_timer.stop()
        if self._task is not None:
            self._task.cancel()
        self.library.close_panel()
        self.view.close()

"""The slice-plane workspace (SPEC section 5, thesis section 3.3): place planes
across a muscle's reduced mesh, list and edit the slices, and export them as
``points/<muscle>.points``; the study's ``.points`` library beside it.

Keys (while the workspace has focus): A adds a slice at the plane, P snaps
the plane perpendicular to the line of action, N / Shift+N (or Alt+Down /
Alt+Up) step the plane along the line, M moves the selected slice to the
plane, Delete deletes the selected slice.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyvista as pv
from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import (
    QAbstractItemView,
    QComboBox,
    QDoubleSpinBox,
    QFileDialog,
    QGridLayout,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QProgressBar,
    QPushButton,
    QSpinBox,
    QSplitter,
    QTableWidget,
    QTableWidgetItem,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from app.document import StudyDocument
from app.errors import error_dialog, show_error
from app.slicer_commands import (
    AddSliceCommand,
    AutoSliceCommand,
    DeleteSliceCommand,
    MoveSliceCommand,
    ReplaceSlicesCommand,
    SetTendonCommand,
    SlicerSlice,
    SliceSet,
    check_neighbours,
    insertion_index,
    positions_mm,
)
from app.worker import run_task
from pipeline.errors import MuscleBenchError
from pipeline.io.points import read_points, write_points
from pipeline.slicing.planes import (
    auto_slice,
    check_slice_order,
    check_surface,
    line_of_action,
    slice_mesh,
)
from widgets.area_plot import AreaPlot
from widgets.library_panel import LibraryPanel
from widgets.mesh_view import MeshView
from widgets.plane_widget import PlaneWidget

#: Mesh files tried for a muscle, best first (the thesis sliced the low set).
MESH_PREFERENCE = ("low", "high", "smoothed", "raw")
#: Choices of the first centreline's direction for Auto-slice: (label, axis).
AUTO_SLICE_AXES = (
    ("runs along z (limb)", (0.0, 0.0, 1.0)),
    ("principal axis", None),
    ("runs along x", (1.0, 0.0, 0.0)),
    ("runs along y", (0.0, 1.0, 0.0)),
)
SLICE_RGB = np.array([0.15, 0.85, 0.3])
TENDON_LOOP_RGB = np.array([0.75, 0.75, 0.95])
SELECTED_RGB = np.array([0.2, 0.95, 1.0])
PREVIEW_RGB = (1.0, 0.85, 0.1)
LINE_RGB = (1.0, 0.2, 0.15)


class LineGuide:
    """A polyline the plane is snapped to and stepped along: the line of
    action, extended straight beyond its ends.

    Parameters
    ----------
    points : (M, 3) array_like
        At least 2 distinct points, origin first.
    """

    def __init__(self, points):
        p = np.asarray(points, float).reshape(-1, 3)
        steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
        p = np.vstack([p[:1], p[1:][steps > 1e-9]])
        if len(p) < 2:
            raise MuscleBenchError("line of action: expected at least 2 distinct points")
        self.points = p
        self.arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]
        self.length = float(self.arc[-1])

    def locate(self, point) -> float:
        """Arc length of the point of the (extended) line nearest ``point``."""
        x = np.asarray(point, float)
        a, b = self.points[:-1], self.points[1:]
        d = b - a
        t = np.einsum("ij,ij->i", x - a, d) / np.einsum("ij,ij->i", d, d)
        t[1:] = np.maximum(t[1:], 0.0)
        t[:-1] = np.minimum(t[:-1], 1.0)
        foot = a + t[:, None] * d
        i = int(np.argmin(np.linalg.norm(foot - x, axis=1)))
        return float(self.arc[i] + t[i] * (self.arc[i + 1] - self.arc[i]))

    def at(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        """Point and unit tangent at arc length ``s`` (straight beyond the ends)."""
        i = int(np.clip(np.searchsorted(self.arc, s, side="right") - 1, 0, len(self.points) - 2))
        d = self.points[i + 1] - self.points[i]
        seg = self.arc[i + 1] - self.arc[i]
        return self.points[i] + (s - self.arc[i]) / seg * d, d / seg


def main_axis(mesh: pv.PolyData) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre, principal direction (pointing inferior: origin is superior) and
    extent along it of a mesh's points."""
    p = np.asarray(mesh.points, float)
    centre = p.mean(axis=0)
    axis = np.linalg.eigh(np.cov((p - centre).T))[1][:, -1]
    if axis[2] > 0:
        axis = -axis
    proj = (p - centre) @ axis
    return centre, axis, float(proj.max() - proj.min())


def find_muscle_meshes(study) -> dict[str, Path]:
    """The best mesh file of every muscle in ``study.meshes_dir`` (see :data:`MESH_PREFERENCE`)."""
    found: dict[str, Path] = {}
    folder = study.meshes_dir
    for kind in reversed(MESH_PREFERENCE):
        for path in sorted(folder.glob(f"*_{kind}.vtp")):
            found[path.name[: -len(f"_{kind}.vtp")]] = path
    return dict(sorted(found.items()))


def _phantom_truth(study):
    if not study.synthetic:
        return None
    try:
        from pipeline.phantom.generate import load_truth

        return load_truth(study)
    except (ImportError, MuscleBenchError, OSError):
        return None


class SlicerWorkspace(QWidget):
    """Slice a muscle's mesh with planes and export its ``.points``."""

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

        self.view = MeshView(self)
        self.muscle_combo = QComboBox(self)
        self.muscle_combo.setMinimumWidth(220)
        self.open_mesh_button = QPushButton("Open mesh...", self)
        self.mesh_info = QLabel(self)
        self.mesh_info.setWordWrap(True)
        self.plane_info = QLabel(self)
        self.plane_info.setWordWrap(True)

        self.add_button = QPushButton("Add slice (A)", self)
        self.move_button = QPushButton("Move selected here (M)", self)
        self.delete_button = QPushButton("Delete (Del)", self)
        self.snap_button = QPushButton("Snap ⟂ line (P)", self)
        self.back_button = QPushButton("◀ Step (Shift+N)", self)
        self.forward_button = QPushButton("Step ▶ (N)", self)
        self.step_spin = QDoubleSpinBox(self)
        self.step_spin.setRange(0.1, 200.0)
        self.step_spin.setDecimals(1)
        self.step_spin.setSuffix(" mm")
        self.step_spin.setValue(5.0)
        self.auto_spin = QSpinBox(self)
        self.auto_spin.setRange(2, 200)
        self.auto_spin.setValue(12)
        self.auto_button = QPushButton("Auto-slice N", self)
        self.axis_combo = QComboBox(self)
        for text, axis in AUTO_SLICE_AXES:
            self.axis_combo.addItem(text, axis)
        self.axis_combo.setToolTip(
            "The direction the muscle runs across, for the first centreline: the stack's "
            "z axis suits limb muscles; the principal axis, muscles that run across the slices"
        )
        self.reverse_button = QPushButton("Swap origin / insertion", self)
        self.tendon_button = QPushButton("Tendon from outlines", self)
        self.export_button = QPushButton("Export .points", self)
        self.progress = QProgressBar(self)
        self.progress.setRange(0, 0)
        self.progress.setVisible(False)

        self.table = QTableWidget(0, 5, self)
        self.table.setHorizontalHeaderLabels(["#", "position (mm)", "area (mm²)", "points", "tendon"])
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        self.table.verticalHeader().setVisible(False)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.area_plot = AreaPlot(self)
        self.library = LibraryPanel(self)

        top = QHBoxLayout()
        top.addWidget(QLabel("Muscle", self))
        top.addWidget(self.muscle_combo, 1)
        top.addWidget(self.open_mesh_button)
        left = QWidget(self)
        left_layout = QVBoxLayout(left)
        left_layout.setContentsMargins(0, 0, 0, 0)
        left_layout.addLayout(top)
        left_layout.addWidget(self.mesh_info)
        left_layout.addWidget(self.view, 1)
        left_layout.addWidget(self.plane_info)

        grid = QGridLayout()
        grid.addWidget(self.add_button, 0, 0)
        grid.addWidget(self.move_button, 0, 1)
        grid.addWidget(self.delete_button, 0, 2)
        grid.addWidget(self.snap_button, 1, 0)
        grid.addWidget(self.back_button, 1, 1)
        grid.addWidget(self.forward_button, 1, 2)
        grid.addWidget(QLabel("step", self), 2, 0, Qt.AlignmentFlag.AlignRight)
        grid.addWidget(self.step_spin, 2, 1)
        grid.addWidget(self.axis_combo, 2, 2)
        grid.addWidget(self.auto_spin, 3, 0)
        grid.addWidget(self.auto_button, 3, 1)
        grid.addWidget(self.reverse_button, 3, 2)
        grid.addWidget(self.tendon_button, 4, 0)
        grid.addWidget(self.export_button, 4, 1, 1, 2)
        slices_tab = QWidget(self)
        slices_layout = QVBoxLayout(slices_tab)
        slices_layout.addLayout(grid)
        slices_layout.addWidget(self.progress)
        slices_layout.addWidget(self.table, 2)
        slices_layout.addWidget(self.area_plot, 1)
        self.side_tabs = QTabWidget(self)
        self.side_tabs.addTab(slices_tab, "Slices")
        self.side_tabs.addTab(self.library, "Library")

        splitter = QSplitter(Qt.Orientation.Horizontal, self)
        splitter.addWidget(left)
        splitter.addWidget(self.side_tabs)
        splitter.setStretchFactor(0, 3)
        splitter.setStretchFactor(1, 2)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(splitter)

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

    # -- muscles and meshes ----------------------------------------------
    @property
    def truth(self):
        """The phantom's truth (None for a real study), loaded on first use."""
        if not self._truth_loaded:
            self._truth = _phantom_truth(self.document.study)
            self._truth_loaded = True
        return self._truth

    def refresh_muscles(self) -> None:
        """Fill the muscle chooser: muscles with meshes, then phantom muscles."""
        current = self.muscle_combo.currentData()
        self.muscle_combo.blockSignals(True)
        self.muscle_combo.clear()
        meshes = find_muscle_meshes(self.document.study)
        for name, path in meshes.items():
            self.muscle_combo.addItem(f"{name}  ({path.stem.rsplit('_', 1)[-1]} mesh)", name)
        if self.truth is not None:
            for m in self.truth.muscles:
                if m.name not in meshes:
                    self.muscle_combo.addItem(f"{m.name}  (phantom true surface, synthetic)", m.name)
        index = self.muscle_combo.findData(current)
        if index >= 0:
            self.muscle_combo.setCurrentIndex(index)
        self.muscle_combo.blockSignals(False)

    def _load_combo_index(self, index: int) -> None:
        self.muscle_combo.setCurrentIndex(index)
        with error_dialog(self, "Cannot open the mesh", wait_cursor=True):
            self.load_muscle(self.muscle_combo.itemData(index))

    def load_muscle(self, name: str) -> None:
        """Show muscle ``name``'s mesh: its reduced reconstruction, else (phantom
        studies) its true surface."""
        meshes = find_muscle_meshes(self.document.study)
        if name in meshes:
            from pipeline.io.meshes import read_vtp

            mesh, _meta = read_vtp(meshes[name])
            self.set_mesh(name, mesh, f"{meshes[name].name}")
        elif self.truth is not None and name in {m.name for m in self.truth.muscles}:
            self.set_mesh(
                name,
                self.truth.muscle(name).surface(resolution_mm=1.0),
                "phantom true surface (synthetic ground truth, not a reconstruction)",
            )
        else:
            raise MuscleBenchError(
                f"no mesh for muscle {name!r} in {self.document.study.meshes_dir}: reconstruct it first"
            )
        index = self.muscle_combo.findData(name)
        if index >= 0:
            self.muscle_combo.setCurrentIndex(index)

    def set_mesh(self, name: str, mesh: pv.PolyData, label: str) -> None:
        """Slice ``mesh`` as muscle ``name`` (``label`` says where it came from).

        The muscle's slices are kept per name, so switching back finds them; a
        muscle seen for the first time starts from its ``.points`` file, if any.
        """
        if mesh.n_points == 0:
            raise MuscleBenchError(f"{label}: the mesh has no points")
        if not isinstance(mesh, pv.PolyData):
            mesh = mesh.extract_surface()
        self.mesh = mesh.triangulate() if not mesh.is_all_triangles else mesh
        self.mesh_label = label
        self._muscle = name
        if name not in self.slice_sets:
            self.slice_sets[name] = SliceSet(name, self)
            self.slice_sets[name].changed.connect(lambda n=name: self._on_slice_set_changed(n))
        self.slice_set = self.slice_sets[name]
        self.view.set_mesh("mesh", self.mesh, opacity=0.45)
        self.view.remove_layer("plane cut")
        if self.plane is not None:
            self.plane.remove()
        centre, axis, extent = main_axis(self.mesh)
        self.plane = PlaneWidget(self.view, self.mesh.bounds, origin=centre, normal=axis, parent=self)
        self.plane.planeMoved.connect(self._on_plane_moved)
        self.step_spin.setValue(round(max(0.5, extent / 20.0), 1))
        problem = self.mesh_problem()
        self.mesh_info.setText(
            f"<b>{name}</b>: {label}; {self.mesh.n_points} vertices, {self.mesh.n_cells} triangles"
            + (f"<br><span style='color:#c62828'>cannot be sliced: {problem}</span>" if problem else "")
        )
        if len(self.slice_set) == 0:
            self._load_existing_points(name)
        self.view.reset_camera(view="anterior")
        self._refresh_slices()
        self._update_preview()
        if problem:
            self.document.message.emit(f"{name}: {problem}")

    def mesh_problem(self) -> str:
        """Why the current mesh cannot be sliced (open, no volume, ...), or ''."""
        try:
            check_surface(self.mesh)
        except MuscleBenchError as exc:
            return str(exc).removeprefix("slicing: ")
        return ""

    def _load_existing_points(self, name: str) -> None:
        path = self.document.study.points_dir / f"{name}.points"
        if not path.is_file():
            return
        try:
            muscle = read_points(path)
            slices = [
                SlicerSlice(slice_mesh(self.mesh, p.centroid, p.normal, line_point=p.centroid), p.tendon)
                for p in muscle.planes
            ]
            check_slice_order([s.cut for s in slices], names="slices")
        except MuscleBenchError as exc:
            self.document.message.emit(f"{path.name} does not fit this mesh, starting with no slices: {exc}")
            return
        self.slice_set.set_slices(slices)
        self.document.message.emit(f"{name}: {len(slices)} slices read from {path.name}")

    @property
    def muscle(self) -> str:
        return self.slice_set.name

    # -- the plane ----------------------------------------------------------
    def guide(self) -> LineGuide | None:
        """The line the plane follows: the line of action of 2+ slices, else the
        mesh's principal axis through its centre."""
        if len(self.slice_set) >= 2:
            return LineGuide(line_of_action([s.cut for s in self.slice_set.slices]))
        if self.mesh is None:
            return None
        centre, axis, extent = main_axis(self.mesh)
        return LineGuide([centre - 0.5 * extent * axis, centre + 0.5 * extent * axis])

    def direction_at(self, point) -> np.ndarray:
        """Unit direction from origin to insertion of the line near ``point``."""
        guide = self.guide()
        return guide.at(guide.locate(point))[1]

    def snap_perpendicular(self) -> None:
        """Move the plane onto the line of action, perpendicular to it (key P)."""
        if self.plane is None:
            return
        guide = self.guide()
        point, tangent = guide.at(guide.locate(self.plane.origin))
        self.plane.set_plane(point, tangent)

    def step_plane(self, direction: int) -> None:
        """Move the plane one step along the line of action, towards the
        insertion (+1, key N) or the origin (-1, Shift+N), perpendicular to it."""
        if self.plane is None:
            return
        guide = self.guide()
        s = guide.locate(self.plane.origin) + direction * self.step_spin.value()
        point, tangent = guide.at(s)
        self.plane.set_plane(point, tangent)

    def _on_plane_moved(self, origin, normal) -> None:
        self._preview_timer.start()

    def cut_at_plane(self) -> SlicerSlice:
        """Cut the mesh at the plane, its normal turned towards the insertion.

        Raises
        ------
        MuscleBenchError
            No mesh, a bad mesh, a plane that misses or touches it, or one
            that crosses it in several separate loops.
        """
        if self.mesh is None or self.plane is None:
            raise MuscleBenchError("no mesh to slice: choose a muscle with a mesh first")
        origin, normal = self.plane.origin, self.plane.normal
        if normal @ self.direction_at(origin) < 0:
            normal = -normal
        cut = slice_mesh(self.mesh, origin, normal, line_point=self._line_point(origin))
        outer = [a for a in cut.loop_areas_mm2 if a > 0]
        if len(outer) > 1:
            raise MuscleBenchError(
                f"the plane crosses the mesh in {len(outer)} separate loops (areas "
                f"{', '.join(f'{a:.1f}' for a in sorted(outer, reverse=True))} mm²): a slice must cut the muscle "
                "once; turn or move the plane"
            )
        return SlicerSlice(cut, 0.0)

    def _line_point(self, origin) -> np.ndarray | None:
        if len(self.slice_set) < 2:
            return None
        guide = self.guide()
        return guide.at(guide.locate(origin))[0]

    def _update_preview(self) -> None:
        if self.plane is None or self.mesh is None:
            return
        try:
            self.preview = self.cut_at_plane()
            self.preview_error = ""
        except MuscleBenchError as exc:
            self.preview, self.preview_error = None, str(exc).removeprefix("slicing: ")
        o, n = self.plane.origin, self.plane.normal
        where = f"plane at ({o[0]:.1f}, {o[1]:.1f}, {o[2]:.1f}) mm, normal ({n[0]:.3f}, {n[1]:.3f}, {n[2]:.3f})"
        if self.preview is not None:
            cut = self.preview.cut
            holes = sum(a < 0 for a in cut.loop_areas_mm2)
            self.view.set_loops("plane cut", [cut.points], color=PREVIEW_RGB, width=4)
            text = f"{where}: area {cut.area_mm2:.1f} mm², {len(cut.points)} points" + (
                f", {holes} hole(s) not kept" if holes else ""
            )
        else:
            self.view.remove_layer("plane cut")
            text = f"{where}: {self.preview_error}"
        self.plane_info.setText(text)
        self.statusText.emit(text)

    # -- slice edits (through the undo stack) --------------------------------
    def _push(self, command) -> None:
        self.document.undo_stack.push(command)

    def add_slice(self) -> bool:
        """Add the slice at the plane (key A). Errors go to a dialog and no
        slice is added. True when added."""
        added = False
        with error_dialog(self, "Cannot add the slice"):
            s = self.cut_at_plane()
            slices = self.slice_set.slices
            index = insertion_index(slices, s.cut)
            slices.insert(index, s)
            check_neighbours(slices, index)
            self._push(AddSliceCommand(self.slice_set, index, s))
            self.select_slice(index)
            self.document.message.emit(
                f"{self.muscle}: slice {index + 1} added, {s.cut.area_mm2:.1f} mm²"
                + (f" ({'; '.join(s.cut.warnings)})" if s.cut.warnings else "")
            )
            added = True
        return added

    def selected_index(self) -> int | None:
        rows = self.table.selectionModel().selectedRows()
        return rows[0].row() if rows else None

    def select_slice(self, index: int | None) -> None:
        """Select slice ``index`` in the list (None clears the selection)."""
        if index is None or not 0 <= index < self.table.rowCount():
            self.table.clearSelection()
        else:
            self.table.selectRow(index)

    def delete_selected_slice(self) -> None:
        """Delete the selected slice (Delete key)."""
        index = self.selected_index()
        if index is None:
            self.document.message.emit("select a slice to delete")
            return
        self._push(DeleteSliceCommand(self.slice_set, index))
        self.select_slice(min(index, len(self.slice_set) - 1) if len(self.slice_set) else None)

    def move_selected_slice(self) -> bool:
        """Replace the selected slice by the cut at the plane (key M). True when moved."""
        index = self.selected_index()
        if index is None:
            self.document.message.emit("select the slice to move, then place the plane")
            return False
        moved = False
        with error_dialog(self, "Cannot move the slice"):
            s = self.cut_at_plane()
            old = self.slice_set[index]
            s = SlicerSlice(s.cut, old.tendon)
            others = self.slice_set.slices
            others.pop(index)
            new_index = insertion_index(others, s.cut)
            others.insert(new_index, s)
            check_neighbours(others, new_index)
            self._push(MoveSliceCommand(self.slice_set, index, new_index, s))
            self.select_slice(new_index)
            moved = True
        return moved

    def set_tendon(self, index: int, value: float) -> None:
        """Set slice ``index``'s tendon fraction (0 to 1), undoably."""
        self._push(SetTendonCommand(self.slice_set, index, value))

    def reverse_slices(self) -> None:
        """Swap origin and insertion: the slices in reverse order, each seen from
        the other side (normals towards the new insertion)."""
        if len(self.slice_set) == 0:
            return
        with error_dialog(self, "Cannot reverse the slices"):
            flipped = [
                SlicerSlice(slice_mesh(self.mesh, s.cut.origin, -s.normal, line_point=s.centroid), s.tendon)
                for s in reversed(self.slice_set.slices)
            ]
            self._push(ReplaceSlicesCommand(self.slice_set, flipped, "Swap origin and insertion"))

    def start_auto_slice(self, n_planes: int):
        """Run :func:`pipeline.slicing.planes.auto_slice` with ``n_planes`` in a worker;
        the result replaces the slices (one undo step) and stays editable."""
        if self.mesh is None:
            show_error(self, "Cannot auto-slice", "no mesh to slice: choose a muscle with a mesh first")
            return None
        if self._task is not None:
            return self._task
        mesh, set_ = self.mesh, self.slice_set
        self.progress.setVisible(True)
        self.auto_button.setEnabled(False)
        self._task = run_task(_auto_slice_task, mesh, int(n_planes), self.axis_combo.currentData(), parent=self)
        self._task.finished.connect(lambda result: self._on_auto_slice_finished(set_, result))
        self._task.failed.connect(lambda exc: self._on_auto_slice_failed(exc))
        return self._task

    def _auto_slice_done(self) -> None:
        self._task = None
        self.progress.setVisible(False)
        self.auto_button.setEnabled(True)

    def _on_auto_slice_finished(self, slice_set: SliceSet, result) -> None:
        self._auto_slice_done()
        old = {round(i / max(1, len(slice_set) - 1), 6): s.tendon for i, s in enumerate(slice_set.slices)}
        slices = [SlicerSlice(cut, 0.0) for cut in result.slices]
        if old and any(old.values()):
            fractions = np.array(sorted(old))
            values = np.array([old[f] for f in fractions])
            t = np.interp(np.linspace(0, 1, len(slices)), fractions, values) if len(fractions) > 1 else values[0]
            slices = [SlicerSlice(s.cut, float(v)) for s, v in zip(slices, np.broadcast_to(t, len(slices)))]
        self._push(AutoSliceCommand(slice_set, slices))
        notes = f" ({'; '.join(result.warnings)})" if result.warnings else ""
        self.document.message.emit(
            f"{slice_set.name}: {len(slices)} planes after {result.iterations} refinement(s){notes}"
        )

    def _on_auto_slice_failed(self, exc) -> None:
        self._auto_slice_done()
        show_error(self, "Cannot auto-slice", exc)

    def tendon_from_outlines(self) -> None:
        """Set every slice's tendon value from the study's tendon labels (the
        outlines' tendon regions, or a phantom's truth), one undo step."""
        if len(self.slice_set) == 0:
            return
        with error_dialog(self, "Cannot measure the tendon", wait_cursor=True):
            from pipeline.slicing.planes import tendon_fractions

            study = self.document.study
            tendon, muscle = self._tendon_masks()
            values = tendon_fractions([s.cut for s in self.slice_set.slices], tendon, muscle, study.affine)
            slices = [SlicerSlice(s.cut, float(np.clip(v, 0, 1))) for s, v in zip(self.slice_set.slices, values)]
            self._push(ReplaceSlicesCommand(self.slice_set, slices, "Tendon values from the outlines"))

    def _tendon_masks(self):
        from pipeline.io.outlines import list_outlined_muscles
        from pipeline.outline.masks import outline_mask_stack, tendon_mask_stack

        study = self.document.study
        if self.muscle in list_outlined_muscles(study):
            return tendon_mask_stack(study, self.muscle), outline_mask_stack(study, self.muscle)
        if self.truth is not None and self.muscle in {m.name for m in self.truth.muscles}:
            labels = self.truth.labels == self.truth.muscle(self.muscle).label
            return self.truth.tendon & labels, labels
        raise MuscleBenchError(f"muscle {self.muscle!r} has no outlines in this study to measure its tendon from")

    def export_points(self) -> Path | None:
        """Write ``points/<muscle>.points`` (atomically) and tell the document."""
        path = None
        with error_dialog(self, "Cannot export the slices"):
            if len(self.slice_set) < 2:
                raise MuscleBenchError(
                    f"{self.muscle or 'muscle'}: expected at least 2 slices to export, got {len(self.slice_set)}"
                )
            check_slice_order([s.cut for s in self.slice_set.slices], names="slices")
            path = write_points(self.document.study.points_dir / f"{self.muscle}.points", self.slice_set.to_muscle())
            self.document.pointsChanged.emit(self.muscle)
            self.document.message.emit(f"{self.muscle}: {len(self.slice_set)} slices written to {path}")
        return path

    # -- display -----------------------------------------------------------
    def _on_slice_set_changed(self, name: str) -> None:
        if name == self.muscle:
            self._refresh_slices()

    def _refresh_slices(self) -> None:
        slices = self.slice_set.slices
        selected = self.selected_index()
        positions = positions_mm(slices)
        self._filling_table = True
        self.table.setRowCount(len(slices))
        for row, (s, pos) in enumerate(zip(slices, positions)):
            values = (str(row + 1), f"{pos:.1f}", f"{s.cut.area_mm2:.1f}", str(len(s.points)), f"{s.tendon:.3f}")
            for col, text in enumerate(values):
                item = QTableWidgetItem(text)
                item.setTextAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
                flags = Qt.ItemFlag.ItemIsSelectable | Qt.ItemFlag.ItemIsEnabled
                if col == 4:
                    flags |= Qt.ItemFlag.ItemIsEditable
                    item.setToolTip("tendon fraction: 0 all muscle, 1 all tendon (double-click to edit)")
                item.setFlags(flags)
                self.table.setItem(row, col, item)
        self._filling_table = False
        if selected is not None and selected >= len(slices):
            self.table.clearSelection()
        self._draw_slices()

    def _draw_slices(self) -> None:
        slices = self.slice_set.slices
        selected = self.selected_index()
        colours = [
            SELECTED_RGB if i == selected else (1 - s.tendon) * SLICE_RGB + s.tendon * TENDON_LOOP_RGB
            for i, s in enumerate(slices)
        ]
        self.view.set_loops("slices", [s.points for s in slices], colors=colours, width=3)
        if selected is not None and selected < len(slices):
            self.view.set_loops("selected slice", [slices[selected].points], color=SELECTED_RGB, width=6)
        else:
            self.view.remove_layer("selected slice")
        if len(slices) >= 2:
            self.view.set_polyline("line of action", line_of_action([s.cut for s in slices]), color=LINE_RGB, width=4)
            self.view.set_points("centroids", np.array([s.centroid for s in slices]), color=LINE_RGB, size=9)
        else:
            self.view.remove_layer("line of action")
            self.view.remove_layer("centroids")
        self.area_plot.set_data(
            positions_mm(slices), [s.cut.area_mm2 for s in slices], tendon=[s.tendon for s in slices], selected=selected
        )

    def _on_table_selection_changed(self) -> None:
        index = self.selected_index()
        self._draw_slices()
        if index is not None and self.plane is not None and index < len(self.slice_set):
            s = self.slice_set[index]
            self.plane.set_plane(s.centroid, s.normal)

    def _on_table_item_changed(self, item: QTableWidgetItem) -> None:
        if self._filling_table or item.column() != 4:
            return
        row = item.row()
        try:
            value = float(item.text())
            self.set_tendon(row, value)
        except (ValueError, MuscleBenchError) as exc:
            message = (
                str(exc)
                if isinstance(exc, MuscleBenchError)
                else (f"slice {row + 1}: expected a tendon value from 0 to 1, got {item.text()!r}")
            )
            self._refresh_slices()
            show_error(self, "Bad tendon value", MuscleBenchError(message))

    # -- slots ------------------------------------------------------------
    def _on_muscle_combo_activated(self, index: int) -> None:
        self._load_combo_index(index)

    def _on_open_mesh_clicked(self) -> None:
        path, _ = QFileDialog.getOpenFileName(
            self, "Open a muscle mesh", str(self.document.study.meshes_dir), "Meshes (*.vtp *.vtk *.stl *.ply *.obj)"
        )
        if path:
            with error_dialog(self, "Cannot open the mesh", wait_cursor=True):
                self.open_mesh_file(path)

    def open_mesh_file(self, path: str | Path) -> None:
        """Slice any mesh file; the muscle is named after the file (``_low`` etc. dropped)."""
        path = Path(path)
        try:
            mesh = pv.read(path)
        except Exception as exc:  # noqa: BLE001 - VTK readers raise many types
            raise MuscleBenchError(f"{path}: expected a mesh file VTK can read, got an unreadable one ({exc})") from exc
        name = path.stem
        for kind in MESH_PREFERENCE:
            name = name.removesuffix(f"_{kind}")
        self.set_mesh(name, mesh, f"file {path}")

    def _on_library_open_requested(self, name: str) -> None:
        with error_dialog(self, "Cannot preview the model", wait_cursor=True):
            self.library.show_model(name)

    def _on_document_meshes_changed(self, muscle: str) -> None:
        self.refresh_muscles()
        if muscle == self.muscle or self.mesh is None:
            index = self.muscle_combo.findData(muscle)
            if index >= 0:
                self._load_combo_index(index)

    def _on_document_muscle_changed(self, muscle: str) -> None:
        index = self.muscle_combo.findData(muscle)
        if index >= 0 and muscle != self.muscle:
            self._load_combo_index(index)

    def close_workspace(self) -> None:
        """Stop the preview timer and close the VTK views."""
        self._preview_timer.stop()
        if self._task is not None:
            self._task.cancel()
        self.library.close_panel()
        self.view.close()


def _auto_slice_task(mesh: pv.PolyData, n_planes: int, axis, *, progress, cancelled):
    """:func:`pipeline.slicing.planes.auto_slice` in the worker's calling convention."""
    progress("auto-slice", 0.0)
    return auto_slice(mesh, n_planes, axis=axis)

"""The slicer's actions on its muscle, mesh and plane.

:class:`SlicerController` is mixed into
:class:`~app.workspaces.slicer.workspace.SlicerWorkspace`: it loads the
muscle's mesh, keeps one :class:`~app.slicer_commands.SliceSet` per muscle,
moves the plane along the line of action or the mesh's principal axis
(:func:`pipeline.slicing.axis.principal_axis`) and previews the cut there
(:func:`pipeline.slicing.planes.slice_mesh`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyvista as pv
from PySide6.QtWidgets import QFileDialog

from app.errors import error_dialog
from app.slicer_commands import SlicerSlice, SliceSet
from app.workspaces.slicer.guide import LineGuide, main_axis
from app.workspaces.slicer.meshes import MESH_PREFERENCE, find_muscle_meshes, phantom_truth
from pipeline.errors import MuscleBenchError
from pipeline.io.meshes import read_mesh
from pipeline.io.points import read_points
from pipeline.slicing.planes import check_slice_order, check_surface, line_of_action, slice_mesh
from widgets.plane_widget import PlaneWidget

PREVIEW_RGB = (1.0, 0.85, 0.1)


class SlicerController:
    """Muscle, mesh and plane actions of the slicer."""

    # -- muscles and meshes ----------------------------------------------
    @property
    def truth(self):
        """The phantom's truth (None for a real study), loaded on first use."""
        if not self._truth_loaded:
            self._truth = phantom_truth(self.document.study)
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

    def open_mesh_file(self, path: str | Path) -> None:
        """Slice any mesh file; the muscle is named after the file (``_low`` etc. dropped)."""
        path = Path(path)
        mesh = read_mesh(path)
        name = path.stem
        for kind in MESH_PREFERENCE:
            name = name.removesuffix(f"_{kind}")
        self.set_mesh(name, mesh, f"file {path}")

    def _on_muscle_combo_activated(self, index: int) -> None:
        self._load_combo_index(index)

    def _on_open_mesh_clicked(self) -> None:
        path, _ = QFileDialog.getOpenFileName(
            self, "Open a muscle mesh", str(self.document.study.meshes_dir), "Meshes (*.vtp *.vtk *.stl *.ply *.obj)"
        )
        if path:
            with error_dialog(self, "Cannot open the mesh", wait_cursor=True):
                self.open_mesh_file(path)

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

    # -- the plane -------------------------------------------------------------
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

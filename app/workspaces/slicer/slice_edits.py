"""The slicer's edits of a muscle's slices, each one undo command, and their display.

:class:`SliceEdits` is mixed into
:class:`~app.workspaces.slicer.workspace.SlicerWorkspace`. Slices are added,
moved, deleted, reversed, auto-placed (:func:`pipeline.slicing.auto.auto_slice`
in a worker), given tendon values (:func:`pipeline.slicing.tendon.tendon_fractions`)
and exported (:func:`pipeline.io.points.save_study_points`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6.QtWidgets import QTableWidgetItem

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
from app.workspaces.slicer.meshes import auto_slice_task
from app.workspaces.slicer.slices_panel import TENDON_COLUMN
from pipeline.errors import MuscleBenchError
from pipeline.io.points import save_study_points
from pipeline.slicing.planes import check_slice_order, line_of_action, slice_mesh

SLICE_RGB = np.array([0.15, 0.85, 0.3])
TENDON_LOOP_RGB = np.array([0.75, 0.75, 0.95])
SELECTED_RGB = np.array([0.2, 0.95, 1.0])
LINE_RGB = (1.0, 0.2, 0.15)


class SliceEdits:
    """Slice edits (through the undo stack) and the slices' display."""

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
        return self.slices_panel.selected_index()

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
        """Run :func:`pipeline.slicing.auto.auto_slice` with ``n_planes`` in a worker;
        the result replaces the slices (one undo step) and stays editable."""
        if self.mesh is None:
            show_error(self, "Cannot auto-slice", "no mesh to slice: choose a muscle with a mesh first")
            return None
        if self._task is not None:
            return self._task
        mesh, set_ = self.mesh, self.slice_set
        self.progress.setVisible(True)
        self.auto_button.setEnabled(False)
        self._task = run_task(auto_slice_task, mesh, int(n_planes), self.axis_combo.currentData(), parent=self)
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
            from pipeline.slicing.tendon import tendon_fractions

            study = self.document.study
            tendon, muscle = self._tendon_masks()
            values = tendon_fractions([s.cut for s in self.slice_set.slices], tendon, muscle, study.affine)
            slices = [SlicerSlice(s.cut, float(np.clip(v, 0, 1))) for s, v in zip(self.slice_set.slices, values)]
            self._push(ReplaceSlicesCommand(self.slice_set, slices, "Tendon values from the outlines"))

    def _tendon_masks(self):
        from pipeline.io.outlines import list_outlined_muscles
        from pipeline.outline.masks import OUTLINES, MaskSource

        study = self.document.study
        if self.muscle in list_outlined_muscles(study):
            source = MaskSource(study, self.muscle, OUTLINES)
        elif self.truth is not None and self.muscle in {m.name for m in self.truth.muscles}:
            source = MaskSource.truth(study, self.muscle, truth=self.truth)
        else:
            raise MuscleBenchError(f"muscle {self.muscle!r} has no outlines in this study to measure its tendon from")
        return source.tendon_masks(), source.muscle_masks()

    def export_points(self) -> Path | None:
        """Write ``points/<muscle>.points`` (atomically) and tell the document."""
        path = None
        with error_dialog(self, "Cannot export the slices"):
            if len(self.slice_set) < 2:
                raise MuscleBenchError(
                    f"{self.muscle or 'muscle'}: expected at least 2 slices to export, got {len(self.slice_set)}"
                )
            check_slice_order([s.cut for s in self.slice_set.slices], names="slices")
            path = save_study_points(self.document.study, self.slice_set.to_muscle())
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
        self._filling_table = True
        self.slices_panel.fill_table(slices, positions_mm(slices))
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
        if self._filling_table or item.column() != TENDON_COLUMN:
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

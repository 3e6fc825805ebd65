"""File > Import labels and Export labels: label maps in and out of the open study.

Importing reads a ``.seg.nrrd``, NRRD or NIfTI label map or a folder of PNG
masks and traces it into outlines in a worker
(:func:`pipeline.outline.labels.plan_label_import`), then pushes the changed
slices of every muscle as one undo step (status ``imported``). A label map
on another grid is resampled only when the user agrees. Exporting writes the
outlines as a ``.seg.nrrd`` or NIfTI (:func:`pipeline.io.label_write.write_labels`).
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QObject
from PySide6.QtWidgets import QFileDialog, QMessageBox

from app.errors import show_error
from app.outline_commands import OutlineStore, push_edits
from app.worker import run_task
from pipeline.errors import CancelledError, MuscleBenchError

LABEL_FILTER = "Label maps (*.seg.nrrd *.nrrd *.nii *.nii.gz)"
EXPORT_FILTERS = "3D Slicer segmentation (*.seg.nrrd);;NIfTI label map (*.nii.gz);;NIfTI label map (*.nii)"


def _plan(study, path, resample, *, progress, cancelled):
    from pipeline.io.labels import read_labels
    from pipeline.outline.labels import plan_label_import

    progress("reading the label map", 0.1)
    lm = read_labels(path, grid=(study.affine, (study.n_slices, *study.shape)))
    if cancelled():
        raise CancelledError("label import cancelled")
    progress("tracing the labels", 0.3)
    return plan_label_import(study, lm, resample=resample)


def _export(study, path, *, progress, cancelled):
    from pipeline.io.label_write import write_labels
    from pipeline.outline.labels import labels_from_study

    progress("rasterising the outlines", 0.2)
    lm = labels_from_study(study)
    if cancelled():
        raise CancelledError("label export cancelled")
    progress("writing", 0.7)
    return write_labels(path, lm)


class LabelActions(QObject):
    """The label import and export of a main window's open study."""

    def __init__(self, window):
        super().__init__(window)
        self.window = window
        self.task = None
        self.last_plan = None

    @property
    def document(self):
        return self.window.document

    # -- import ---------------------------------------------------------------
    def choose_import(self, *, folder: bool = False) -> None:
        if folder:
            path = QFileDialog.getExistingDirectory(self.window, "Import a folder of PNG masks")
        else:
            path, _ = QFileDialog.getOpenFileName(self.window, "Import labels", "", LABEL_FILTER)
        if path:
            self.import_labels(path)

    def import_labels(self, path: str | Path, *, resample: bool = False):
        """Trace ``path`` into outlines in a worker, then push them as one undo step; returns the task."""
        if self.document is None or self.task is not None:
            return self.task
        self.document.message.emit(f"importing labels from {path} ...")
        task = run_task(_plan, self.document.study, str(path), resample, parent=self)
        task.finished.connect(lambda plan: self._on_planned(path, plan))
        task.failed.connect(lambda exc: self._on_import_failed(path, exc, resample))
        task.cancelledDone.connect(self._done)
        self.task = task
        return task

    def ask_resample(self, message: str) -> bool:
        """Ask whether to resample a label map on another grid."""
        answer = QMessageBox.question(
            self.window, "Resample the labels?", f"{message}\n\nResample the labels onto the study's grid?"
        )
        return answer == QMessageBox.StandardButton.Yes

    def _done(self) -> None:
        self.task = None

    def _on_import_failed(self, path, exc, resample: bool) -> None:
        self.task = None
        if isinstance(exc, MuscleBenchError) and "--resample" in str(exc) and not resample:
            if self.ask_resample(str(exc).replace(" (resample it onto the study's grid with --resample)", "")):
                self.import_labels(path, resample=True)
            return
        show_error(self.window, "Cannot import labels", exc)

    def _on_planned(self, path, plan) -> None:
        self.task = None
        self.last_plan = plan
        store = OutlineStore(self.document, self)
        edits = plan.edits(f"import labels from {Path(path).name}")
        stack = self.document.undo_stack
        stack.beginMacro(f"import labels from {Path(path).name}")
        try:
            for muscle_edits in edits.values():
                push_edits(self.document, store, muscle_edits)
        except MuscleBenchError as exc:
            show_error(self.window, "Cannot import labels", exc)
        finally:
            stack.endMacro()
        report = [f"{len(edits)} muscles imported: {', '.join(edits) or 'none changed'}"]
        if plan.empty:
            report.append(f"empty labels (no voxels): {', '.join(plan.empty)}")
        if plan.unknown:
            report.append("unknown label values: " + ", ".join(f"{v} (layer {layer})" for layer, v in plan.unknown))
        self.document.message.emit("; ".join(report))

    # -- export ---------------------------------------------------------------
    def choose_export(self) -> None:
        path, chosen = QFileDialog.getSaveFileName(self.window, "Export labels", "", EXPORT_FILTERS)
        if path:
            name = path.lower()
            if not name.endswith((".seg.nrrd", ".nii", ".nii.gz")):
                path += ".seg.nrrd" if "Slicer" in chosen else ".nii" if "(*.nii)" in chosen else ".nii.gz"
            self.export_labels(path)

    def export_labels(self, path: str | Path):
        """Write the study's outlines to ``path`` in a worker; returns the task."""
        if self.document is None or self.task is not None:
            return self.task
        task = run_task(_export, self.document.study, str(path), parent=self)
        task.finished.connect(self._on_exported)
        task.failed.connect(lambda exc: (self._done(), show_error(self.window, "Cannot export labels", exc)))
        task.cancelledDone.connect(self._done)
        self.task = task
        return task

    def _on_exported(self, written: dict) -> None:
        self.task = None
        extra = f" (and {written['names']})" if written.get("names") else ""
        self.document.message.emit(f"labels written to {written['path']}{extra}")

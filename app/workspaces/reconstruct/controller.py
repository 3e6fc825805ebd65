"""The surface workspace's actions: choosing the muscle and source, and
running :func:`~app.workspaces.reconstruct.sources.reconstruct_muscles`
(:func:`pipeline.surface.reconstruct.reconstruct` and
:func:`pipeline.surface.reconstruct.write_reconstruction`) in a worker with
progress and Cancel.

:class:`ReconstructController` is mixed into
:class:`~app.workspaces.reconstruct.workspace.ReconstructWorkspace`.
"""

from __future__ import annotations

from PySide6.QtCore import Qt

from app.errors import error_dialog, one_based_slices, show_error
from app.worker import run_task
from app.workspaces.reconstruct.sources import SOURCE_OUTLINES, SOURCE_TRUTH, reconstruct_muscles
from pipeline.errors import MuscleBenchError
from pipeline.surface.reconstruct import ReconstructParams


class ReconstructController:
    """Choices and runs of the surface workspace."""

    # -- choices ---------------------------------------------------------------
    @property
    def truth(self):
        """The phantom's truth (None for a real study), loaded on first use."""
        if not self._truth_loaded:
            self._truth_loaded = True
            if self.document.study.synthetic:
                try:
                    from pipeline.phantom.truth import load_truth

                    self._truth = load_truth(self.document.study)
                except (ImportError, MuscleBenchError, OSError):
                    self._truth = None
        return self._truth

    def refresh_muscles(self) -> None:
        """Fill the muscle and source choosers from the study's outlines and,
        for a phantom, its true muscles."""
        from pipeline.io.outlines import list_outlined_muscles

        current, source = self.muscle_combo.currentText(), self.source_combo.currentText()
        names = list_outlined_muscles(self.document.study)
        if self.truth is not None:
            names += [m.name for m in self.truth.muscles if m.name not in names]
        self.muscle_combo.clear()
        self.muscle_combo.addItems(names)
        self.source_combo.clear()
        self.source_combo.addItem(SOURCE_OUTLINES)
        if self.truth is not None:
            self.source_combo.addItem(SOURCE_TRUTH)
            self.source_combo.setItemData(
                1, "the phantom's true labels (synthetic ground truth)", Qt.ItemDataRole.ToolTipRole
            )
        for combo, text in ((self.muscle_combo, current), (self.source_combo, source)):
            if combo.findText(text) >= 0:
                combo.setCurrentIndex(combo.findText(text))
        if not source and self.truth is not None and not list_outlined_muscles(self.document.study):
            self.source_combo.setCurrentText(SOURCE_TRUTH)

    def muscles(self) -> list[str]:
        return [self.muscle_combo.itemText(i) for i in range(self.muscle_combo.count())]

    def current_muscle(self) -> str:
        return self.muscle_combo.currentText()

    def set_source(self, source: str) -> None:
        index = self.source_combo.findText(source)
        if index < 0:
            raise MuscleBenchError(f"source {source!r} is not available for this study")
        self.source_combo.setCurrentIndex(index)

    def set_muscle(self, name: str) -> None:
        index = self.muscle_combo.findText(name)
        if index < 0:
            raise MuscleBenchError(f"no muscle {name!r} to reconstruct (have {', '.join(self.muscles()) or 'none'})")
        self.muscle_combo.setCurrentIndex(index)
        self._on_muscle_chosen()

    def params(self) -> ReconstructParams:
        """The form as :class:`ReconstructParams` (raises on a bad combination)."""
        return self.params_panel.params()

    def set_params(self, params: ReconstructParams) -> None:
        """Show ``params`` in the form."""
        self.params_panel.set_params(params)

    # -- running --------------------------------------------------------------
    def start_reconstruction(self, muscles: list[str]):
        """Reconstruct ``muscles`` in a worker; returns the :class:`app.worker.Task`."""
        if self.task is not None:
            return self.task
        muscles = [m for m in muscles if m]
        task = None
        with error_dialog(self, "Cannot reconstruct"):
            if not muscles:
                raise MuscleBenchError("no muscle to reconstruct: outline one first")
            params = self.params()
            source = self.source_combo.currentText()
            truth = self.truth if source == SOURCE_TRUTH else None
            self.stage_table.start()
            self.progress.setValue(0)
            self.warnings_label.clear()
            task = run_task(reconstruct_muscles, self.document.study, muscles, source, params, truth, parent=self)
            task.progress.connect(self._on_task_progress)
            task.finished.connect(self._on_task_finished)
            task.failed.connect(self._on_task_failed)
            task.cancelledDone.connect(self._on_task_cancelled)
            self.task = task
            self._set_running(True)
            self.progress_label.setText(f"reconstructing {', '.join(muscles)} from {source} ...")
        return task

    def cancel(self) -> None:
        """Ask the running reconstruction to stop; no file of it is kept."""
        if self.task is not None:
            self.task.cancel()
            self.progress_label.setText("cancelling ...")

    def _set_running(self, running: bool) -> None:
        self.reconstruct_button.setEnabled(not running)
        self.reconstruct_all_button.setEnabled(not running)
        self.cancel_button.setEnabled(running)

    def _on_task_progress(self, stage: str, fraction: float) -> None:
        self.progress.setValue(int(round(1000 * fraction)))
        self.progress_label.setText(stage)
        self.stage_table.show_progress(stage.rsplit(": ", 1)[-1])

    def _on_task_finished(self, result) -> None:
        self.task = None
        self._set_running(False)
        self.last_result = result
        self.progress.setValue(1000)
        self.stage_table.set_all(100)
        self.progress_label.setText(f"done: {', '.join(m for m, _r, _p in result)}")
        for muscle, _rec, _paths in result:
            self.document.meshesChanged.emit(muscle)
        failures = getattr(result, "failures", [])
        if failures:
            names = ", ".join(m for m, _e in failures)
            self.progress_label.setText(f"done: {', '.join(m for m, _r, _p in result)}; not built: {names}")
            show_error(
                self,
                "Some muscles were not reconstructed",
                MuscleBenchError(
                    f"{len(failures)} of {len(failures) + len(result)} muscles were not built:\n"
                    + "\n".join(f"{m}: {one_based_slices(str(e))}" for m, e in failures)
                ),
            )
        muscle, rec, paths = result[-1]
        self.stage_table.fill(rec.stages)
        self.warnings_label.setText("<br>".join(f"⚠ {w}" for w in rec.warnings))
        if self.muscle_combo.findText(muscle) >= 0:
            self.muscle_combo.setCurrentIndex(self.muscle_combo.findText(muscle))
        self.show_meshes(muscle, rec.meshes)
        self.document.message.emit(f"{muscle}: meshes written to {paths['low'].parent}")

    def _on_task_failed(self, exc) -> None:
        self.task = None
        self._set_running(False)
        self.progress_label.setText("failed")
        if isinstance(exc, MuscleBenchError):
            exc = MuscleBenchError(one_based_slices(str(exc)))
        show_error(self, "Reconstruction failed", exc)

    def _on_task_cancelled(self) -> None:
        self.task = None
        self._set_running(False)
        self.progress.setValue(0)
        self.stage_table.set_all(None)
        self.progress_label.setText("cancelled: no files written")
        self.document.message.emit("reconstruction cancelled: no files written")

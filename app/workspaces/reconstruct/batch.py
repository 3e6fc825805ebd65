""" "Reconstruct all" on Dask: every outlined muscle as a task of
:func:`pipeline.batch.run.run_batch`, the code ``musclebench batch`` runs,
with a row per muscle (queued, running, done or failed with its message) and
Cancel. A failing muscle never stops the others.

:class:`BatchController` is mixed into
:class:`~app.workspaces.reconstruct.workspace.ReconstructWorkspace`; the rows
are a :class:`BatchRows` table.
"""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QColor
from PySide6.QtWidgets import QAbstractItemView, QHeaderView, QTableWidget, QTableWidgetItem

from app.errors import error_dialog, one_based_slices, show_error
from app.worker import run_task
from app.workspaces.reconstruct.sources import SOURCE_TRUTH
from pipeline.errors import MuscleBenchError

FAILED = QColor(220, 60, 60)


class BatchRows(QTableWidget):
    """One row per muscle of a batch: its state and, when done, its figures or error."""

    #: ``update(done, total, result or None, running)`` from the batch's worker thread.
    update = Signal(int, int, object, list)

    def __init__(self, parent=None):
        super().__init__(0, 3, parent)
        self.setHorizontalHeaderLabels(["muscle", "state", "s"])
        self.horizontalHeader().setSectionResizeMode(1, QHeaderView.ResizeMode.Stretch)
        self.verticalHeader().setVisible(False)
        self.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.update.connect(self._on_update, Qt.ConnectionType.QueuedConnection)
        self.rows: dict[str, int] = {}
        self.setVisible(False)

    def start(self, muscles: list[str]) -> None:
        self.setRowCount(len(muscles))
        self.rows = {m: i for i, m in enumerate(muscles)}
        for i, m in enumerate(muscles):
            self.setItem(i, 0, QTableWidgetItem(m))
            self.setItem(i, 1, QTableWidgetItem("queued"))
            self.setItem(i, 2, QTableWidgetItem(""))
        self.setVisible(True)

    def state(self, muscle: str) -> str:
        return self.item(self.rows[muscle], 1).text()

    def _on_update(self, done: int, total: int, result, running: list) -> None:
        for m in running:
            if m in self.rows and self.state(m) == "queued":
                self.item(self.rows[m], 1).setText("running")
        if result is None or result["muscle"] not in self.rows:
            return
        row = self.rows[result["muscle"]]
        if result["ok"]:
            rec = result["steps"].get("reconstruct", {})
            text = f"done: {rec.get('volume_mm3', 0.0):.1f} mm^3, {rec.get('triangles', 0)} triangles"
        else:
            text = f"failed: {one_based_slices(str(result['error']))}"
            self.item(row, 1).setForeground(FAILED)
        self.item(row, 1).setText(text)
        self.item(row, 1).setToolTip(text)
        self.item(row, 2).setText(f"{result['seconds']:.1f}")

    def cancelled(self) -> None:
        for m, row in self.rows.items():
            if self.state(m) in ("queued", "running"):
                self.item(row, 1).setText("cancelled")


def _run(study_root, muscles, params, *, progress, cancelled, report):
    """The worker's job: the batch, reporting each muscle to the rows."""
    from pipeline.batch.run import run_batch

    def on_progress(done, total, result, running):
        report(done, total, result, list(running))
        progress(f"{done}/{total} muscles" + (f", running {', '.join(running)}" if running else ""), done / total)

    return run_batch(
        study_root, muscles, steps=("reconstruct",), params=params, progress=on_progress, cancelled=cancelled
    )


class BatchController:
    """``Reconstruct all``: the batch from the outlines, the single-process chain from a phantom's truth."""

    def reconstruct_all(self):
        """Reconstruct every outlined muscle on a local Dask cluster; returns the :class:`app.worker.Task`."""
        from pipeline.io.outlines import list_outlined_muscles

        if self.source_combo.currentText() == SOURCE_TRUTH:
            return self.start_reconstruction(self.muscles())
        if self.task is not None:
            return self.task
        task = None
        with error_dialog(self, "Cannot reconstruct"):
            muscles = list_outlined_muscles(self.document.study)
            if not muscles:
                raise MuscleBenchError("no outlined muscle to reconstruct: outline one first")
            params = self.params()
            self.batch_rows.start(muscles)
            self.progress.setValue(0)
            self.warnings_label.clear()
            task = run_task(
                _run, self.document.study.root, muscles, params, report=self.batch_rows.update.emit, parent=self
            )
            task.progress.connect(self._on_task_progress)
            task.finished.connect(self._on_batch_finished)
            task.failed.connect(self._on_task_failed)
            task.cancelledDone.connect(self._on_batch_cancelled)
            self.task = task
            self._set_running(True)
            self.progress_label.setText(f"reconstructing {len(muscles)} muscles on a local Dask cluster ...")
        return task

    def _on_batch_finished(self, result) -> None:
        self.task = None
        self._set_running(False)
        self.last_batch = result
        self.progress.setValue(1000)
        done = [r["muscle"] for r in result.results if r["ok"]]
        for muscle in done:
            self.document.meshesChanged.emit(muscle)
        failed = result.failed
        self.progress_label.setText(
            f"done: {len(done)} of {len(result.results)} muscles"
            + (f"; failed: {', '.join(r['muscle'] for r in failed)}" if failed else "")
        )
        if failed:
            self.document.message.emit("; ".join(f"{r['muscle']}: {one_based_slices(str(r['error']))}" for r in failed))
        if done:
            try:
                self.set_muscle(done[-1])
            except MuscleBenchError as exc:
                show_error(self, "Cannot show the meshes", exc)

    def _on_batch_cancelled(self) -> None:
        self.batch_rows.cancelled()
        self._on_task_cancelled()
        self.progress_label.setText("cancelled: muscles already written are kept whole, no partial files")

"""The timeline's exports: PNG frames and movies rendered on the GUI thread
one frame per timer tick and written by a worker; the ``.vtp`` series and
the measures CSV wholly in a worker. All show progress and Cancel.

:class:`TimelineExports` is mixed into
:class:`~app.workspaces.timeline.workspace.TimelineWorkspace`.
"""

from __future__ import annotations

import queue
from pathlib import Path

import numpy as np
from PySide6.QtCore import QTimer
from PySide6.QtWidgets import QFileDialog

from app.errors import error_dialog, show_error
from app.worker import run_task
from app.workspaces.timeline.jobs import write_frames
from pipeline.playback.export import FrameWriter, export_measures_csv, export_vtp_series

#: Wait between two exported frames, ms (the GUI's other work runs in between).
EXPORT_TICK_MS = 1


class TimelineExports:
    """Export actions of the timeline."""

    def _update_enabled(self) -> None:
        self.export_page.set_busy(ready=self.scene is not None, busy=self.export_task is not None)

    def _start_task(self, task, what: str) -> None:
        self.export_task = task
        self.progress.setValue(0)
        self.export_label.setText(f"{what}...")
        task.progress.connect(
            lambda stage, f: (
                self.progress.setValue(int(1000 * f)),
                self.export_label.setText(f"{stage}: {100 * f:.0f}%"),
            )
        )
        task.finished.connect(lambda result: self._on_export_finished(what, result))
        task.failed.connect(lambda exc: self._on_export_failed(what, exc))
        task.cancelledDone.connect(lambda: self._on_export_finished(what, None))
        self._update_enabled()

    def export_vtp(self, folder: str | Path):
        """Start the ``.vtp`` series export into ``folder`` (a worker); returns the task."""
        task = run_task(export_vtp_series, self.scene.snapshot(), folder, parent=self)
        self._start_task(task, "writing the .vtp series")
        return task

    def export_csv(self, path: str | Path):
        """Start the measures CSV export to ``path`` (a worker); returns the task."""
        task = run_task(export_measures_csv, self.scene.snapshot(), path, parent=self)
        self._start_task(task, "writing the measures CSV")
        return task

    def export_frames(self, target: str | Path):
        """Start rendering every frame to PNGs in a folder or to a ``.mp4`` movie.

        Frames are drawn on the GUI thread, one per timer tick (playback is
        paused), and written by a worker. The timer is single-shot and
        restarted after each frame, so every other timer gets its turn
        between two frames. Returns the writer's task.
        """
        self.bar.pause()
        scene = self.scene
        total = scene.params.frames
        frames: queue.Queue = queue.Queue(maxsize=8)
        writer = FrameWriter(target, fps=scene.params.fps)
        task = run_task(write_frames, frames, writer, total, parent=self)
        self._start_task(task, f"rendering {total} frames")
        state = {"next": 0, "home": self.bar.frame}

        def tick():
            if task.is_cancelled() or state["next"] >= total:
                frames.put(None)
                self.bar.seek(state["home"])
                return
            if not (frames.full() or self.preparing):
                self.show_frame(state["next"])
                frames.put(self.rendered_image())
                state["next"] += 1
            if not self._closed:
                self._export_timer.start()

        self._export_timer = QTimer(self)
        self._export_timer.setSingleShot(True)
        self._export_timer.setInterval(EXPORT_TICK_MS)
        self._export_timer.timeout.connect(tick)
        self._export_timer.start()
        return task

    def rendered_image(self) -> np.ndarray:
        """The frame the view last rendered, (H, W, 3) uint8, read back
        without rendering it again (a screenshot would render twice)."""
        return np.asarray(self.plotter.image)[..., :3].copy()

    def cancel_export(self) -> None:
        if self.export_task is not None:
            self.export_task.cancel()
            self.export_label.setText("cancelling...")

    def _on_export_finished(self, what: str, result) -> None:
        self.export_task = None
        self._update_enabled()
        if result is None:
            self.export_label.setText(f"{what}: cancelled")
        else:
            shown = result[0] if isinstance(result, list) and result else result
            count = f" ({len(result)} files)" if isinstance(result, list) else ""
            self.export_label.setText(f"{what}: done, {shown}{count}")
            self.progress.setValue(1000)
            self.document.message.emit(f"exported {shown}{count}")

    def _on_export_failed(self, what: str, exc) -> None:
        if self._export_timer is not None:
            self._export_timer.stop()
        self.export_task = None
        self._update_enabled()
        self.export_label.setText(f"{what}: failed")
        show_error(self, "Export failed", exc)

    def _on_render_export_clicked(self, *, movie: bool) -> None:
        if movie:
            path, _ = QFileDialog.getSaveFileName(self, "Export movie", "timeline.mp4", "MP4 movies (*.mp4)")
            if path and not path.lower().endswith(".mp4"):
                path += ".mp4"
        else:
            path = QFileDialog.getExistingDirectory(self, "Export PNG frames into a folder")
        if path:
            with error_dialog(self, "Cannot export"):
                self.export_frames(path)

    def _on_vtp_clicked(self) -> None:
        path = QFileDialog.getExistingDirectory(self, "Export a .vtp series into a folder")
        if path:
            with error_dialog(self, "Cannot export"):
                self.export_vtp(path)

    def _on_csv_export_clicked(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Export measures", "measures.csv", "CSV files (*.csv)")
        if path:
            with error_dialog(self, "Cannot export"):
                self.export_csv(path)

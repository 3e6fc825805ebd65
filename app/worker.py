"""Long work off the GUI thread, with progress and Cancel.

``run_task(fn, ...)`` calls ``fn(*args, progress=..., cancelled=..., **kwargs)``
in a thread pool. ``progress(stage, fraction)`` and ``cancelled()`` are the
callbacks the pipeline functions take; the task's signals arrive on the GUI
thread. The job starts on the next turn of the event loop, so the caller
connects the task's signals first and a fast job's result is never emitted
to no one.
"""

from __future__ import annotations

import threading
from typing import Any, Callable

from PySide6.QtCore import QObject, QRunnable, QThreadPool, QTimer, Signal

from pipeline.errors import CancelledError


class Task(QObject):
    """A running job: ``progress(stage, fraction)``, ``finished(result)``,
    ``failed(exception)``, ``cancelledDone()``."""

    progress = Signal(str, float)
    finished = Signal(object)
    failed = Signal(object)
    cancelledDone = Signal()

    def __init__(self, parent: QObject | None = None):
        super().__init__(parent)
        self._cancel = threading.Event()
        self.done = threading.Event()

    def cancel(self) -> None:
        """Ask the job to stop at its next check (a job not started yet never starts)."""
        self._cancel.set()

    def _start(self, runnable: QRunnable) -> None:
        if self.is_cancelled():
            self.cancelledDone.emit()
            self.done.set()
            return
        QThreadPool.globalInstance().start(runnable)

    def is_cancelled(self) -> bool:
        return self._cancel.is_set()


class _Runnable(QRunnable):
    def __init__(self, task: Task, fn: Callable[..., Any], args, kwargs):
        super().__init__()
        self.task, self.fn, self.args, self.kwargs = task, fn, args, kwargs
        self.setAutoDelete(True)

    def run(self) -> None:
        task = self.task
        try:
            result = self.fn(
                *self.args,
                progress=lambda s, f: task.progress.emit(str(s), float(f)),
                cancelled=task.is_cancelled,
                **self.kwargs,
            )
        except CancelledError:
            task.cancelledDone.emit()
        except Exception as exc:  # noqa: BLE001 - reported to the GUI
            task.failed.emit(exc)
        else:
            if task.is_cancelled():
                task.cancelledDone.emit()
            else:
                task.finished.emit(result)
        finally:
            task.done.set()


def run_task(fn: Callable[..., Any], *args, parent: QObject | None = None, **kwargs) -> Task:
    """Start ``fn`` in the global thread pool on the next event-loop turn and
    return its :class:`Task` (connect its signals now)."""
    task = Task(parent)
    runnable = _Runnable(task, fn, args, kwargs)
    QTimer.singleShot(0, task, lambda: task._start(runnable))
    return task

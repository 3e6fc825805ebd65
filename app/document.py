"""The open study as the GUI sees it: the study, the current slice, the undo
stack, and the signals every workspace listens to."""

from __future__ import annotations

from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QUndoStack

from pipeline.io.study import Study


class StudyDocument(QObject):
    """One study open in the workbench.

    All edits go through :attr:`undo_stack` (one stack for everything, so
    Ctrl+Z undoes the last thing the user did, whatever the workspace).
    """

    sliceChanged = Signal(int)
    muscleChanged = Signal(str)
    outlinesChanged = Signal(str)
    meshesChanged = Signal(str)
    pointsChanged = Signal(str)
    message = Signal(str)

    def __init__(self, study: Study, parent: QObject | None = None):
        super().__init__(parent)
        self.study = study
        self.undo_stack = QUndoStack(self)
        self.undo_stack.setUndoLimit(500)
        self._slice = 0
        self._muscle = ""

    @property
    def read_only(self) -> str:
        """Why nothing may be saved (another window edits the study), or ""."""
        return self.study.read_only

    @property
    def current_slice(self) -> int:
        return self._slice

    def set_slice(self, k: int) -> None:
        k = max(0, min(int(k), self.study.n_slices - 1))
        if k != self._slice:
            self._slice = k
            self.sliceChanged.emit(k)

    def step_slice(self, step: int) -> None:
        self.set_slice(self._slice + step)

    @property
    def current_muscle(self) -> str:
        return self._muscle

    def set_muscle(self, name: str) -> None:
        if name != self._muscle:
            self._muscle = name
            self.muscleChanged.emit(name)

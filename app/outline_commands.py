"""Undoable outline edits: the pipeline's :class:`~pipeline.io.outlines.OutlineEdit`
wrapped in a ``QUndoCommand`` on the document's one undo stack.

The workspace computes the edit first (the outline before and after, by a
pipeline function), then pushes an :class:`OutlineEditCommand`; its
``redo()`` applies the edit with :func:`~pipeline.io.outlines.commit_edit`, which
saves ``outlines/<muscle>.json`` at once, and ``undo()`` reverts it the same
way, so the file on disk always matches what the user sees. One command may
hold several slices' edits (propagation, interpolation): one step to undo.

A rough outline retuned with the threshold sliders merges into the command
of its seed click (``mergeWith``), so "click, then tune" is one undo step.
A vertex drag is pushed once, at release.
"""

from __future__ import annotations

from PySide6.QtCore import QObject
from PySide6.QtGui import QUndoCommand

from pipeline.errors import MuscleBenchError
from pipeline.io.outlines import (
    MuscleOutlines,
    OutlineEdit,
    apply_edit,
    load_outlines,
    merge_outlines,
    outlines_path,
)

#: Command ids for ``mergeWith`` (Qt requires a non-negative int).
ROUGH_OUTLINE_ID = 4101


class OutlineStore(QObject):
    """The study's outlines as the GUI holds them: loaded once per muscle,
    reloaded when the file on disk changed behind our back (the CLI, another
    workspace)."""

    def __init__(self, document, parent: QObject | None = None):
        super().__init__(parent)
        self.document = document
        self._cache: dict[str, tuple[tuple[int, int] | None, MuscleOutlines]] = {}

    @property
    def study(self):
        return self.document.study

    def _stamp(self, muscle: str) -> tuple[int, int] | None:
        path = outlines_path(self.study, muscle)
        try:
            st = path.stat()
        except FileNotFoundError:
            return None
        return st.st_mtime_ns, st.st_size

    def get(self, muscle: str) -> MuscleOutlines:
        """The outlines of ``muscle`` (empty when it has none yet)."""
        stamp = self._stamp(muscle)
        cached = self._cache.get(muscle)
        if cached is None or cached[0] != stamp:
            outlines = load_outlines(self.study, muscle)
            self._cache[muscle] = (stamp, outlines)
            return outlines
        return cached[1]

    def commit(self, edits: list[OutlineEdit], *, undo: bool = False) -> MuscleOutlines:
        """Apply (or revert) ``edits`` of one muscle and save the file once.

        Raises MuscleBenchError, with the outlines unchanged on disk, when an
        edit does not start from the slice's current state.
        """
        muscle = edits[0].muscle
        base = outlines = self.get(muscle)
        for edit in reversed(edits) if undo else edits:
            outlines = apply_edit(outlines, edit, undo=undo)
        outlines = merge_outlines(self.study, outlines, base=base)
        self._cache[muscle] = (self._stamp(muscle), outlines)
        self.document.outlinesChanged.emit(muscle)
        return outlines

    def check(self, edits: list[OutlineEdit]) -> None:
        """Raise MuscleBenchError unless ``edits`` apply to the current outlines."""
        outlines = self.get(edits[0].muscle)
        for edit in edits:
            outlines = apply_edit(outlines, edit)


class OutlineEditCommand(QUndoCommand):
    """Apply one or more :class:`OutlineEdit` of one muscle as one undo step.

    Parameters
    ----------
    store : OutlineStore
    edits : list of OutlineEdit
        Edits of the same muscle, applied in order (reverted in reverse).
    label : str, optional
        The undo history's text; the first edit's label by default.
    merge_key : hashable, optional
        Commands with the same key merge (rough outline retuning); ``None``
        never merges.
    """

    def __init__(self, store: OutlineStore, edits: list[OutlineEdit], *, label: str | None = None, merge_key=None):
        if not edits:
            raise MuscleBenchError("an outline command needs at least one edit")
        if len({e.muscle for e in edits}) != 1:
            raise MuscleBenchError("an outline command edits one muscle")
        super().__init__(label or f"{edits[0].label} ({edits[0].muscle})")
        self.store = store
        self.edits = list(edits)
        self.merge_key = merge_key
        self.error: str | None = None

    @property
    def muscle(self) -> str:
        return self.edits[0].muscle

    def _commit(self, undo: bool) -> None:
        try:
            self.store.commit(self.edits, undo=undo)
        except (MuscleBenchError, OSError) as exc:
            self.error = str(exc)
            self.store.document.message.emit(str(exc))
            self.setObsolete(True)

    def redo(self) -> None:
        self._commit(undo=False)

    def undo(self) -> None:
        self._commit(undo=True)

    def id(self) -> int:
        return ROUGH_OUTLINE_ID if self.merge_key is not None else -1

    def mergeWith(self, other: QUndoCommand) -> bool:
        """Fold a retuned rough outline of the same seed into this command."""
        if not isinstance(other, OutlineEditCommand) or other.merge_key != self.merge_key:
            return False
        if len(self.edits) != 1 or len(other.edits) != 1:
            return False
        mine, theirs = self.edits[0], other.edits[0]
        if (mine.muscle, mine.slice) != (theirs.muscle, theirs.slice):
            return False
        self.edits = [OutlineEdit(mine.muscle, mine.slice, mine.before, theirs.after, mine.label)]
        return True


def push_edits(
    document, store: OutlineStore, edits: list[OutlineEdit], *, label: str | None = None, merge_key=None
) -> None:
    """Check ``edits`` against the current outlines, then push them as one
    command on the document's undo stack (which applies and saves them).

    Raises MuscleBenchError, pushing nothing, when they do not apply.
    """
    store.check(edits)
    document.undo_stack.push(OutlineEditCommand(store, edits, label=label, merge_key=merge_key))

"""The slice planes being placed on a muscle mesh, and the undo commands that
edit them.

:class:`SliceSet` holds the slices of the muscle in the slice-plane
workspace, origin to insertion, each a :class:`pipeline.slicing.planes.MeshSlice`
with a tendon value. The workspace computes an edit (the new cut, its place
in the list) first, checks it, and pushes one of the ``QUndoCommand``\\ s
below onto the document's undo stack; ``redo`` and ``undo`` only swap the
stored values in and out.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QUndoCommand

from pipeline.errors import MuscleBenchError
from pipeline.io.points import PointsMuscle
from pipeline.slicing.planes import MeshSlice, check_slice_order


@dataclass(frozen=True)
class SlicerSlice:
    """One placed slice: the cut and its tendon fraction (0 muscle to 1 tendon)."""

    cut: MeshSlice
    tendon: float = 0.0

    @property
    def centroid(self) -> np.ndarray:
        return self.cut.centroid

    @property
    def normal(self) -> np.ndarray:
        return self.cut.normal

    @property
    def points(self) -> np.ndarray:
        return self.cut.points

    @property
    def origin(self) -> np.ndarray:
        return self.cut.origin


def insertion_index(slices: list[SlicerSlice], cut: MeshSlice) -> int:
    """Where ``cut`` belongs in ``slices`` (ordered origin to insertion, each
    normal pointing towards the insertion): after every slice whose plane
    its centroid lies in front of."""
    return int(sum(float((cut.centroid - s.centroid) @ s.normal) > 0.0 for s in slices))


def check_neighbours(slices: list[SlicerSlice], index: int) -> None:
    """Check that slice ``index`` does not cross its neighbours inside the muscle.

    Raises
    ------
    MuscleBenchError
        Naming the two slices that cross.
    """
    lo, hi = max(0, index - 1), min(len(slices), index + 2)
    window = [s.cut for s in slices[lo:hi]]
    try:
        check_slice_order(window, names="slices")
    except MuscleBenchError as exc:
        text = str(exc)
        for k in range(len(window) - 1, -1, -1):
            text = text.replace(f"slices {k} and {k + 1}", f"slices {lo + k + 1} and {lo + k + 2}")
        raise MuscleBenchError(text) from exc


def positions_mm(slices: list[SlicerSlice]) -> np.ndarray:
    """(P,) distance of each slice's centroid from the first along the line of action."""
    if not slices:
        return np.zeros(0)
    c = np.array([s.centroid for s in slices])
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))]


class SliceSet(QObject):
    """The slices of one muscle, origin to insertion; ``changed()`` after every edit."""

    changed = Signal()

    def __init__(self, name: str = "", parent: QObject | None = None):
        super().__init__(parent)
        self.name = name
        self._slices: list[SlicerSlice] = []

    def __len__(self) -> int:
        return len(self._slices)

    def __getitem__(self, index: int) -> SlicerSlice:
        return self._slices[index]

    @property
    def slices(self) -> list[SlicerSlice]:
        """A copy of the list of slices."""
        return list(self._slices)

    def set_slices(self, slices: list[SlicerSlice]) -> None:
        self._slices = list(slices)
        self.changed.emit()

    def insert(self, index: int, s: SlicerSlice) -> None:
        self._slices.insert(index, s)
        self.changed.emit()

    def pop(self, index: int) -> SlicerSlice:
        s = self._slices.pop(index)
        self.changed.emit()
        return s

    def replace(self, index: int, s: SlicerSlice) -> None:
        self._slices[index] = s
        self.changed.emit()

    def to_muscle(self) -> PointsMuscle:
        """The slices as a ``.points`` muscle (planes origin to insertion)."""
        return PointsMuscle(name=self.name, planes=[s.cut.to_plane(s.tendon) for s in self._slices])


class AddSliceCommand(QUndoCommand):
    """Insert a slice at ``index``."""

    def __init__(self, slice_set: SliceSet, index: int, s: SlicerSlice):
        super().__init__(f"Add slice {index + 1}")
        self.slice_set, self.index, self.slice = slice_set, index, s

    def redo(self) -> None:
        self.slice_set.insert(self.index, self.slice)

    def undo(self) -> None:
        self.slice_set.pop(self.index)


class DeleteSliceCommand(QUndoCommand):
    """Remove the slice at ``index``."""

    def __init__(self, slice_set: SliceSet, index: int):
        super().__init__(f"Delete slice {index + 1}")
        self.slice_set, self.index = slice_set, index
        self.slice = slice_set[index]

    def redo(self) -> None:
        self.slice_set.pop(self.index)

    def undo(self) -> None:
        self.slice_set.insert(self.index, self.slice)


class MoveSliceCommand(QUndoCommand):
    """Replace the slice at ``old_index`` by a new cut placed at ``new_index``
    (the index in the list without the old slice)."""

    def __init__(self, slice_set: SliceSet, old_index: int, new_index: int, s: SlicerSlice):
        super().__init__(f"Move slice {old_index + 1}")
        self.slice_set, self.old_index, self.new_index = slice_set, old_index, new_index
        self.old, self.new = slice_set[old_index], s

    def redo(self) -> None:
        slices = self.slice_set.slices
        slices.pop(self.old_index)
        slices.insert(self.new_index, self.new)
        self.slice_set.set_slices(slices)

    def undo(self) -> None:
        slices = self.slice_set.slices
        slices.pop(self.new_index)
        slices.insert(self.old_index, self.old)
        self.slice_set.set_slices(slices)


class SetTendonCommand(QUndoCommand):
    """Set the tendon fraction of the slice at ``index``."""

    def __init__(self, slice_set: SliceSet, index: int, tendon: float):
        tendon = float(tendon)
        if not (np.isfinite(tendon) and 0.0 <= tendon <= 1.0):
            raise MuscleBenchError(f"slice {index + 1}: expected a tendon value from 0 to 1, got {tendon}")
        super().__init__(f"Set tendon of slice {index + 1} to {tendon:g}")
        self.slice_set, self.index = slice_set, index
        self.old, self.new = slice_set[index].tendon, tendon

    def redo(self) -> None:
        self.slice_set.replace(self.index, replace(self.slice_set[self.index], tendon=self.new))

    def undo(self) -> None:
        self.slice_set.replace(self.index, replace(self.slice_set[self.index], tendon=self.old))


class ReplaceSlicesCommand(QUndoCommand):
    """Replace every slice at once (auto-slice, reverse direction, load)."""

    def __init__(self, slice_set: SliceSet, slices: list[SlicerSlice], text: str):
        super().__init__(text)
        self.slice_set = slice_set
        self.old, self.new = slice_set.slices, list(slices)

    def redo(self) -> None:
        self.slice_set.set_slices(self.new)

    def undo(self) -> None:
        self.slice_set.set_slices(self.old)


class AutoSliceCommand(ReplaceSlicesCommand):
    """The slices of :func:`pipeline.slicing.auto.auto_slice` replace the list."""

    def __init__(self, slice_set: SliceSet, slices: list[SlicerSlice]):
        super().__init__(slice_set, slices, f"Auto-slice {len(slices)} planes")

"""The label map model shared by reading, fitting and writing label maps.

A :class:`LabelMap` is a stack of integer layers on one voxel grid, its
affine (``[col, row, k, 1]`` to world mm in
:data:`pipeline.geometry.WORLD_SPACE`, left-posterior-superior, as a study's)
and the segments it holds: a name, a colour, a layer and the value that marks
the segment's voxels in that layer. Layers let segments overlap, as in 3D
Slicer; a plain label map has one. Kept below :mod:`pipeline.io.labels`,
:mod:`pipeline.io.label_grid` and :mod:`pipeline.io.label_write` so that
each of them can use it and the first can re-export the others.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.errors import MuscleBenchError

#: File names :func:`read_labels` and :func:`write_labels` know.
LABEL_SUFFIXES = (".seg.nrrd", ".nrrd", ".nii", ".nii.gz")

#: NIfTI's world (RAS) from ours (LPS): x and y negated.
LPS_TO_RAS = np.diag([-1.0, -1.0, 1.0, 1.0])

#: Index axes (col, row, k) of a study's grid as world axes and signs (nibabel orientation).
STUDY_ORIENTATION = np.array([[0.0, 1.0], [1.0, 1.0], [2.0, -1.0]])

#: Segment colours when a file names none (RGB 0 to 1).
PALETTE = (
    (0.89, 0.10, 0.11),
    (0.22, 0.49, 0.72),
    (0.30, 0.69, 0.29),
    (0.60, 0.31, 0.64),
    (1.00, 0.50, 0.00),
    (1.00, 1.00, 0.20),
    (0.65, 0.34, 0.16),
    (0.97, 0.51, 0.75),
    (0.40, 0.76, 0.65),
    (0.99, 0.55, 0.38),
)


@dataclass(frozen=True)
class Segment:
    """One labelled structure: its name, colour, layer and label value."""

    name: str
    value: int = 1
    layer: int = 0
    color: tuple[float, ...] = PALETTE[0]

    def to_dict(self) -> dict:
        return {"name": self.name, "value": self.value, "layer": self.layer, "color": list(self.color)}


@dataclass
class LabelMap:
    """Integer layers on one grid, its affine and the segments they hold.

    Attributes
    ----------
    layers : (L, K, H, W) ndarray of unsigned int
        0 is background; a segment's voxels hold its value in its layer.
    affine : (4, 4) ndarray
        ``[col, row, k, 1]`` to world mm, left-posterior-superior.
    segments : list of Segment
    source : str
        Where the map came from, for messages.
    unknown : list of (int, int)
        ``(layer, value)`` pairs found in the data that no segment names.
    cropped : bool
        The file may hold a crop of the grid it was drawn on (3D Slicer
        writes segmentations cropped to their extent), so it is placed on a
        study's grid by its origin, whole voxels away.
    """

    layers: np.ndarray
    affine: np.ndarray
    segments: list = field(default_factory=list)
    source: str = "label map"
    unknown: list = field(default_factory=list)
    cropped: bool = False

    def __post_init__(self) -> None:
        layers = np.asarray(self.layers)
        if layers.ndim == 3:
            layers = layers[None]
        if layers.ndim != 4 or 0 in layers.shape:
            raise MuscleBenchError(f"{self.source}: expected a non-empty 3D label volume, got shape {layers.shape}")
        if not np.issubdtype(layers.dtype, np.integer):
            raise MuscleBenchError(f"{self.source}: label values must be integers, got {layers.dtype}")
        self.layers = layers
        self.affine = _check_affine(self.affine, self.source)

    @property
    def shape(self) -> tuple[int, ...]:
        """``(K, H, W)`` of the grid."""
        return tuple(int(n) for n in self.layers.shape[1:])

    @property
    def spacing(self) -> np.ndarray:
        """Voxel size in mm along col, row and slice."""
        return np.linalg.norm(self.affine[:3, :3], axis=0)

    def segment(self, name: str) -> Segment:
        for s in self.segments:
            if s.name == name:
                return s
        raise MuscleBenchError(f"{self.source}: no segment {name!r}; it has {', '.join(s.name for s in self.segments)}")

    def mask(self, segment: Segment | str) -> np.ndarray:
        """``(K, H, W)`` bool voxels of ``segment``."""
        seg = self.segment(segment) if isinstance(segment, str) else segment
        return self.layers[seg.layer] == seg.value

    def boxes(self) -> dict[str, tuple[slice, slice, slice] | None]:
        """Each segment's bounding box as ``(K, H, W)`` slices (None when empty), in one pass per layer."""
        from scipy.ndimage import find_objects

        out: dict[str, tuple[slice, slice, slice] | None] = {}
        for layer in range(self.layers.shape[0]):
            segs = [s for s in self.segments if s.layer == layer]
            if not segs:
                continue
            top = max(s.value for s in segs)
            data = self.layers[layer]
            if data.max(initial=0) > top:
                data = np.where(data <= top, data, 0)
            objects = find_objects(data, max_label=top)
            for s in segs:
                out[s.name] = objects[s.value - 1] if s.value >= 1 else None
        return out

    def empty_segments(self) -> list[str]:
        """Names of the segments with no voxels."""
        return [name for name, box in self.boxes().items() if box is None]


def _check_affine(affine, source: str) -> np.ndarray:
    a = np.asarray(affine, float)
    if a.shape != (4, 4) or not np.all(np.isfinite(a)):
        raise MuscleBenchError(f"{source}: expected a finite 4x4 affine, got {a.tolist() if a.size <= 16 else a.shape}")
    if abs(np.linalg.det(a[:3, :3])) < 1e-12:
        raise MuscleBenchError(f"{source}: the voxel axes are degenerate (space directions {a[:3, :3].T.tolist()})")
    return a


def label_kind(path: str | Path) -> str:
    """``"seg.nrrd"``, ``"nrrd"``, ``"nifti"`` or ``"png"`` (a folder) for ``path``."""
    path = Path(path)
    name = path.name.lower()
    if path.is_dir():
        return "png"
    if name.endswith(".seg.nrrd"):
        return "seg.nrrd"
    if name.endswith(".nrrd"):
        return "nrrd"
    if name.endswith((".nii", ".nii.gz")):
        return "nifti"
    raise MuscleBenchError(
        f"{path}: expected a label map ({', '.join(LABEL_SUFFIXES)}) or a folder of PNG masks, got {path.name!r}"
    )

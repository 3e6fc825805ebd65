"""Putting a :class:`~pipeline.io.label_map.LabelMap` on a study's grid.

:func:`fit_to_grid` reorients a label map losslessly to the study's index
axes, places a cropped one inside the study's stack, and compares the grids
(:func:`geometry_differences`); it resamples (:func:`resample_labels`) only
when the user asks, since resampling can move a boundary by a voxel. Kept
apart from reading and writing, which never change the grid.
"""

from __future__ import annotations

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.io.label_map import STUDY_ORIENTATION, LabelMap, _check_affine


def reorient_labels(lm: LabelMap, orientation: np.ndarray = STUDY_ORIENTATION) -> LabelMap:
    """The same voxels with the index axes flipped and swapped to ``orientation`` (a study's by default).

    Lossless: only the order in which the voxels are stored changes, and the
    affine with it, so every voxel keeps its place in the world.
    """
    from nibabel.orientations import apply_orientation, inv_ornt_aff, io_orientation, ornt_transform

    current = io_orientation(lm.affine)
    transform = ornt_transform(current, np.asarray(orientation, float))
    if np.array_equal(transform, [[0, 1], [1, 1], [2, 1]]):
        return lm
    ijk = lm.layers.transpose(3, 2, 1, 0)
    moved = apply_orientation(ijk, transform)
    affine = lm.affine @ inv_ornt_aff(transform, ijk.shape[:3])
    return LabelMap(
        np.ascontiguousarray(moved.transpose(3, 2, 1, 0)), affine, lm.segments, lm.source, lm.unknown, lm.cropped
    )


def geometry_differences(
    lm: LabelMap, affine: np.ndarray, shape: tuple[int, ...], *, tolerance_voxels: float = 0.5
) -> list[str]:
    """How the label map's grid differs from ``affine`` and ``shape`` by more than ``tolerance_voxels``.

    Size must match exactly; spacing, orientation and origin are compared by
    how far they move a voxel centre (at the far corner of the grid), in
    voxels of the study. An empty list means the grids agree.
    """
    a = np.asarray(affine, float)
    shape = tuple(int(n) for n in shape)
    diffs = []
    if lm.shape != shape:
        diffs.append(f"size {_xyz(lm.shape[::-1], '{:d}')} voxels, the study's {_xyz(shape[::-1], '{:d}')}")
    extent = np.array(shape[::-1], float) - 1.0
    spacing = np.linalg.norm(a[:3, :3], axis=0)
    mine = lm.spacing
    if np.any(np.abs(mine - spacing) * np.maximum(extent, 1.0) > tolerance_voxels * spacing):
        diffs.append(f"spacing {_xyz(mine)} mm, the study's {_xyz(spacing)} mm")
    units = lm.affine[:3, :3] / mine
    study_units = a[:3, :3] / spacing
    drift = np.linalg.norm(units - study_units, axis=0) * extent * spacing
    if np.any(drift > tolerance_voxels * spacing.min()):
        angles = np.degrees(np.arccos(np.clip((units * study_units).sum(axis=0), -1.0, 1.0)))
        diffs.append(
            "orientation: the column, row and slice axes turn by "
            f"{_xyz(angles, '{:.2f}')} degrees from the study's (directions {np.round(lm.affine[:3, :3].T, 4).tolist()}"
            f", the study's {np.round(a[:3, :3].T, 4).tolist()})"
        )
    offset = np.linalg.solve(a[:3, :3], lm.affine[:3, 3] - a[:3, 3])
    if np.any(np.abs(offset) > tolerance_voxels):
        diffs.append(
            f"origin {_xyz(lm.affine[:3, 3])} mm, the study's {_xyz(a[:3, 3])} mm "
            f"(off by {_xyz(offset, '{:.2f}')} voxels)"
        )
    return diffs


def place_crop(lm: LabelMap, affine: np.ndarray, shape: tuple[int, ...]) -> LabelMap | None:
    """A cropped label map padded onto a grid with the same spacing and orientation, by its origin.

    Returns None when spacing or orientation differ (the full check then
    names them). Raises when labelled voxels would fall outside the grid.
    """
    shape = tuple(int(n) for n in shape)
    a = np.asarray(affine, float)
    axes = [d for d in geometry_differences(lm, a, shape) if d.startswith(("spacing", "orientation"))]
    if axes:
        return None
    start = np.round(np.linalg.solve(a[:3, :3], lm.affine[:3, 3] - a[:3, 3])).astype(int)[::-1]  # (k, row, col)
    stop = start + np.array(lm.shape)
    lo, hi = np.maximum(start, 0), np.minimum(stop, shape)
    out = np.zeros((lm.layers.shape[0], *shape), lm.layers.dtype)
    inside = tuple(slice(int(a0 - s0), int(b0 - s0)) for a0, b0, s0 in zip(lo, hi, start))
    kept = int(np.count_nonzero(lm.layers[(slice(None), *inside)])) if np.all(hi > lo) else 0
    lost = int(np.count_nonzero(lm.layers)) - kept
    if lost:
        raise MuscleBenchError(
            f"{lm.source}: {lost} labelled voxels lie outside the study's grid "
            f"(the label map starts at voxel {_xyz(start[::-1], '{:d}')} of the study, which has "
            f"{_xyz(shape[::-1], '{:d}')})"
        )
    if np.all(hi > lo):
        out[(slice(None), *(slice(int(l0), int(h0)) for l0, h0 in zip(lo, hi)))] = lm.layers[(slice(None), *inside)]
    return LabelMap(out, a, lm.segments, lm.source, lm.unknown)


def _xyz(values, fmt: str = "{:.4g}") -> str:
    return " x ".join(fmt.format(int(v)) if "d" in fmt else fmt.format(float(v) + 0.0) for v in values)


def resample_labels(lm: LabelMap, affine: np.ndarray, shape: tuple[int, ...]) -> LabelMap:
    """The label map on another grid, nearest voxel (labels never blend)."""
    from scipy.ndimage import affine_transform

    a = _check_affine(affine, "study")
    shape = tuple(int(n) for n in shape)
    to_source = np.linalg.solve(lm.affine, a)  # study ijk -> label ijk
    out = np.empty((lm.layers.shape[0], *shape), lm.layers.dtype)
    for i, layer in enumerate(lm.layers):
        moved = affine_transform(
            layer.transpose(2, 1, 0),
            to_source[:3, :3],
            offset=to_source[:3, 3],
            output_shape=shape[::-1],
            order=0,
            mode="constant",
            cval=0,
        )
        out[i] = moved.transpose(2, 1, 0)
    return LabelMap(out, a, lm.segments, lm.source, lm.unknown)


def fit_to_grid(
    lm: LabelMap, affine: np.ndarray, shape: tuple[int, ...], *, resample: bool = False
) -> tuple[LabelMap, list[str]]:
    """The label map on a study's grid: reoriented losslessly, then checked, or resampled when asked.

    Returns the label map on the grid and the differences resampling removed
    (empty when none was needed).

    Raises
    ------
    MuscleBenchError
        When the grids differ beyond half a voxel and ``resample`` is False,
        naming every difference.
    """
    oriented = reorient_labels(lm, io_study_orientation(affine))
    if oriented.cropped:
        placed = place_crop(oriented, affine, shape)
        if placed is not None:
            return placed, []
    diffs = geometry_differences(oriented, affine, shape)
    if not diffs:
        return LabelMap(oriented.layers, np.asarray(affine, float), lm.segments, lm.source, lm.unknown), []
    if not resample:
        raise MuscleBenchError(
            f"{lm.source}: the label map's geometry differs from the study's: {'; '.join(diffs)} "
            "(resample it onto the study's grid with --resample)"
        )
    return resample_labels(lm, affine, shape), diffs


def io_study_orientation(affine: np.ndarray) -> np.ndarray:
    """The nibabel orientation of a grid's index axes."""
    from nibabel.orientations import io_orientation

    return io_orientation(np.asarray(affine, float))

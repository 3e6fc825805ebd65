"""From a muscle's mask stack to the binary volume its surface is built on.

The outlines of one muscle, rasterised onto the study's image grid (holes
kept), arrive as a ``(K, H, W)`` bool stack together with the study's affine
(column-vector convention, mapping ``[col, row, k, 1]`` to world mm). This
module checks that stack, crops it to the muscle with a margin of empty voxels
(so every surface built on it is closed) and, optionally, inserts
intermediate slices by shape-based interpolation of signed distance fields:
with slices 4 mm apart, marching cubes otherwise leaves the ridges the thesis
(section 2.2.6) had to smooth away.

The signed distance fields are in :mod:`pipeline.surface.fields` and the end
caps in :mod:`pipeline.surface.caps`; their public names are importable from
here too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.surface.caps import (
    END_CAPS,
    TAPER_END_RANGE,
    TAPER_EXPONENT_RANGE,
    EndTaper,
    cap_field,
    closing_point,
    end_taper,
    end_tapers,
    section_gauge,
    taper_slope,
)
from pipeline.surface.fields import (
    BETWEEN_SLICES,
    far_field_value,
    interpolate_slices,
    refine_slice_fields,
    signed_distance_slices,
    slice_distance_volume,
    sub_slices,
)

__all__ = [
    "BETWEEN_SLICES",
    "END_CAPS",
    "TAPER_END_RANGE",
    "TAPER_EXPONENT_RANGE",
    "EndTaper",
    "MuscleVolume",
    "VolumeParams",
    "cap_field",
    "check_affine",
    "check_mask_stack",
    "closing_point",
    "crop_mask_stack",
    "end_taper",
    "end_tapers",
    "far_field_value",
    "interpolate_slices",
    "refine_slice_fields",
    "section_gauge",
    "signed_distance_slices",
    "slice_distance_volume",
    "sub_slices",
    "taper_slope",
]


@dataclass(frozen=True)
class VolumeParams:
    """Options of :func:`crop_mask_stack`.

    Attributes
    ----------
    margin : int
        Empty voxels kept around the muscle on every side (at least 1, so the
        surface is closed).
    interpolation : int
        Slices per original slice spacing after shape-based interpolation;
        1 keeps the original slices. Must be odd, so that the end caps stay
        half a slice spacing beyond the last outlines, where marching cubes
        puts them on the original slices (the volume estimate is unchanged).
    """

    margin: int = 2
    interpolation: int = 1

    def __post_init__(self) -> None:
        if not isinstance(self.margin, (int, np.integer)) or self.margin < 1:
            raise MuscleBenchError(f"volume margin must be an integer >= 1 voxel, got {self.margin!r}")
        if (
            not isinstance(self.interpolation, (int, np.integer))
            or self.interpolation < 1
            or self.interpolation % 2 == 0
        ):
            raise MuscleBenchError(
                f"interpolation must be an odd integer >= 1 (slices per slice spacing), got {self.interpolation!r}"
            )


@dataclass(frozen=True)
class MuscleVolume:
    """A muscle's binary volume, cropped, with its own affine.

    Attributes
    ----------
    mask : (K, H, W) ndarray of bool
        Inside the muscle; every face of the box is empty.
    affine : (4, 4) ndarray
        Maps ``[col, row, k, 1]`` of ``mask`` to world mm.
    offset : (3,) tuple of int
        ``(k, row, col)`` of ``mask[0, 0, 0]`` in the source stack (may be
        negative where the box was padded past the source's border; ``k`` is
        fractional-free only when ``interpolation`` is 1, else it is the
        source slice of the first original slice times ``interpolation``).
    warnings : tuple of str
        What was accepted but deserves the user's attention (a muscle cut by
        the border of the images).
    """

    mask: np.ndarray
    affine: np.ndarray
    offset: tuple[int, int, int]
    warnings: tuple[str, ...] = field(default=())

    @property
    def voxel_mm(self) -> np.ndarray:
        """The voxel's edge lengths ``(col, row, k)`` in mm."""
        return np.linalg.norm(self.affine[:3, :3], axis=0)

    @property
    def voxel_volume_mm3(self) -> float:
        """The volume of one voxel in mm^3."""
        return float(abs(np.linalg.det(self.affine[:3, :3])))


def check_affine(affine: np.ndarray) -> np.ndarray:
    """Return ``affine`` as a float (4, 4) array, or raise naming what is wrong."""
    a = np.asarray(affine, dtype=float)
    if a.shape != (4, 4):
        raise MuscleBenchError(f"affine must be a 4x4 matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise MuscleBenchError("affine holds NaN or infinity")
    if not np.allclose(a[3], [0.0, 0.0, 0.0, 1.0]):
        raise MuscleBenchError(f"affine's last row must be 0 0 0 1, got {a[3].tolist()}")
    if abs(np.linalg.det(a[:3, :3])) < 1e-12:
        raise MuscleBenchError("affine is singular: a voxel would have no volume")
    return a


def check_mask_stack(
    mask_stack: np.ndarray, *, origin: tuple[int, int, int] = (0, 0, 0), full_shape: tuple[int, ...] | None = None
) -> tuple[np.ndarray, list[str]]:
    """Check a muscle's mask stack before a surface is built on it.

    Parameters
    ----------
    mask_stack : (K, H, W) array_like of bool
        Inside the muscle, slice by slice.
    origin : (3,) tuple of int, keyword-only
        ``(k, row, col)`` of ``mask_stack[0, 0, 0]`` in the study's stack when
        ``mask_stack`` is a box of it (:meth:`pipeline.outline.masks.MaskSource.muscle_box`).
    full_shape : (3,) tuple of int, keyword-only
        The study's stack shape (default: the box is the whole stack); only
        the box's faces on the stack's border count as the border.

    Returns
    -------
    mask : (K, H, W) ndarray of bool
    warnings : list of str
        A muscle touching the border of the images (it is closed there, but
        probably continues outside them).

    Raises
    ------
    MuscleBenchError
        No outlines at all, an outline on one slice only, slices with no
        outline between outlined ones, or outlines on neighbouring slices that
        do not overlap (the surface would fall apart).
    """
    mask = np.asarray(mask_stack)
    if mask.ndim != 3:
        raise MuscleBenchError(f"mask stack must be (slices, rows, cols), got shape {mask.shape}")
    mask = mask.astype(bool, copy=False)
    if mask.size == 0:
        raise MuscleBenchError("no outlines: the muscle has no pixel on any slice")
    per_slice = np.asarray(mask.reshape(mask.shape[0], -1).any(axis=1))
    outlined = np.flatnonzero(per_slice)
    if outlined.size == 0:
        raise MuscleBenchError("no outlines: the muscle has no pixel on any slice")
    if outlined.size == 1:
        raise MuscleBenchError(
            f"only slice {outlined[0]} has an outline: a surface needs outlines on at least two neighbouring slices"
        )
    first, last = int(outlined[0]), int(outlined[-1])
    missing = np.flatnonzero(~per_slice[first : last + 1]) + first
    if missing.size:
        shown = ", ".join(str(k) for k in missing[:10]) + (" ..." if missing.size > 10 else "")
        raise MuscleBenchError(
            f"slices {shown} have no outline between slices {first} and {last}: outline them or interpolate first"
        )
    # slice pair by slice pair into one buffer: the whole stack's AND at once
    # would first-touch as much memory as the stack (half a second at 150 MB)
    both = np.empty(mask.shape[1:], dtype=bool)
    overlap = np.array([np.logical_and(mask[k], mask[k + 1], out=both).any() for k in range(first, last)], dtype=bool)
    apart = np.flatnonzero(~overlap) + first
    if apart.size:
        pairs = ", ".join(f"{k} and {k + 1}" for k in apart[:5]) + (" ..." if apart.size > 5 else "")
        raise MuscleBenchError(f"the outlines on slices {pairs} do not overlap: the surface would fall apart there")
    warnings = []
    full = tuple(mask.shape) if full_shape is None else tuple(int(v) for v in full_shape)
    at_start = [int(o) == 0 for o in origin]
    at_end = [int(o) + n == f for o, n, f in zip(origin, mask.shape, full)]
    edges = {
        "first slice": (at_start[0], mask[0]),
        "last slice": (at_end[0], mask[-1]),
        "top row": (at_start[1], mask[:, 0, :]),
        "bottom row": (at_end[1], mask[:, -1, :]),
        "left column": (at_start[2], mask[:, :, 0]),
        "right column": (at_end[2], mask[:, :, -1]),
    }
    touched = [name for name, (border, face) in edges.items() if border and face.any()]
    if touched:
        warnings.append(
            "the muscle touches the border of the images (" + ", ".join(touched) + "): "
            "its surface is closed there but it probably continues outside the study"
        )
    return mask, warnings


def crop_mask_stack(
    mask_stack: np.ndarray,
    affine: np.ndarray,
    *,
    params: VolumeParams = VolumeParams(),
    origin: tuple[int, int, int] = (0, 0, 0),
    full_shape: tuple[int, ...] | None = None,
) -> MuscleVolume:
    """Crop a muscle's mask stack to its bounding box plus a margin.

    Parameters
    ----------
    mask_stack : (K, H, W) array_like of bool
        The muscle's voxels on the study grid (see :func:`check_mask_stack`).
    affine : (4, 4) array_like
        The study's affine, ``[col, row, k, 1]`` to world mm.
    params : VolumeParams
        Margin and shape-based interpolation.
    origin, full_shape : keyword-only
        Where ``mask_stack`` lies in the study's stack when it is a box of it
        (see :func:`check_mask_stack`); the offset returned is in the study.

    Returns
    -------
    MuscleVolume
        Empty on every face, with the affine of the cropped (and interpolated)
        grid; the world positions of the kept voxels do not change.
    """
    a = check_affine(affine)
    mask, warnings = check_mask_stack(mask_stack, origin=origin, full_shape=full_shape)
    nz = [np.flatnonzero(mask.any(axis=axes)) for axes in ((1, 2), (0, 2), (0, 1))]
    lo = np.array([idx[0] for idx in nz]) - params.margin
    hi = np.array([idx[-1] for idx in nz]) + params.margin + 1
    src_lo = np.maximum(lo, 0)
    src_hi = np.minimum(hi, mask.shape)
    box = mask[src_lo[0] : src_hi[0], src_lo[1] : src_hi[1], src_lo[2] : src_hi[2]]
    pad = [(int(s - low), int(h - e)) for low, s, e, h in zip(lo, src_lo, src_hi, hi)]
    if any(p != (0, 0) for p in pad):
        box = np.pad(box, pad)
    else:
        box = box.copy()
    lo = lo + np.asarray(origin, int)
    shift = np.eye(4)
    shift[:3, 3] = lo[::-1]
    cropped = a @ shift
    if params.interpolation > 1:
        box, cropped = interpolate_slices(box, cropped, factor=params.interpolation)
    return MuscleVolume(mask=box, affine=cropped, offset=(int(lo[0]), int(lo[1]), int(lo[2])), warnings=tuple(warnings))

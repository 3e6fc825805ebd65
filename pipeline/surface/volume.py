"""From a muscle's mask stack to the binary volume its surface is built on.

The outlines of one muscle, rasterised onto the study's image grid (holes
kept), arrive as a ``(K, H, W)`` bool stack together with the study's affine
(column-vector convention, mapping ``[col, row, k, 1]`` to world mm). This
module checks that stack, crops it to the muscle with a margin of empty voxels
(so every surface built on it is closed) and, optionally, inserts
intermediate slices by shape-based interpolation of signed distance fields:
with slices 4 mm apart, marching cubes otherwise leaves the ridges the thesis
(section 2.2.6) had to smooth away.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from pipeline.errors import MuscleBenchError
from pipeline.geometry import cardinal_weights, signed_distance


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


def signed_distance_slices(mask: np.ndarray, *, pixel_mm: tuple[float, float] = (1.0, 1.0)) -> np.ndarray:
    """In-plane signed distance of every slice, positive inside, in mm.

    Parameters
    ----------
    mask : (K, H, W) ndarray of bool
    pixel_mm : (row, col) tuple of float
        The pixel's size along rows and columns.

    Returns
    -------
    (K, H, W) ndarray of float32
        ``d_in - d_out``: inside pixels hold their distance to the nearest
        outside pixel, outside pixels minus their distance to the nearest
        inside one, so the outline is the zero level. An empty slice holds
        ``-inf``.
    """
    out = np.full(mask.shape, -np.inf, dtype=np.float32)
    for k in np.flatnonzero(mask.reshape(mask.shape[0], -1).any(axis=1)):
        out[k] = -signed_distance(mask[k], sampling=pixel_mm)
    return out


def interpolate_slices(mask: np.ndarray, affine: np.ndarray, *, factor: int) -> tuple[np.ndarray, np.ndarray]:
    """Shape-based interpolation: ``factor - 1`` new slices between each pair.

    Each outlined slice becomes a signed distance field; the fields of two
    neighbouring slices are blended linearly and the new slice is where the
    blend is positive, so the cross-section morphs smoothly instead of
    stepping. Original slices are reproduced exactly. Beyond the first and the
    last outlined slice, the end outline is repeated for ``(factor - 1) / 2``
    new slices, which puts the end caps half a slice spacing out, where
    marching cubes on the original slices puts them.

    Parameters
    ----------
    mask : (K, H, W) ndarray of bool
        A cropped volume (empty first and last slices).
    affine : (4, 4) ndarray
        Its affine.
    factor : int
        Odd number of slices per original slice spacing.

    Returns
    -------
    mask : ((K - 1) * factor + 1, H, W) ndarray of bool
    affine : (4, 4) ndarray
        The affine of the finer grid (its k column divided by ``factor``).
    """
    if factor < 1 or factor % 2 == 0:
        raise MuscleBenchError(f"interpolation factor must be odd and >= 1, got {factor}")
    fine_affine = np.array(affine, dtype=float)
    if factor == 1:
        return mask.copy(), fine_affine
    fine_affine[:3, 2] /= factor
    pixel = tuple(np.linalg.norm(np.asarray(affine, float)[:3, :2], axis=0)[::-1])
    sdf = signed_distance_slices(mask, pixel_mm=pixel)
    k = mask.shape[0]
    fine = np.zeros(((k - 1) * factor + 1, *mask.shape[1:]), dtype=bool)
    fine[::factor] = mask
    t = (np.arange(1, factor, dtype=np.float32) / factor)[:, None, None]
    half = (factor - 1) // 2
    for s in range(k - 1):
        a, b = sdf[s], sdf[s + 1]
        start = s * factor + 1
        a_full, b_full = np.isfinite(a).all(), np.isfinite(b).all()
        if a_full and b_full:
            fine[start : start + factor - 1] = ((1.0 - t) * a + t * b) > 0.0
        elif a_full:
            fine[start : start + half] = mask[s]
        elif b_full:
            fine[start + factor - 1 - half : start + factor - 1] = mask[s + 1]
    return fine, fine_affine


#: The end caps :func:`slice_distance_volume` can put beyond the last outlines.
END_CAPS = ("taper", "dome")

#: Bounds of a fitted end taper: where the muscle closes, in slice spacings
#: beyond the last outline (strictly inside the empty slice, so the surface
#: stays closed), and the exponent of its profile (0.25: nearly flat, 1: a
#: cone, 1.5: a cusp).
TAPER_END_RANGE = (0.05, 0.95)
TAPER_EXPONENT_RANGE = (0.25, 1.5)


def end_taper(radii: tuple[float, float, float]) -> tuple[float, float] | None:
    """Where a muscle closes beyond its last slice, from its last three cross-sections.

    The cross-section's equivalent radius is taken as a power of the
    distance to the end, ``rho(z) = c (z_end - z)**p`` (a cone for p = 1, a
    round end for p = 1/2, blunter below), the three slices one spacing
    apart: the ratio of the logarithmic steps fixes the end, then either
    step the exponent.

    Parameters
    ----------
    radii : tuple of float
        Equivalent radii (``sqrt(area / pi)``) of the last, the second last
        and the third last outlined cross-sections.

    Returns
    -------
    (end, exponent) or None
        ``end`` in slice spacings beyond the last slice and the exponent;
        None when the cross-sections do not shrink towards the end over the
        three slices (a muscle cut off, or swelling there), or when the fit
        puts the end outside :data:`TAPER_END_RANGE` or the exponent above
        :data:`TAPER_EXPONENT_RANGE` (the three slices do not follow a
        power-law end). An exponent below the range (the belly's own curve
        flattens the third section, as at the deltoid's blunt top) is
        clamped to the range's bluntest and the end refitted to the last two
        sections, unless that end falls outside the range too.
    """
    last, second, third = (float(r) for r in radii)
    if not (0.0 < last < second < third):
        return None
    lo, hi = TAPER_END_RANGE
    steps = np.log(second / last) / np.log(third / second)

    def step_ratio(h: float) -> float:
        return float(np.log1p(1.0 / h) / np.log1p(1.0 / (h + 1.0)))

    # step_ratio falls from infinity towards 1 as the end moves out: bisect
    if not step_ratio(hi) < steps < step_ratio(lo):
        return None
    a, b = lo, hi
    for _ in range(40):
        mid = 0.5 * (a + b)
        a, b = (mid, b) if step_ratio(mid) > steps else (a, mid)
    end = 0.5 * (a + b)
    exponent = float(np.log(second / last) / np.log1p(1.0 / end))
    if exponent < TAPER_EXPONENT_RANGE[0]:
        # blunter than the model's bluntest end: the belly's curve flattens
        # the third section; the bluntest end through the last two instead
        exponent = TAPER_EXPONENT_RANGE[0]
        end = float(1.0 / np.expm1(np.log(second / last) / exponent))
        if not lo <= end <= hi:
            return None
    if exponent > TAPER_EXPONENT_RANGE[1]:
        return None
    return end, exponent


def closing_point(last: np.ndarray, second: np.ndarray, ratio: float) -> tuple[float, float]:
    """Where a muscle's cross-sections close beyond its last one, ``(row, col)``.

    The taper model shrinks the last cross-section ``S`` by a factor ``k``
    towards a fixed point ``c``, so the sections' centroids run along the
    line ``c + k (centroid(S) - c)``: the second last, ``ratio`` times the
    last one's size, puts ``c`` where that line reaches ``k = 0``. A
    muscle whose end leans (a crescent closing against one wall, a
    tapering belly drifting sideways) closes off its last centroid. The
    point is kept within the last section's equivalent radius of its
    centroid, since two nearly equal sections give a line but no scale.

    Parameters
    ----------
    last, second : (H, W) ndarray of bool
        The last and the second last outlined cross-sections, on one grid.
    ratio : float
        The second section's equivalent radius over the last one's (> 1).

    Returns
    -------
    (float, float)
        Pixel coordinates on that grid (may lie outside the last section).
    """
    a = np.array(ndimage.center_of_mass(last))
    b = np.array(ndimage.center_of_mass(second))
    if not ratio > 1.0 or not np.all(np.isfinite(a)) or not np.all(np.isfinite(b)):
        return float(a[0]), float(a[1])
    c = (b - ratio * a) / (1.0 - ratio)
    reach = float(np.sqrt(np.count_nonzero(last) / np.pi))
    step = np.hypot(*(c - a))
    if step > reach:
        c = a + (c - a) * (reach / step)
    return float(c[0]), float(c[1])


def section_gauge(signed: np.ndarray, centre: tuple[float, float], *, pixel_mm: float) -> np.ndarray:
    """Each inside pixel's place between ``centre`` (0) and the outline (1) along its ray.

    The scale ``k`` at which the section shrunk by ``k`` towards ``centre``
    still holds the pixel: its distance from the centre over the farthest
    reach of the section along the same direction. The reach is the largest
    ``rho + d`` (distance from the centre plus distance to the outline) in
    each narrow sector, read between sectors and never less than the
    pixel's own ``rho + d``, so the gauge stays below 1 inside and equals
    ``1 - d / R`` on a disc about its centre. A centre outside the section
    works too: a ray's farthest crossing is the one scaling moves.

    Parameters
    ----------
    signed : (H, W) ndarray of float32
        The section's signed distance, mm, positive inside.
    centre : (float, float)
        ``(row, col)`` in pixels.
    pixel_mm : float
        The pixel's edge, mm.

    Returns
    -------
    (N,) ndarray of float
        The gauge of the pixels ``signed > 0``, in ``np.nonzero`` order.
    """
    rows, cols = np.nonzero(signed > 0)
    d = signed[rows, cols].astype(float)
    dy, dx = (rows - centre[0]) * pixel_mm, (cols - centre[1]) * pixel_mm
    rho = np.hypot(dx, dy)
    theta = np.arctan2(dy, dx)
    reach_px = (rho + d).max() / pixel_mm
    bins = int(np.clip(np.ceil(2 * np.pi * reach_px / 1.5), 32, 4096))
    index = np.floor((theta + np.pi) / (2 * np.pi) * bins).astype(np.intp) % bins
    reach = np.zeros(bins)
    np.maximum.at(reach, index, rho + d)
    centres = (np.arange(bins) + 0.5) * (2 * np.pi / bins) - np.pi
    along = np.maximum(np.interp(theta, centres, reach, period=2 * np.pi), rho + d)
    return rho / along


def cap_field(
    signed_last: np.ndarray,
    *,
    taper: tuple[float, float] | None,
    centre: tuple[float, float] | None = None,
    pixel_mm: float = 1.0,
) -> np.ndarray:
    """The field of the empty slice beyond a last outline: where the end cap closes.

    Flying edges interpolates the field linearly between the last slice
    (value ``d``) and this one (value ``F``), so the surface crosses at the
    fraction ``d / (d - F)`` of the spacing; ``F`` is chosen per pixel to
    put that crossing where the end model puts it. The taper model shrinks
    the last cross-section towards ``centre`` by the factor
    ``(1 - h / end)**p`` at the height ``h`` (in spacings) beyond the last
    slice, so a pixel at gauge ``q`` (:func:`section_gauge`) is crossed at
    ``h = end (1 - q**(1/p))``: the cap closes at the centre, ``end``
    spacings out, and meets the last slice at its outline with the
    taper's slope. The dome (no taper known) rises to two thirds of a
    spacing at the thickest point. Outside the last outline the field
    stays negative.

    Parameters
    ----------
    signed_last : (H, W) ndarray of float32
        The last outlined slice's signed distance (positive inside), mm.
    taper : (end, exponent) or None
        From :func:`end_taper`; None for the dome.
    centre : (float, float) or None
        ``(row, col)`` pixel where the sections close
        (:func:`closing_point`); None for the last section's centroid.
    pixel_mm : float
        The pixel's edge, mm (the unit of ``signed_last``).

    Returns
    -------
    (H, W) ndarray of float32
        Negative everywhere.
    """
    d = np.asarray(signed_last, dtype=np.float32)
    peak = float(d.max())
    if peak <= 0:
        return np.minimum(d, 0.0) - np.float32(0.5)
    if taper is None:
        return np.minimum(d, 0.0) - np.float32(0.5 * peak)
    end, exponent = taper
    inside = d > 0
    if centre is None:
        cy, cx = ndimage.center_of_mass(inside)
        centre = (float(cy), float(cx))
    gauge = section_gauge(d, centre, pixel_mm=pixel_mm)
    rim = np.float32(exponent * peak / end)
    out = np.minimum(d, 0.0) - rim
    # the gauge is below 1 - d / R inside, so d / crossing stays below
    # max(1, p) R / end however near the rim
    crossing = end * (1.0 - np.power(gauge, 1.0 / exponent))
    out[inside] = (d[inside] * (1.0 - 1.0 / np.maximum(crossing, 1e-9))).astype(np.float32)
    return out


def _last_radii(areas: np.ndarray, cap: int, last: int) -> tuple[float, float, float] | None:
    """Equivalent radii of the three outlined slices inward of ``cap`` (None if fewer)."""
    step = last - cap
    idx = [last, last + step, last + 2 * step]
    if not all(0 <= i < areas.size and areas[i] > 0 for i in idx):
        return None
    r0, r1, r2 = (float(np.sqrt(areas[i] / np.pi)) for i in idx)
    return r0, r1, r2


@dataclass(frozen=True)
class EndTaper:
    """How a muscle closes beyond one of its last outlined slices.

    Attributes
    ----------
    cap, last : int
        The empty slice the cap is drawn on and the outlined slice next to it.
    end, exponent : float
        From :func:`end_taper`: where it closes, in slice spacings beyond
        ``last``, and the power of its profile.
    centre : (float, float)
        ``(row, col)`` pixel where the cross-sections close (:func:`closing_point`).
    """

    cap: int
    last: int
    end: float
    exponent: float
    centre: tuple[float, float]


def end_tapers(mask: np.ndarray) -> dict[tuple[int, int], EndTaper]:
    """The end tapers of a cropped mask stack, keyed by ``(cap, last)``.

    One for every empty slice next to an outlined one whose three outlined
    neighbours on that side shrink towards it as a power-law end does
    (:func:`end_taper`); the other ends get the dome.
    """
    k = mask.shape[0]
    areas = np.count_nonzero(mask.reshape(k, -1), axis=1)
    tapers: dict[tuple[int, int], EndTaper] = {}
    for cap in np.flatnonzero(areas == 0).tolist():
        for last in (cap - 1, cap + 1):
            radii = _last_radii(areas, cap, last)
            if radii is None:
                continue
            fitted = end_taper(radii)
            if fitted is None:
                continue
            centre = closing_point(mask[last], mask[2 * last - cap], radii[1] / radii[0])
            tapers[int(cap), int(last)] = EndTaper(int(cap), int(last), fitted[0], fitted[1], centre)
    return tapers


def taper_slope(last_field: np.ndarray, taper: EndTaper, *, pixel_mm: float, valid_above: float) -> np.ndarray:
    """How fast the last slice's field grows per spacing inward, by the taper model.

    The sections are the last one scaled by ``k(h) = (1 - h / end)**p``
    towards the closing point ``c``, and a scaled section's distance field
    is ``k D((x - c) / k)``, so one spacing inward of the last slice the
    field grows at ``(p / end) (D - (x - c) . grad D)``: at the rim, the
    outline's own outward speed. :func:`refine_slice_fields` gives the last
    gap this tangent at the last slice, so the surface runs on from the cap
    into the last gap without a crease, bulging as the end's profile does.

    Parameters
    ----------
    last_field : (H, W) ndarray of float32
        The last outlined slice's field (mm, positive inside).
    taper : EndTaper
        Its end.
    pixel_mm : float
        The pixel's edge, mm.
    valid_above : float
        Values at or below it are fillers, not distances.

    Returns
    -------
    (H, W) ndarray of float32
        mm per spacing; NaN where the field or a neighbour is a filler.
    """
    d = np.asarray(last_field, dtype=np.float32)
    grad_rows, grad_cols = np.gradient(d, pixel_mm)
    rows = (np.arange(d.shape[0], dtype=np.float32) - np.float32(taper.centre[0])) * np.float32(pixel_mm)
    cols = (np.arange(d.shape[1], dtype=np.float32) - np.float32(taper.centre[1])) * np.float32(pixel_mm)
    slope = d - rows[:, None] * grad_rows - cols[None, :] * grad_cols
    slope *= np.float32(taper.exponent / taper.end)
    valid = ndimage.minimum_filter(d, size=3, mode="nearest") > valid_above
    return np.where(valid, slope, np.float32(np.nan)).astype(np.float32)


def slice_distance_volume(
    mask: np.ndarray,
    *,
    pixel_mm: float,
    blur_px: float = 0.6,
    end_cap: str = "taper",
    tapers: dict[tuple[int, int], EndTaper] | None = None,
) -> np.ndarray:
    """Each slice's in-plane signed distance, the field shape-based surfaces contour.

    Contouring this field at 0 (flying edges interpolates it linearly between
    slices) is shape-based interpolation done by the contouring itself: the
    surface between two slices morphs from one outline to the next instead of
    stepping half-way, with no slice inserted (:func:`refine_slice_fields`
    inserts cubic sub-slices into this field where the slices are far apart). A Gaussian of ``blur_px``
    pixels in the plane rounds the pixel staircase of the outlines (the
    distance is nearly linear across the outline, so the blur hardly moves
    it). An empty slice next to an outlined one holds the end cap's field
    (:func:`cap_field`), where marching cubes puts a flat cap half a spacing
    out: ``"taper"`` continues the shrinking of the last three
    cross-sections (:func:`end_taper`) to where it closes, towards the
    point their centroids head for (:func:`closing_point`), and falls back
    to ``"dome"`` where they do not shrink; ``"dome"`` rises to two thirds
    of a slice spacing at the thickest point of the last cross-section and
    meets the slice at its rim (linear interpolation between slices
    slightly underestimates bulging muscles, as the trapezoid rule does).

    Parameters
    ----------
    mask : (K, H, W) ndarray of bool
        A cropped volume (see :func:`crop_mask_stack`: empty on every face).
    pixel_mm : float
        The (square) pixel's edge in mm.
    blur_px : float
        In-plane Gaussian sigma in pixels; 0 for none.
    end_cap : str
        ``"taper"`` or ``"dome"`` (see above).
    tapers : dict or None
        :func:`end_tapers` of ``mask``, when the caller has them already.

    Returns
    -------
    (K, H, W) ndarray of float32
        Positive inside, in mm; slices farther than one from any outline hold
        a large negative value.
    """
    import cv2

    if not np.isfinite(pixel_mm) or pixel_mm <= 0:
        raise MuscleBenchError(f"pixel size must be a positive number of mm, got {pixel_mm}")
    if end_cap not in END_CAPS:
        raise MuscleBenchError(f"end cap must be one of {', '.join(END_CAPS)}, got {end_cap!r}")
    k, h, w = mask.shape
    rows_in = np.asarray(mask.any(axis=2))
    cols_in = np.asarray(mask.any(axis=1))
    outlined = np.asarray(rows_in.any(axis=1))
    if end_cap != "taper":
        tapers = {}
    elif tapers is None:
        tapers = end_tapers(mask)

    def end_of(s: int, t: int, signed_t: np.ndarray, rs: slice, cs: slice) -> np.ndarray:
        """The cap field on slice ``s`` beyond the outlined ``t`` (``signed_t`` its box)."""
        taper = tapers.get((int(s), int(t)))
        if taper is None:
            return cap_field(signed_t, taper=None)
        centre = (taper.centre[0] - rs.start, taper.centre[1] - cs.start)
        return cap_field(signed_t, taper=(taper.end, taper.exponent), centre=centre, pixel_mm=pixel_mm)

    far = far_field_value(mask.shape, pixel_mm)
    # the field is written plane by plane on the threads (the first touch of
    # a large field costs most of a second on one core)
    field = np.empty(mask.shape, dtype=np.float32)
    # Only the box of a slice's and its neighbours' outlines, plus the blur's
    # reach, can hold a crossing of the level between slices; outside it the
    # field stays ``far`` and the transforms run on a fraction of the grid.
    margin = int(np.ceil(4.0 * blur_px)) + 2
    rows_near = _with_neighbours(rows_in)
    cols_near = _with_neighbours(cols_in)

    def box(s: int) -> tuple[slice, slice]:
        r, c = np.flatnonzero(rows_near[s]), np.flatnonzero(cols_near[s])
        return (
            slice(max(r[0] - margin, 0), min(r[-1] + margin + 1, h)),
            slice(max(c[0] - margin, 0), min(c[-1] + margin + 1, w)),
        )

    def distance(binary: np.ndarray) -> np.ndarray:
        return cv2.distanceTransform(binary.view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)

    _slice_fields(field, mask, outlined, box, distance, end_of, pixel_mm=pixel_mm, blur_px=blur_px, far=float(far))
    return field


def far_field_value(shape: tuple[int, ...], pixel_mm: float) -> np.float32:
    """The filler :func:`slice_distance_volume` puts far from any outline.

    A thousand times the slice's larger side: below any distance or end
    cap value of the field, so half of it separates fillers from distances.
    """
    return -1e3 * np.float32(max(shape[-2:]) * pixel_mm)


def _slice_fields(
    field: np.ndarray,
    mask: np.ndarray,
    outlined: np.ndarray,
    box: Callable[[int], tuple[slice, slice]],
    distance: Callable[[np.ndarray], np.ndarray],
    end_of: Callable[[int, int, np.ndarray, slice, slice], np.ndarray],
    *,
    pixel_mm: float,
    blur_px: float,
    far: float,
) -> None:
    """:func:`slice_distance_volume`'s slices, on threads.

    The same arithmetic slice by slice, each slice blurred as soon as it is
    made; every slice writes only its own plane of ``field`` (``far`` outside
    its box: ``field`` arrives uninitialised) and OpenCV and numpy's fill
    release the GIL, so on 2 cores a whole muscle's field takes half the
    time. An end cap recomputes its neighbour's unblurred field (two
    transforms on each of the two end slices). ``end_of(cap, last, signed,
    rows, cols)`` is the cap slice's field in the box beyond the outlined
    slice ``last``, whose signed distance there is ``signed``.
    """
    import cv2

    k = mask.shape[0]

    def blurred(values: np.ndarray) -> np.ndarray:
        if blur_px <= 0:
            return values
        return cv2.GaussianBlur(values, (0, 0), blur_px, borderType=cv2.BORDER_REPLICATE)

    def signed_in(s: int, rs: slice, cs: slice) -> np.ndarray:
        inside = np.ascontiguousarray(mask[s, rs, cs])
        signed = distance(inside)
        signed -= distance(~inside)
        signed *= pixel_mm
        return signed

    def outlined_slice(s: int) -> None:
        field[s] = far
        rs, cs = box(s)
        field[s, rs, cs] = blurred(signed_in(s, rs, cs))

    def other_slice(s: int) -> None:
        field[s] = far
        near = [t for t in (s - 1, s + 1) if 0 <= t < k and outlined[t]]
        if near:
            rs, cs = box(s)
            cap = np.maximum.reduce([end_of(s, t, signed_in(t, rs, cs), rs, cs) for t in near])
            field[s, rs, cs] = blurred(cap)

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        list(pool.map(outlined_slice, np.flatnonzero(outlined)))
        list(pool.map(other_slice, np.flatnonzero(~outlined)))


def _with_neighbours(occupied: np.ndarray) -> np.ndarray:
    """Each slice's ``(K, N)`` occupancy or'ed with its two neighbours'."""
    out = occupied.copy()
    out[1:] |= occupied[:-1]
    out[:-1] |= occupied[1:]
    return out


#: How the shape-based field is interpolated between slices (see
#: :func:`refine_slice_fields`).
BETWEEN_SLICES = ("cubic", "linear")


def sub_slices(*, spacing_mm: float, pixel_mm: float, min_px: float = 3.0) -> int:
    """Sub-intervals per slice spacing for :func:`refine_slice_fields`.

    As many as keep each sub-interval at least ``min_px`` pixels thick, so
    only slices ``2 min_px`` or more pixels apart get their gaps subdivided
    (with 3 pixels: 4 mm slices at 0.66 mm pixels in two, 1 mm slices at
    0.33 mm pixels not at all). Thinner sub-slices add triangles without
    adding accuracy: on the phantom's muscles the low meshes of halves are
    nearer the truth than those of thirds or quarters.

    Parameters
    ----------
    spacing_mm, pixel_mm : float
        The slice spacing and the in-plane pixel, mm.
    min_px : float
        Thinnest sub-interval, in pixels.

    Returns
    -------
    int
        At least 1.
    """
    if not (np.isfinite(spacing_mm) and spacing_mm > 0 and np.isfinite(pixel_mm) and pixel_mm > 0):
        raise MuscleBenchError(f"slice spacing and pixel must be positive mm, got {spacing_mm} and {pixel_mm}")
    if not np.isfinite(min_px) or min_px <= 0:
        raise MuscleBenchError(f"thinnest sub-slice must be a positive number of pixels, got {min_px}")
    return max(1, int(np.floor(spacing_mm / (min_px * pixel_mm) + 1e-9)))


def refine_slice_fields(
    field: np.ndarray,
    *,
    factor: int,
    outlined: np.ndarray,
    valid_above: float,
    method: str = "cubic",
    end_slopes: dict[int, np.ndarray] | None = None,
) -> np.ndarray:
    """The slice fields of :func:`slice_distance_volume` at ``factor`` sub-slices per gap.

    Flying edges on the slices alone interpolates each pixel's distance
    linearly in z: the surface between two slices is a ruled morph, with a
    crease at every slice where its slope in z changes, so a bulging muscle
    is cut short between slices (the trapezoid rule's bias) and its
    cross-section changes in kinks. ``"cubic"`` interpolates each pixel's
    distance along z by the Catmull-Rom spline through the four nearest
    outlined slices (C1 across the slices, exact on the slices themselves),
    which follows the belly's curvature; at the first and last gap of a
    muscle the tangent at the end slice is the end taper's
    (:func:`taper_slope`, given in ``end_slopes``) or, for an end without
    one, the parabola's through the last three slices (the secant's where
    there are only two).
    ``"linear"`` reproduces the slices' own interpolation on the finer grid.
    Gaps to an end cap's slice (:func:`cap_field`) and pixels where a value
    is not a distance (beyond the boxes around the outlines, ``<=
    valid_above``) stay linear, so the end caps keep the crossing they were
    made for.

    Parameters
    ----------
    field : (K, H, W) ndarray of float32
        The slices' fields.
    factor : int
        Sub-intervals per gap (1: the field itself).
    outlined : (K,) ndarray of bool
        The slices with an outline (the others are end caps or far).
    valid_above : float
        Values at or below it are "far" fillers, not distances.
    method : str
        ``"cubic"`` or ``"linear"``.
    end_slopes : dict or None
        Per outlined end slice, the field's growth per spacing towards its
        outlined neighbour (NaN where unknown: that pixel stays linear).

    Returns
    -------
    ((K - 1) * factor + 1, H, W) ndarray of float32
        The original slices at every ``factor``-th index.
    """
    if not isinstance(factor, (int, np.integer)) or factor < 1:
        raise MuscleBenchError(f"sub-slices per gap must be an integer >= 1, got {factor!r}")
    if method not in BETWEEN_SLICES:
        raise MuscleBenchError(
            f"between-slice interpolation must be one of {', '.join(BETWEEN_SLICES)}, got {method!r}"
        )
    outlined = np.asarray(outlined, dtype=bool)
    if outlined.shape != field.shape[:1]:
        raise MuscleBenchError(f"outlined flags must be one per slice ({field.shape[0]}), got shape {outlined.shape}")
    if factor == 1:
        return field
    end_slopes = {} if end_slopes is None else end_slopes
    k = field.shape[0]
    fine = np.empty(((k - 1) * factor + 1, *field.shape[1:]), dtype=np.float32)
    fine[::factor] = field
    t = np.arange(1, factor, dtype=np.float32) / np.float32(factor)
    weights = np.moveaxis(cardinal_weights(t), -1, 0)[:, :, None, None]
    for s in range(k - 1):
        p1, p2 = field[s], field[s + 1]
        linear = (1 - t)[:, None, None] * p1 + t[:, None, None] * p2
        if method == "cubic" and outlined[s] and outlined[s + 1]:
            before = field[s - 1] if s >= 1 and outlined[s - 1] else None
            after = field[s + 2] if s + 2 < k and outlined[s + 2] else None
            if before is not None:
                p0 = before
            elif s in end_slopes:
                p0 = p2 - 2 * end_slopes[s]
            else:  # the parabola through three slices, or the secant of two
                p0 = 3 * p1 - 3 * p2 + after if after is not None else 2 * p1 - p2
            if after is not None:
                p3 = after
            elif s + 1 in end_slopes:
                p3 = p1 - 2 * end_slopes[s + 1]
            else:
                p3 = 3 * p2 - 3 * p1 + before if before is not None else 2 * p2 - p1
            usable = (p0 > valid_above) & (p1 > valid_above) & (p2 > valid_above) & (p3 > valid_above)
            cubic = weights[0] * p0 + weights[1] * p1 + weights[2] * p2 + weights[3] * p3
            linear = np.where(usable, cubic, linear)
        fine[s * factor + 1 : (s + 1) * factor] = linear
    return fine

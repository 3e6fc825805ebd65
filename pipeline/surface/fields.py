"""Signed distance fields of a mask stack, and the shape-based field between
its slices.

:func:`interpolate_slices` inserts intermediate binary slices;
:func:`slice_distance_volume` builds the field a surface is extracted from
directly, with the end caps of :mod:`pipeline.surface.caps` beyond the last
outlines, and :func:`refine_slice_fields` subdivides the gaps between slices.
Kept apart from the checks and the crop of :mod:`pipeline.surface.volume`,
which need none of this.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.geometry import cardinal_weights, signed_distance
from pipeline.surface.caps import END_CAPS, EndTaper, cap_field, end_tapers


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

"""The ends of a muscle beyond its last outlines.

A muscle rarely ends exactly on a slice: :func:`end_taper` fits how it
closes from the areas of its last outlines, :func:`closing_point` and
:func:`section_gauge` place that closing, and :func:`cap_field` and
:func:`taper_slope` give the signed distance the surface closes on there.
Kept apart from the fields between slices (:mod:`pipeline.surface.fields`),
which only call these.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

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

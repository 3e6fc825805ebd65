"""Rasterising outlines onto the pixel grid and tracing masks back into outlines.

Polygons traced from a mask run through the midpoints of the pixel edges
between accepted and rejected pixels (marching squares at level 0.5). A pixel
belongs to an outline when its centre lies inside an outer ring and outside
its holes, so :func:`rasterize` of :func:`outline_from_mask` gives back the
mask exactly, and the polygon's area is within half a pixel per border pixel
of the pixel count.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.geometry import point_in_ring, ring_signed_area
from pipeline.io.outlines import Region, SliceOutline, default_author, drop_collinear, now_stamp


# -- rasterising ------------------------------------------------------------
def rasterize_rings(rings: Sequence[np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    """Fill ``rings`` (even-odd) onto an ``(H, W)`` bool grid by pixel centre.

    A pixel is set when its centre is inside an odd number of rings. Scan
    lines are vectorised: every edge crossing of a pixel row toggles the
    pixels to its right, and a cumulative sum along the row resolves them.
    """
    h, w = int(shape[0]), int(shape[1])
    out = np.zeros((h, w), bool)
    rings = [np.asarray(r, float) for r in rings if len(r) >= 3]
    if not rings or h <= 0 or w <= 0:
        return out
    p0 = np.concatenate(rings)
    p1 = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
    y0, y1 = p0[:, 1], p1[:, 1]
    lo = np.ceil(np.minimum(y0, y1))
    hi = np.ceil(np.maximum(y0, y1))
    lo = np.clip(lo, 0, h).astype(np.int64)
    hi = np.clip(hi, 0, h).astype(np.int64)
    counts = hi - lo
    keep = counts > 0
    if not keep.any():
        return out
    p0, p1, lo, counts = p0[keep], p1[keep], lo[keep], counts[keep]
    edge = np.repeat(np.arange(len(counts)), counts)
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    rows = lo[edge] + (np.arange(edge.size) - starts)
    x0, ya, x1, yb = p0[edge, 0], p0[edge, 1], p1[edge, 0], p1[edge, 1]
    xs = x0 + (rows - ya) * (x1 - x0) / (yb - ya)
    cols = np.clip(np.floor(xs).astype(np.int64) + 1, 0, w)
    r0, r1 = int(rows.min()), int(rows.max()) + 1
    toggles = np.bincount((rows - r0) * (w + 1) + cols, minlength=(r1 - r0) * (w + 1))
    band = (np.cumsum(toggles.reshape(r1 - r0, w + 1), axis=1) & 1).astype(bool)
    out[r0:r1] = band[:, :w]
    return out


def rasterize_regions(regions: Iterable[Region], shape: tuple[int, int]) -> np.ndarray:
    """Union of ``regions`` (holes kept) on an ``(H, W)`` bool grid."""
    out = np.zeros((int(shape[0]), int(shape[1])), bool)
    for region in regions:
        out |= rasterize_rings(region.rings, shape)
    return out


def rasterize(slice_outline: SliceOutline, shape: tuple[int, int]) -> np.ndarray:
    """The filled outline (holes kept) as an ``(H, W)`` bool mask."""
    return rasterize_regions(slice_outline.regions, shape)


def rasterize_tendon(slice_outline: SliceOutline, shape: tuple[int, int]) -> np.ndarray:
    """The tendon part of the outline (inside the outline) as an ``(H, W)`` bool mask."""
    if not slice_outline.tendon:
        return np.zeros((int(shape[0]), int(shape[1])), bool)
    return rasterize_regions(slice_outline.tendon, shape) & rasterize(slice_outline, shape)


# -- tracing ----------------------------------------------------------------
def regions_from_mask(mask: np.ndarray) -> list[Region]:
    """Trace every 4-connected part of ``mask`` into :class:`Region` objects.

    Rings run through the midpoints of the pixel edges between set and unset
    pixels, so ``rasterize_regions(regions_from_mask(m), m.shape) == m``.
    """
    from skimage.measure import find_contours

    mask = np.asarray(mask, bool)
    if mask.ndim != 2:
        raise MuscleBenchError(f"a mask must be 2-D, got shape {mask.shape}")
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return []
    cols = np.flatnonzero(mask.any(axis=0))
    r0, c0 = rows[0], cols[0]
    crop = mask[r0 : rows[-1] + 1, c0 : cols[-1] + 1]
    padded = np.pad(crop, 1).astype(np.float32)
    outers: list[np.ndarray] = []
    holes: list[np.ndarray] = []
    for contour in find_contours(padded, 0.5, fully_connected="low"):
        ring = drop_collinear(np.column_stack([contour[:, 1] + c0 - 1, contour[:, 0] + r0 - 1]))
        if len(ring) < 3:
            continue
        # find_contours keeps high values on the left of its (row, col) path;
        # swapped to (x, y), set pixels lie on the right: outer rings are
        # clockwise on screen (positive), holes anticlockwise (negative).
        (outers if ring_signed_area(ring) > 0 else holes).append(ring)
    if not holes:
        return [Region(o, []) for o in outers]
    areas = np.array([ring_signed_area(o) for o in outers])
    owned: list[list[np.ndarray]] = [[] for _ in outers]
    for hole in holes:
        probe = hole[0]
        containing = [i for i, o in enumerate(outers) if point_in_ring(probe, o)]
        if containing:
            owned[min(containing, key=lambda i: areas[i])].append(hole)
    return [Region(o, hs) for o, hs in zip(outers, owned)]


def outline_from_mask(
    mask: np.ndarray,
    *,
    tendon_mask: np.ndarray | None = None,
    status: str = "edited",
    author: str | None = None,
    time: str | None = None,
) -> SliceOutline:
    """Trace ``mask`` (and optionally its tendon part) into a :class:`SliceOutline`.

    ``author`` and ``time`` default to the current user and now.
    """
    mask = np.asarray(mask, bool)
    tendon = []
    if tendon_mask is not None:
        tendon_mask = np.asarray(tendon_mask, bool)
        if tendon_mask.shape != mask.shape:
            raise MuscleBenchError(f"tendon mask is {tendon_mask.shape}, the outline mask {mask.shape}")
        tendon = regions_from_mask(tendon_mask & mask)
    return SliceOutline(
        regions=regions_from_mask(mask),
        tendon=tendon,
        status=status,
        author=default_author() if author is None else author,
        time=now_stamp() if time is None else time,
    )

"""Refining an outline: each operation is a pure function, outline in, new outline out.

These are the thesis' third editing step (section 2.2.5: separate contiguous
muscles the threshold joined, remove vessels, include lighter tendon) and the
editing tools: move, insert and delete vertices; add or subtract a
lasso; paint or erase with a brush; cut along a polyline keeping the seed's side;
erase islands; fill holes; smooth; simplify; mark the tendon part by lasso or by lightness.

Area operations work on a mask of the outline's neighbourhood (a local frame,
:mod:`pipeline.outline.frame`) and trace the result back, so every result is
a valid set of non-overlapping polygons. Results carry status ``"edited"``
and the current author and time. The whole-outline refinements a user
applies with one button are registered in :data:`REFINEMENTS`. Bad input (a vertex that does not exist, a
self-intersecting lasso, an empty result) raises
:class:`~pipeline.errors.MuscleBenchError` and leaves nothing changed: the
input outline is never modified.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from pipeline.errors import MuscleBenchError
from pipeline.geometry import ring_signed_area, self_intersection
from pipeline.io.outlines import Region, SliceOutline, default_author, now_stamp
from pipeline.outline.frame import Frame, check_polygon, edited_outline, frame_for, replace_mask
from pipeline.registry import Param, Registry


# -- vertices ---------------------------------------------------------------------
@dataclass(frozen=True)
class VertexRef:
    """A vertex: ``region`` index, ``ring`` (0 = outer, 1.. = holes), ``index`` in the ring."""

    region: int
    ring: int
    index: int


def nearest_vertex(outline: SliceOutline, xy) -> VertexRef:
    """The vertex of ``outline`` closest to the point ``(x, y)`` (for a click)."""
    best, ref = np.inf, None
    for ri, region in enumerate(outline.regions):
        for gi, ring in enumerate(region.rings):
            d = np.hypot(ring[:, 0] - xy[0], ring[:, 1] - xy[1])
            k = int(np.argmin(d))
            if d[k] < best:
                best, ref = d[k], VertexRef(ri, gi, k)
    if ref is None:
        raise MuscleBenchError("the outline is empty: it has no vertices")
    return ref


def _ring_of(outline: SliceOutline, ref: VertexRef) -> np.ndarray:
    if not 0 <= ref.region < len(outline.regions):
        raise MuscleBenchError(f"the outline has no region {ref.region} (it has {len(outline.regions)})")
    rings = outline.regions[ref.region].rings
    if not 0 <= ref.ring < len(rings):
        raise MuscleBenchError(f"region {ref.region} has no ring {ref.ring} (it has {len(rings)})")
    ring = rings[ref.ring]
    if not 0 <= ref.index < len(ring):
        raise MuscleBenchError(f"ring {ref.ring} of region {ref.region} has no vertex {ref.index} (it has {len(ring)})")
    return ring


def _with_ring(outline: SliceOutline, ref: VertexRef, ring: np.ndarray, what: str) -> SliceOutline:
    if self_intersection(ring) is not None:
        raise MuscleBenchError(f"{what} would make the outline cross itself; the outline is unchanged")
    region = outline.regions[ref.region]
    rings = list(region.rings)
    rings[ref.ring] = ring
    regions = list(outline.regions)
    regions[ref.region] = Region(rings[0], rings[1:])
    return SliceOutline(
        regions=regions, tendon=outline.tendon, status="edited", author=default_author(), time=now_stamp()
    )


def move_vertex(outline: SliceOutline, ref: VertexRef, xy) -> SliceOutline:
    """Move vertex ``ref`` to ``(x, y)``."""
    ring = _ring_of(outline, ref).copy()
    ring[ref.index] = np.asarray(xy, float)
    return _with_ring(outline, ref, ring, "moving that vertex")


def insert_vertex(outline: SliceOutline, ref: VertexRef, xy) -> SliceOutline:
    """Insert a vertex at ``(x, y)`` after vertex ``ref`` (on the edge to the next one)."""
    ring = _ring_of(outline, ref)
    ring = np.insert(ring, ref.index + 1, np.asarray(xy, float), axis=0)
    return _with_ring(outline, ref, ring, "inserting that vertex")


def delete_vertex(outline: SliceOutline, ref: VertexRef) -> SliceOutline:
    """Delete vertex ``ref`` (a ring keeps at least 3 vertices)."""
    ring = _ring_of(outline, ref)
    if len(ring) <= 3:
        raise MuscleBenchError("a polygon needs at least 3 vertices; delete the region instead")
    return _with_ring(outline, ref, np.delete(ring, ref.index, axis=0), "deleting that vertex")


# -- areas ------------------------------------------------------------------------
def add_lasso(outline: SliceOutline, polygon) -> SliceOutline:
    """Add the area of a lasso polygon (e.g. lighter tendon the threshold missed)."""
    p = check_polygon(polygon)
    frame = frame_for(outline, p)
    mask = frame.rasterize(outline.regions) | frame.rasterize_polygon(p)
    return replace_mask(outline, mask, frame, "adding the lasso")


def subtract_lasso(outline: SliceOutline, polygon) -> SliceOutline:
    """Remove the area of a lasso polygon (e.g. a vessel inside the threshold)."""
    p = check_polygon(polygon)
    frame = frame_for(outline, p)
    mask = frame.rasterize(outline.regions) & ~frame.rasterize_polygon(p)
    return replace_mask(outline, mask, frame, "subtracting the lasso")


def polyline_mask(polyline: np.ndarray, frame: Frame) -> np.ndarray:
    """8-connected pixel line along ``polyline``: it separates 4-connected areas."""
    line = np.zeros(frame.shape, np.uint8)
    pts = np.round(np.asarray(polyline, float) - frame.offset).astype(np.int32)
    cv2.polylines(line, [pts.reshape(-1, 1, 2)], False, 1, thickness=1, lineType=cv2.LINE_8)
    return line.astype(bool)


def check_polyline(polyline, what: str = "cut line") -> np.ndarray:
    p = np.asarray(polyline, float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise MuscleBenchError(f"{what}: expected at least 2 points (x, y), got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise MuscleBenchError(f"{what}: expected finite coordinates, got NaN or infinity")
    return p


def cut_mask(mask: np.ndarray, line: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Split ``mask`` along the pixel ``line`` and keep the parts that overlap ``keep`` most.

    ``keep`` is a bool mask (the seed's pixel, or the previous slice's
    outline). Line pixels next to the kept part are given back to it, so a
    cut costs no area on the kept side.
    """
    labels, n = ndimage.label(mask & ~line)
    if n < 2:
        return np.zeros_like(mask)
    votes = np.bincount(labels[keep & (labels > 0)], minlength=n + 1)
    votes[0] = 0
    if votes.max() == 0:
        return np.zeros_like(mask)
    kept = labels == int(np.argmax(votes))
    border = mask & line & ndimage.binary_dilation(kept)
    return kept | border


def cut_outline(outline: SliceOutline, polyline, seed) -> SliceOutline:
    """Cut the outline along ``polyline`` and keep the part on the seed's side.

    Separates two touching muscles the threshold joined: draw a line across
    the join, beyond the outline at both ends. ``seed`` ``(x, y)`` is a point
    on the side to keep (the rough outline's seed). The other side, and any
    part the line does not separate from it, is removed.
    """
    p = check_polyline(polyline)
    frame = frame_for(outline, p, np.asarray(seed, float).reshape(1, 2))
    mask = frame.rasterize(outline.regions)
    line = polyline_mask(p, frame)
    sr, sc = frame.local_rc(seed)
    keep = np.zeros_like(mask)
    keep[max(sr - 1, 0) : sr + 2, max(sc - 1, 0) : sc + 2] = True
    keep &= mask & ~line
    if not keep.any():
        raise MuscleBenchError(
            f"the seed ({seed[0]:.0f}, {seed[1]:.0f}) is not inside the outline; click the side to keep"
        )
    labels, _ = ndimage.label(mask)
    seed_part = labels == labels[keep][0]
    result = cut_mask(mask, line, keep)
    if not result.any() or not (seed_part & line).any() or (seed_part & ~line & ~result).sum() == 0:
        raise MuscleBenchError("the cut line does not divide the outline; draw it across the whole join")
    return replace_mask(outline, result, frame, "the cut")


def stroke_mask(polyline, radius_px: float, frame: Frame) -> np.ndarray:
    """The pixels of ``frame`` whose centres lie within ``radius_px`` of ``polyline`` (a thick round-capped line).

    ``polyline`` is ``(N, 2)`` ``(x, y)`` pixel coordinates, ``N >= 1`` (one
    point paints a disk). Each segment is measured only on its own bounding
    box, so the cost follows the stroke, not the frame.
    """
    p = np.asarray(polyline, float).reshape(-1, 2) - frame.offset
    if len(p) == 1:
        p = np.vstack([p, p])
    h, w = frame.shape
    inside = np.zeros((h, w), bool)
    r = float(radius_px)
    for (ax, ay), (bx, by) in zip(p[:-1], p[1:]):
        c0, c1 = max(int(np.floor(min(ax, bx) - r)), 0), min(int(np.ceil(max(ax, bx) + r)) + 1, w)
        r0, r1 = max(int(np.floor(min(ay, by) - r)), 0), min(int(np.ceil(max(ay, by) + r)) + 1, h)
        if c0 >= c1 or r0 >= r1:
            continue
        yy, xx = np.mgrid[r0:r1, c0:c1].astype(np.float64)
        dx, dy = bx - ax, by - ay
        t = np.clip(((xx - ax) * dx + (yy - ay) * dy) / max(dx * dx + dy * dy, 1e-12), 0.0, 1.0)
        inside[r0:r1, c0:c1] |= (xx - ax - t * dx) ** 2 + (yy - ay - t * dy) ** 2 <= r * r
    return inside


def paint_stroke(
    outline: SliceOutline, polyline, radius_px: float, shape: tuple[int, int], *, erase: bool = False
) -> SliceOutline:
    """Paint (or with ``erase=True`` rub out) a brush stroke on the outline.

    The brush's quick fix for a border a few pixels off: every pixel whose
    centre lies within ``radius_px`` of the stroke is added to the outline
    (or removed from it), clipped to the ``(rows, cols)`` image ``shape``,
    and the result is traced back into polygons. The tendon part stays
    inside the new outline.

    Parameters
    ----------
    outline : SliceOutline
        May be empty when painting (the stroke becomes the outline).
    polyline : (N, 2) array_like
        The stroke, ``(x, y)`` pixel coordinates; one point paints a disk.
    radius_px : float
        The brush radius, ``0.5`` to ``200`` px.
    shape : (rows, cols)
        The image size.

    Raises
    ------
    MuscleBenchError
        Bad points or radius, a stroke wholly outside the image, or an
        erasure that would leave the outline empty.
    """
    p = np.asarray(polyline, float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 1:
        raise MuscleBenchError(f"brush stroke: expected (N, 2) points (x, y), got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise MuscleBenchError("brush stroke: expected finite coordinates, got NaN or infinity")
    if not (isinstance(radius_px, (int, float, np.floating)) and np.isfinite(radius_px) and 0.5 <= radius_px <= 200):
        raise MuscleBenchError(f"brush radius must be a number of pixels from 0.5 to 200, got {radius_px!r}")
    h, w = (int(v) for v in shape)
    margin = int(np.ceil(radius_px)) + 2
    has_outline = bool(outline.regions)
    frame = frame_for(outline, p, margin=margin) if has_outline else Frame.around(p, margin=margin)
    brush = stroke_mask(p, radius_px, frame)
    ys = np.arange(frame.y0, frame.y0 + frame.shape[0])
    xs = np.arange(frame.x0, frame.x0 + frame.shape[1])
    brush &= ((ys >= 0) & (ys < h))[:, None] & ((xs >= 0) & (xs < w))[None, :]
    if not brush.any():
        raise MuscleBenchError(f"the brush stroke lies outside the {w}x{h} image; the outline is unchanged")
    if erase and not has_outline:
        raise MuscleBenchError("there is no outline on this slice to erase from")
    mask = frame.rasterize(outline.regions) if has_outline else np.zeros(frame.shape, bool)
    mask = (mask & ~brush) if erase else (mask | brush)
    return replace_mask(outline, mask, frame, "erasing with the brush" if erase else "painting")


def erase_islands(outline: SliceOutline, *, min_area_px: float | None = None) -> SliceOutline:
    """Remove separate parts: all but the largest, or those under ``min_area_px``."""
    if not outline.regions:
        raise MuscleBenchError("the outline is empty: nothing to edit")
    areas = np.array([r.area_px for r in outline.regions])
    if min_area_px is None:
        keep = [outline.regions[int(np.argmax(areas))]]
    else:
        keep = [r for r, a in zip(outline.regions, areas) if a >= min_area_px]
    frame = frame_for(outline)
    tendon = frame.rasterize(outline.tendon) if outline.tendon else None
    return edited_outline(outline, keep, tendon, frame, "erasing the islands")


def fill_holes(outline: SliceOutline, *, max_area_px: float | None = None) -> SliceOutline:
    """Fill holes (all, or those up to ``max_area_px``)."""
    regions = []
    for r in outline.regions:
        holes = [] if max_area_px is None else [h for h in r.holes if -ring_signed_area(h) > max_area_px]
        regions.append(Region(r.outer, holes))
    frame = frame_for(outline)
    tendon = frame.rasterize(outline.tendon) if outline.tendon else None
    return edited_outline(outline, regions, tendon, frame, "filling the holes")


def smooth_mask(mask: np.ndarray, radius_px: float) -> np.ndarray:
    """Gaussian-smooth a mask's border (sigma ``radius_px``), keeping its area roughly."""
    if radius_px <= 0:
        return mask
    blurred = ndimage.gaussian_filter(mask.astype(np.float32), sigma=float(radius_px), mode="constant")
    return blurred >= 0.5


def cut_necks(mask: np.ndarray, keep: np.ndarray, radius_px: int) -> np.ndarray:
    """Drop the parts of ``mask`` joined to the ``keep`` side only through a narrow neck.

    Two muscles a thin seam of tissue separates may still touch through a
    bridge of a pixel or two after blur; the threshold joins them there. A
    morphological opening with a disk of radius ``radius_px`` breaks every
    neck narrower than about ``2 radius_px + 1`` px; the opened part that
    overlaps ``keep`` most is grown back by ``radius_px + 1`` inside
    ``mask``, which restores its own border and stops at the neck.

    Parameters
    ----------
    mask : (H, W) bool ndarray
        One connected outline (e.g. the seed's component).
    keep : (H, W) bool ndarray
        What marks the side to keep: the seed's pixel or the previous
        slice's outline.
    radius_px : int
        0 returns ``mask`` unchanged.

    Returns
    -------
    (H, W) bool ndarray
        ``mask`` without the parts beyond its necks; ``mask`` itself when it
        is thinner than the disk everywhere (a tapering tip).
    """
    mask = np.asarray(mask, bool)
    if radius_px <= 0 or not mask.any():
        return mask
    r = int(radius_px)
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    opened = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, disk)
    n, labels = cv2.connectedComponents(opened, connectivity=4)
    if n <= 2:
        return mask
    votes = np.bincount(labels[np.asarray(keep, bool)], minlength=n)
    votes[0] = 0
    if votes.max() == 0:
        votes = np.bincount(labels.ravel(), minlength=n)
        votes[0] = 0
    core = (labels == int(np.argmax(votes))).astype(np.uint8)
    grow = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 3, 2 * r + 3))
    grown = mask & cv2.dilate(core, grow).astype(bool)
    n, labels = cv2.connectedComponents(grown.astype(np.uint8), connectivity=4)
    if n <= 2:
        return grown
    votes = np.bincount(labels[core.astype(bool)], minlength=n)
    votes[0] = 0
    return labels == int(np.argmax(votes))


def smooth_outline(outline: SliceOutline, *, radius_px: float = 1.5) -> SliceOutline:
    """Smooth the outline's border with a Gaussian of sigma ``radius_px`` pixels."""
    if not np.isfinite(radius_px) or radius_px <= 0:
        raise MuscleBenchError(f"smoothing radius must be a positive number of pixels, got {radius_px!r}")
    frame = frame_for(outline, margin=int(np.ceil(3 * radius_px)) + 2)
    mask = smooth_mask(frame.rasterize(outline.regions), radius_px)
    return replace_mask(outline, mask, frame, "smoothing")


def simplify_ring(ring: np.ndarray, tolerance_px: float) -> np.ndarray:
    """Douglas-Peucker simplification of a closed ring (at least 3 vertices kept)."""
    from skimage.measure import approximate_polygon

    closed = np.vstack([ring, ring[:1]])
    out = approximate_polygon(closed, tolerance=float(tolerance_px))[:-1]
    return out if len(out) >= 3 else ring


def simplify_outline(outline: SliceOutline, *, tolerance_px: float = 0.7) -> SliceOutline:
    """Drop vertices closer than ``tolerance_px`` to the simplified polygon."""
    if not np.isfinite(tolerance_px) or tolerance_px < 0:
        raise MuscleBenchError(f"simplify tolerance must be a non-negative number of pixels, got {tolerance_px!r}")
    regions = []
    for r in outline.regions:
        rings = [simplify_ring(g, tolerance_px) for g in r.rings]
        if any(self_intersection(g) is not None for g in rings):
            rings = list(r.rings)
        regions.append(Region(rings[0], rings[1:]))
    return SliceOutline(
        regions=regions, tendon=outline.tendon, status="edited", author=default_author(), time=now_stamp()
    )


# -- tendon -------------------------------------------------------------------------
def mark_tendon_lasso(outline: SliceOutline, polygon, *, unmark: bool = False) -> SliceOutline:
    """Mark (or with ``unmark=True`` clear) the tendon part inside a lasso."""
    p = check_polygon(polygon)
    frame = frame_for(outline, p)
    inside = frame.rasterize(outline.regions)
    tendon = frame.rasterize(outline.tendon) if outline.tendon else np.zeros(frame.shape, bool)
    lasso = frame.rasterize_polygon(p)
    tendon = (tendon & ~lasso) if unmark else (tendon | lasso)
    tendon &= inside
    if not unmark and not tendon.any():
        raise MuscleBenchError("the lasso does not overlap the outline: no tendon marked")
    return edited_outline(outline, list(outline.regions), tendon, frame, "marking the tendon")


def mark_tendon_lightness(
    outline: SliceOutline, image: np.ndarray, *, min_lightness: float = 45.0, smooth_px: float = 1.0
) -> SliceOutline:
    """Mark as tendon the pixels inside the outline with CIE L* of at least ``min_lightness``.

    Tendon is lighter (blue-white) than the red-brown muscle; a light
    Gaussian (``smooth_px``) removes single bright fibres.
    """
    from pipeline.outline.colour import rgb_to_lab

    if not np.isfinite(min_lightness) or not 0 < min_lightness < 100:
        raise MuscleBenchError(f"tendon lightness must be an L* value in (0, 100), got {min_lightness!r}")
    image = np.asarray(image)
    frame = frame_for(outline)
    h, w = image.shape[:2]
    inside = frame.rasterize(outline.regions)
    ys, xs = np.mgrid[frame.y0 : frame.y0 + frame.shape[0], frame.x0 : frame.x0 + frame.shape[1]]
    valid = (ys >= 0) & (ys < h) & (xs >= 0) & (xs < w)
    crop = np.zeros((*frame.shape, 3), np.uint8)
    crop[valid] = image[ys[valid], xs[valid]]
    lightness = rgb_to_lab(crop)[..., 0]
    if smooth_px > 0:
        lightness = ndimage.gaussian_filter(lightness, smooth_px)
    tendon = inside & valid & (lightness >= min_lightness)
    return edited_outline(outline, list(outline.regions), tendon, frame, "marking the tendon")


# -- the registry -------------------------------------------------------------------
@dataclass(frozen=True)
class Refinement:
    """A whole-outline refinement a user applies with one button.

    Attributes
    ----------
    name : str
        Its name in code and undo labels (``"smooth"``).
    label : str
        Its button's text.
    apply : callable
        ``apply(outline, **{option.name: value})`` returns the new outline.
    option : Param or None
        Its one numeric setting, shown as a slider, if it has one.
    """

    name: str
    label: str
    apply: Callable[..., SliceOutline]
    option: Param | None = None

    def __call__(self, outline: SliceOutline, value: float | None = None) -> SliceOutline:
        """Apply to ``outline``, with ``value`` for the option (its default when ``None``)."""
        if self.option is None or value is None:
            return self.apply(outline)
        return self.apply(outline, **{self.option.name: self.option.value(value)})


#: The whole-outline refinements, by name, in the order a form shows them.
REFINEMENTS: Registry[Refinement] = Registry("refinement")


def register_refinement(refinement: Refinement) -> Refinement:
    """Register ``refinement`` under its name."""
    return REFINEMENTS.register(refinement.name, refinement)


register_refinement(Refinement("erase_islands", "Erase islands", erase_islands))
register_refinement(Refinement("fill_holes", "Fill holes", fill_holes))
register_refinement(
    Refinement("smooth", "Smooth", smooth_outline, Param("radius_px", "Smoothing", 0.3, 10.0, step=0.1, unit="px"))
)
register_refinement(
    Refinement(
        "simplify",
        "Simplify",
        simplify_outline,
        Param("tolerance_px", "Simplify tolerance", 0.0, 10.0, step=0.1, unit="px"),
    )
)

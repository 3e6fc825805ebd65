"""The rough outline: one click inside a muscle gives its border (thesis 2.2.5).

As the thesis' editor: from the seed a ray runs anterior (up the image,
towards smaller rows); the first pixel outside the colour threshold starts
the outline, and the border between accepted and rejected pixels is
followed from there, to the right, until it closes. The border runs along
pixel edges with the accepted side on the right (clockwise on screen),
through the midpoints of those edges (a marching-squares contour), so it
encloses exactly the accepted pixels it surrounds.

When the first rejected pixel belongs to a rejected island inside the muscle
(a septum, a vessel the threshold leaves out), the followed border turns
anticlockwise around that island and does not enclose the seed; the ray then
continues past the island, as a user would click again.

Work is kept to a window around the seed, grown until the traced border lies
inside it, so the cost follows the muscle's size rather than the slice's.
The optional clean-up (fill holes, remove islands, smooth, simplify) uses
:mod:`pipeline.outline.refine`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from skimage.measure import find_contours

from pipeline.errors import MuscleBenchError
from pipeline.geometry import point_in_ring, ring_signed_area
from pipeline.io.outlines import (
    Region,
    SliceOutline,
    default_author,
    drop_collinear,
    now_stamp,
)
from pipeline.outline.colour import ColourReference, lab_distance_below, prefilter_image, seed_reference
from pipeline.outline.frame import Frame
from pipeline.outline.raster import rasterize_rings, regions_from_mask
from pipeline.outline.refine import cut_necks, simplify_outline, smooth_mask
from pipeline.outline.threshold import (
    DEFAULT_THRESHOLD,
    TendonColour,
    Threshold,
    accept_with_tendon,
    is_threshold,
)


def trace_border(accepted: np.ndarray, start_rc: tuple[int, int]) -> np.ndarray:
    """Follow the border of accepted pixels from the top edge of ``start_rc``.

    The border is scikit-image's marching-squares contour of the accepted
    pixels at level 0.5 with the rejected side fully connected, whose
    vertices are the midpoints of the pixel edges between accepted and
    rejected pixels; the contour through the start pixel's top edge is the
    one followed.

    Parameters
    ----------
    accepted : (H, W) bool ndarray
        Pixels inside the threshold; outside the array counts as rejected.
    start_rc : (row, col)
        An accepted pixel whose upper neighbour is rejected (where the
        anterior ray left the accepted pixels).

    Returns
    -------
    (N, 2) ndarray
        The border as ``(x, y)`` midpoints of the pixel edges between
        accepted and rejected pixels, starting above ``start_rc`` and
        heading right (east). Accepted pixels lie on the right of the path:
        an outer border runs clockwise on screen, the border of a rejected
        island inside accepted pixels anticlockwise. Accepted pixels are
        4-connected.
    """
    accepted = np.asarray(accepted, bool)
    h, w = accepted.shape
    r0, c0 = int(start_rc[0]), int(start_rc[1])
    if not (0 <= r0 < h and 0 <= c0 < w) or not accepted[r0, c0]:
        raise MuscleBenchError(f"the border must start on an accepted pixel, got (col {c0}, row {r0})")
    if r0 > 0 and accepted[r0 - 1, c0]:
        raise MuscleBenchError(f"pixel (col {c0}, row {r0}) has an accepted pixel above it: not a border")
    # only the start pixel's 4-connected piece can hold its border
    piece = _component(accepted, (r0, c0))
    rows, cols = np.flatnonzero(piece.any(axis=1)), np.flatnonzero(piece.any(axis=0))
    top, left = int(rows[0]), int(cols[0])
    crop = np.pad(piece[top : rows[-1] + 1, left : cols[-1] + 1], 1)
    # The rejected side is 8-connected, so the rejected pixel above the start
    # lies outside the piece or in one of its holes, and no 2x2 square of the
    # contour search mixes two rejected regions: filling every other rejected
    # region leaves that one border as it is and spares tracing the others.
    above = _rejected_region(crop, (r0 - top, c0 - left + 1))
    shape = ~above if above[0, 0] else ~above & ~_rejected_region(crop, (0, 0))
    start = np.array([r0 - top + 0.5, c0 - left + 1.0])  # (row, col) of the top edge's midpoint in ``crop``
    for contour in find_contours(shape.astype(np.uint8), 0.5, fully_connected="low"):
        at = np.flatnonzero(np.all(np.abs(contour[:-1] - start) < 1e-9, axis=1))
        if at.size:
            ring = np.roll(contour[:-1], -int(at[0]), axis=0)
            return np.column_stack([ring[:, 1] + left - 1, ring[:, 0] + top - 1])
    raise MuscleBenchError(f"no border passes above pixel (col {c0}, row {r0})")  # pragma: no cover


def ray_starts(accepted: np.ndarray, seed_rc: tuple[int, int]) -> np.ndarray:
    """Rows where the anterior ray from ``seed_rc`` passes from accepted to rejected.

    Returned nearest first: each is an accepted pixel whose upper neighbour
    (or the image edge) is rejected, on the seed's column above the seed.
    """
    r, c = seed_rc
    column = accepted[: r + 1, c]
    above = np.concatenate([[False], column[:-1]])
    rows = np.flatnonzero(column & ~above)
    return rows[::-1]


def _encloses(ring: np.ndarray, seed_rc: tuple[int, int]) -> bool:
    """Whether the traced ``ring`` ((x, y) rows) goes around pixel ``seed_rc``, or through it."""
    return point_in_ring(np.array([seed_rc[1], seed_rc[0]], float), ring)


@dataclass(frozen=True)
class RoughOutlineParams:
    """Options of :func:`rough_outline`.

    Attributes
    ----------
    threshold : Threshold
        Which pixels may belong to the muscle (default: Lab distance from
        the seed's neighbourhood).
    fill_holes_px : float
        Rejected islands inside the outline up to this area (px) are filled
        (vessels, septa, speckle); larger ones (a bone) stay holes. 0 keeps
        every hole; ``inf`` fills all.
    smooth_px : float
        Gaussian smoothing of the border, sigma in px (0: none).
    simplify_px : float
        Douglas-Peucker tolerance in px (0: keep every traced vertex).
    max_cover : float
        A component touching the image border and covering more than this
        fraction of the slice is rejected: the threshold accepts everything.
    window_px : int
        Half-size of the first window around the seed; it doubles until the
        border fits.
    neck_px : int
        Break necks narrower than about ``2 neck_px + 1`` px joining the
        seed's muscle to a neighbour (:func:`pipeline.outline.refine.cut_necks`);
        0 keeps the thesis' plain border.
    """

    threshold: Threshold = DEFAULT_THRESHOLD
    fill_holes_px: float = 400.0
    smooth_px: float = 0.0
    simplify_px: float = 0.0
    max_cover: float = 0.5
    window_px: int = 160
    neck_px: int = 2

    def __post_init__(self) -> None:
        if not is_threshold(self.threshold):
            raise MuscleBenchError(f"threshold must be a threshold object, got {type(self.threshold).__name__}")
        for name in ("fill_holes_px", "smooth_px", "simplify_px"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v >= 0 and not np.isnan(v)):
                raise MuscleBenchError(f"{name} must be a non-negative number, got {v!r}")
        if not 0 < self.max_cover <= 1:
            raise MuscleBenchError(f"max_cover must be a fraction in (0, 1], got {self.max_cover!r}")
        if not isinstance(self.window_px, int) or self.window_px < 8:
            raise MuscleBenchError(f"window_px must be an integer >= 8, got {self.window_px!r}")
        if not isinstance(self.neck_px, int) or not 0 <= self.neck_px <= 20:
            raise MuscleBenchError(f"neck_px must be an integer from 0 to 20 px, got {self.neck_px!r}")


@dataclass(frozen=True)
class RoughOutline:
    """What :func:`rough_outline` found.

    Attributes
    ----------
    outline : SliceOutline
        The outline after clean-up.
    start : (x, y)
        The first rejected pixel on the anterior ray: where the border starts.
    border : (N, 2) ndarray
        The traced border before clean-up, starting at ``start``.
    reference : ColourReference or None
        The seed neighbourhood's colour (for Lab and neighbourhood thresholds).
    component_px : int
        Accepted pixels of the seed's component.
    """

    outline: SliceOutline
    start: tuple
    border: np.ndarray
    reference: ColourReference | None
    component_px: int
    window: tuple = field(default=(0, 0, 0, 0))


def check_seed(image_shape: tuple, seed) -> tuple[int, int]:
    """``(row, col)`` of seed ``(x, y)``, or a message naming it when outside the image."""
    h, w = image_shape[:2]
    try:
        x, y = float(seed[0]), float(seed[1])
    except (TypeError, ValueError, IndexError):
        raise MuscleBenchError(f"a seed is two numbers x, y; got {seed!r}") from None
    if not (np.isfinite(x) and np.isfinite(y)):
        raise MuscleBenchError(f"seed ({x}, {y}) is not a finite point")
    c, r = int(round(x)), int(round(y))
    if not (0 <= c < w and 0 <= r < h):
        raise MuscleBenchError(f"seed ({x:g}, {y:g}) is outside the {w}x{h} image")
    return r, c


def check_image(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise MuscleBenchError(f"expected an (H, W, 3) uint8 RGB image, got {image.shape} {image.dtype}")
    return image


def filtered_window(image: np.ndarray, rows: slice, cols: slice, prefilter: str) -> np.ndarray:
    """The pre-filtered image on a window, filtered with a margin so its edges match the full image."""
    h, w = image.shape[:2]
    m = 0 if prefilter == "none" else 4
    r0, r1 = max(rows.start - m, 0), min(rows.stop + m, h)
    c0, c1 = max(cols.start - m, 0), min(cols.stop + m, w)
    out = prefilter_image(image[r0:r1, c0:c1], prefilter)
    return out[
        rows.start - r0 : rows.start - r0 + (rows.stop - rows.start),
        cols.start - c0 : cols.start - c0 + (cols.stop - cols.start),
    ]


def rough_outline(
    image: np.ndarray,
    seed,
    *,
    params: RoughOutlineParams = RoughOutlineParams(),
    reference: ColourReference | None = None,
    tendon: TendonColour | None = None,
) -> RoughOutline:
    """Outline the muscle around ``seed`` ``(x, y)`` on an RGB slice.

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray
    seed : (x, y)
        A click inside the muscle, in pixels.
    params : RoughOutlineParams
    reference : ColourReference, optional
        Colour to compare with instead of the seed's neighbourhood.
    tendon : TendonColour, optional
        The user's sample of the lighter tendon: tendon-coloured pixels are
        accepted too, and become the outline's tendon part.

    Returns
    -------
    RoughOutline

    Raises
    ------
    MuscleBenchError
        The seed is outside the image or on a rejected pixel; the
        threshold accepts nearly the whole slice; or no border the anterior
        ray meets goes around the seed.
    """
    image = check_image(image)
    h, w = image.shape[:2]
    sr, sc = check_seed(image.shape, seed)
    th = params.threshold
    half = params.window_px
    top, bottom, left, right = max(sr - half, 0), min(sr + half + 1, h), max(sc - half, 0), min(sc + half + 1, w)
    while True:
        rows, cols = slice(top, bottom), slice(left, right)
        filtered = filtered_window(image, rows, cols, th.prefilter)
        lr, lc = sr - rows.start, sc - cols.start
        if reference is None and th.needs_reference:
            pale = None if tendon is None else lab_distance_below(filtered, tendon.mean_lab, tendon.distance)
            within = getattr(th, "reference_within", None)
            radius = int(getattr(th, "radius"))  # every method that needs a reference has a seed patch
            reference = seed_reference(filtered, (lr, lc), radius, exclude=pale, within=within)
        accepted, pale = accept_with_tendon(filtered, th, reference, tendon)
        if not accepted[lr, lc]:
            rgb = tuple(int(v) for v in image[sr, sc])
            raise MuscleBenchError(
                f"seed ({sc}, {sr}) is on a pixel the threshold rejects (RGB {rgb}); click inside the muscle "
                "or widen the threshold"
            )
        border = None
        for start_row in ray_starts(accepted, (lr, lc)):
            ring = trace_border(accepted, (int(start_row), lc))
            if ring_signed_area(ring) > 0 and _encloses(ring, (lr, lc)):
                border, start_r = ring, int(start_row)
                break
        if border is None:
            raise MuscleBenchError(
                f"no border around seed ({sc}, {sr}): every border the anterior ray meets runs around "
                "another area, so the threshold lets the muscle run into its surroundings; narrow it"
            )
        wh, ww = accepted.shape
        grow_left = border[:, 0].min() < 0 and left > 0
        grow_right = border[:, 0].max() > ww - 1 and right < w
        grow_up = border[:, 1].min() < 0 and top > 0
        grow_down = border[:, 1].max() > wh - 1 and bottom < h
        if not (grow_left or grow_right or grow_up or grow_down):
            break
        # Extend only the sides the border reached, by the window's size.
        left, right = max(left - ww * grow_left, 0), min(right + ww * grow_right, w)
        top, bottom = max(top - wh * grow_up, 0), min(bottom + wh * grow_down, h)
    offset = np.array([cols.start, rows.start], float)
    frame = Frame(int(cols.start), int(rows.start), accepted.shape)
    filled = rasterize_rings([border], accepted.shape)
    component = _component(accepted & filled, (lr, lc))
    touches_image = (
        border[:, 0].min() < 0 or border[:, 1].min() < 0 or border[:, 0].max() > w - 1 or border[:, 1].max() > h - 1
    )
    if touches_image and component.sum() > params.max_cover * h * w:
        raise MuscleBenchError(
            f"the threshold accepts {100 * component.sum() / (h * w):.0f}% of the slice, reaching its border: "
            "it accepts nearly everything; narrow it"
        )
    mask = fill_small_holes(component, filled, params.fill_holes_px)
    retrace = False
    if params.neck_px > 0:
        seed_px = np.zeros_like(mask)
        seed_px[lr, lc] = True
        necked = cut_necks(mask, seed_px, params.neck_px)
        retrace = necked.sum() != mask.sum()
        mask = necked
    if params.smooth_px > 0:
        smoothed = smooth_mask(mask, params.smooth_px)
        if smoothed[lr, lc]:
            mask = _component(smoothed, (lr, lc))
        retrace = True
    regions = frame.regions(mask) if retrace else _regions_of_component(mask, border, frame)
    if not regions:
        raise MuscleBenchError(f"the outline around seed ({sc}, {sr}) is empty")
    tendon_regions = frame.regions(pale & mask) if tendon is not None and (pale & mask).any() else []
    outline = SliceOutline(
        regions=regions, tendon=tendon_regions, status="edited", author=default_author(), time=now_stamp()
    )
    if params.simplify_px > 0:
        outline = simplify_outline(outline, tolerance_px=params.simplify_px)
    return RoughOutline(
        outline=outline,
        start=(float(sc), float(start_r - 1 + rows.start)),
        border=border + offset,
        reference=reference,
        component_px=int(component.sum()),
        window=(rows.start, rows.stop, cols.start, cols.stop),
    )


def _rejected_region(accepted: np.ndarray, rc: tuple[int, int]) -> np.ndarray:
    """The 8-connected region of rejected pixels holding ``rc`` (row, col)."""
    work = (~accepted).astype(np.uint8)
    ff = np.zeros((work.shape[0] + 2, work.shape[1] + 2), np.uint8)
    cv2.floodFill(work, ff, (int(rc[1]), int(rc[0])), 2, flags=8)
    return work == 2


def _component(mask: np.ndarray, seed_rc: tuple[int, int]) -> np.ndarray:
    """The 4-connected component of ``mask`` holding ``seed_rc``."""
    work = mask.astype(np.uint8)
    ff = np.zeros((work.shape[0] + 2, work.shape[1] + 2), np.uint8)
    cv2.floodFill(work, ff, (int(seed_rc[1]), int(seed_rc[0])), 2, flags=4)
    return work == 2


def fill_small_holes(component: np.ndarray, filled: np.ndarray, max_area: float) -> np.ndarray:
    """Fill the parts of ``filled`` outside ``component`` up to ``max_area`` px each."""
    if max_area <= 0:
        return component
    gaps = (filled & ~component).astype(np.uint8)
    if not gaps.any():
        return component
    if np.isinf(max_area):
        return filled
    n, labels, stats, _ = cv2.connectedComponentsWithStats(gaps, connectivity=8)
    small = np.flatnonzero(stats[:, cv2.CC_STAT_AREA] <= max_area)
    small = small[small > 0]
    if small.size == 0:
        return component
    lut = np.zeros(n, bool)
    lut[small] = True
    return component | lut[labels]


def _regions_of_component(mask: np.ndarray, border: np.ndarray, frame: Frame) -> list[Region]:
    """The region of one component whose outer border was traced: only its holes are traced anew."""
    outer = drop_collinear(border)
    holes_mask = rasterize_rings([border], mask.shape) & ~mask
    holes = [r.outer for r in regions_from_mask(holes_mask)] if holes_mask.any() else []
    return [Region(outer + frame.offset, [h + frame.offset for h in holes])]

"""Propagation of outlines along the stack, beyond the thesis.

* :func:`propagate_outline` carries an outline to the neighbouring slice: the
  slice is re-thresholded only within a band around the previous outline
  (a muscle's border moves a few pixels between slices 4 mm apart), the
  component that overlaps the previous outline most is kept, and its border
  is snapped to the colour edge (border pixels go to whichever of the
  inside and outside colours they are closer to). Another muscle's outline
  on that slice, and cut lines the user drew, are barriers. When the
  overlap with the previous outline falls below a ratio, the muscle ended or
  split, and propagation stops with a message.
* :func:`propagate_muscle` runs it slice after slice and saves the outlines.

Interpolation between outlined slices is :mod:`pipeline.outline.interpolate`,
the whole seed-to-stack workflow :mod:`pipeline.outline.workflow`.

Propagation stays one module (a little over 500 lines): its band, component
choice, edge snapping and stopping rules are one algorithm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from pipeline.errors import MuscleBenchError
from pipeline.io.outlines import (
    MuscleOutlines,
    SliceOutline,
    default_author,
    now_stamp,
)
from pipeline.outline.colour import ColourReference, colour_reference, lab_distance_below, rgb_to_lab
from pipeline.outline.frame import Frame
from pipeline.outline.raster import rasterize, rasterize_tendon
from pipeline.outline.refine import check_polyline, cut_necks, polyline_mask
from pipeline.outline.rough import (
    check_image,
    fill_small_holes,
    filtered_window,
)
from pipeline.outline.threshold import (
    DEFAULT_THRESHOLD,
    TendonColour,
    Threshold,
    accept_with_tendon,
)


@dataclass(frozen=True)
class PropagateParams:
    """Options of :func:`propagate_outline`.

    Attributes
    ----------
    band_px : int
        How far (px) the new border may lie from the previous one.
    min_overlap : float
        Stop when the fraction of the new outline that lies on the previous
        one falls below this ratio (the muscle ended, or moved away).
    snap : bool
        Snap the border to the colour edge (nearest of inside and outside
        colours). Off by default: on the phantom it moved borders into the
        blurred seams and cost 0.005 to 0.05 of mean Dice per muscle; the
        threshold's own border is closer.
    fill_holes_px : float
        Fill holes up to this area (px), as the rough outline does.
    min_area_px : float
        Stop when the new outline is smaller than this (the muscle ended).
    max_growth : float
        Stop when the outline would grow more than this factor in one slice.
    neck_px : int
        Break necks narrower than about ``2 neck_px + 1`` px through which
        the outline would run into a neighbour (0: never).
    max_spill : float
        Stop when more than this fraction of the new border lies on the
        band's outer limit against pixels of the muscle's colour: the
        outline is then a strip of a structure that goes on beyond the band
        (the muscle ended beside another one), not a muscle with its own
        border.
    """

    band_px: int = 4
    min_overlap: float = 0.5
    snap: bool = False
    fill_holes_px: float = 400.0
    min_area_px: float = 4.0
    max_growth: float = 2.0
    neck_px: int = 2
    max_spill: float = 0.35

    def __post_init__(self) -> None:
        if not isinstance(self.band_px, int) or not 1 <= self.band_px <= 100:
            raise MuscleBenchError(f"band_px must be an integer from 1 to 100, got {self.band_px!r}")
        if not 0 <= self.min_overlap < 1:
            raise MuscleBenchError(f"min_overlap must be a ratio in [0, 1), got {self.min_overlap!r}")
        if not self.fill_holes_px >= 0 or not self.min_area_px >= 0:
            raise MuscleBenchError("fill_holes_px and min_area_px must be non-negative")
        if not self.max_growth > 1:
            raise MuscleBenchError(f"max_growth must be a factor above 1, got {self.max_growth!r}")
        if not isinstance(self.neck_px, int) or not 0 <= self.neck_px <= 20:
            raise MuscleBenchError(f"neck_px must be an integer from 0 to 20 px, got {self.neck_px!r}")
        if not 0 < self.max_spill <= 1:
            raise MuscleBenchError(f"max_spill must be a fraction in (0, 1], got {self.max_spill!r}")


@dataclass(frozen=True)
class PropagationStep:
    """What happened on one slice: the new outline (``None`` when stopped) and why.

    ``measured_reference`` is the muscle colour measured inside the previous
    outline (``None`` when there was too little muscle-coloured area to
    measure on, at a tendinous end); ``rival`` is the touching neighbour's
    area on this slice, full size, when one was tracked.
    """

    slice: int
    outline: SliceOutline | None
    overlap: float
    area_px: float
    message: str
    measured_reference: ColourReference | None = None
    rival: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return self.outline is not None


def _disk(radius: int) -> np.ndarray:
    r = int(radius)
    y, x = np.ogrid[-r : r + 1, -r : r + 1]
    return x * x + y * y <= r * r + r


def window_around(previous: np.ndarray, margin: int, shape) -> tuple[slice, slice]:
    rows = np.flatnonzero(previous.any(axis=1))
    cols = np.flatnonzero(previous.any(axis=0))
    h, w = shape
    return (
        slice(max(rows[0] - margin, 0), min(rows[-1] + margin + 1, h)),
        slice(max(cols[0] - margin, 0), min(cols[-1] + margin + 1, w)),
    )


def _containment(new: np.ndarray, prev: np.ndarray) -> float:
    """Fraction of the new outline lying on the previous one (a tapering muscle keeps it near 1)."""
    n = int(new.sum())
    return int(np.count_nonzero(new & prev)) / n if n else 0.0


def best_component(mask: np.ndarray, previous: np.ndarray, *, min_containment: float = 0.0) -> np.ndarray:
    """The 4-connected component of ``mask`` that overlaps ``previous`` most.

    With ``min_containment``, components of which less than that fraction
    lies on ``previous`` are passed over while one that does exists: where
    a muscle ends beside another, the other one's strip spreading into the
    ended muscle's place may overlap the previous outline more than the
    ending muscle's own tip, which lies wholly inside it.
    """
    labels, n = ndimage.label(mask)
    if n == 0:
        return mask
    votes = np.bincount(labels[previous], minlength=n + 1)
    votes[0] = 0
    if votes.max() == 0:
        return np.zeros_like(mask)
    if min_containment > 0:
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        contained = votes >= min_containment * np.maximum(sizes, 1)
        contained[0] = False
        if contained.any() and not contained[int(np.argmax(votes))]:
            votes = np.where(contained, votes, 0)
    return labels == int(np.argmax(votes))


def _components_touching(mask: np.ndarray, marks: np.ndarray) -> np.ndarray:
    """The 4-connected components of ``mask`` that overlap ``marks``."""
    labels, n = ndimage.label(mask)
    if n == 0:
        return mask
    hit = np.zeros(n + 1, bool)
    hit[np.unique(labels[marks & mask])] = True
    hit[0] = False
    return hit[labels]


def _snap(component: np.ndarray, lab: np.ndarray, allowed: np.ndarray, band_px: int) -> np.ndarray:
    """Give border pixels to the nearer of the inside and outside mean colours."""
    inner = ndimage.binary_erosion(component, _disk(2))
    outer_ring = ndimage.binary_dilation(component, _disk(band_px)) & ~ndimage.binary_dilation(component, _disk(1))
    if inner.sum() < 10 or outer_ring.sum() < 10:
        return component
    inside = lab[inner].mean(axis=0)
    outside = (
        lab[outer_ring & ~allowed].mean(axis=0) if (outer_ring & ~allowed).sum() >= 10 else lab[outer_ring].mean(axis=0)
    )
    ring = ndimage.binary_dilation(component, _disk(2)) & ~inner
    d_in = ((lab - inside) ** 2).sum(axis=-1)
    d_out = ((lab - outside) ** 2).sum(axis=-1)
    closer = d_in <= d_out
    return (inner | (ring & closer)) & allowed | (component & ~ring)


def _spill(component: np.ndarray, beyond_band: np.ndarray) -> float:
    """Fraction of the border pixels of ``component`` that touch accepted pixels beyond the band."""
    if not component.any():
        return 0.0
    border = component & ~ndimage.binary_erosion(component)
    touching = border & ndimage.binary_dilation(beyond_band)
    return float(touching.sum()) / float(border.sum())


#: Fewest muscle-coloured pixels of the previous outline to measure the reference colour on.
MIN_REFERENCE_PX = 20


def _muscle_reference(
    source: np.ndarray, prev: np.ndarray, band: int, tendon: TendonColour | None, fallback: ColourReference | None
) -> tuple[ColourReference, bool]:
    """The muscle colour inside the previous outline, away from its border and its tendon.

    Returns the reference and whether it was measured (``False``: the
    fallback, at a tendinous end where too little muscle is left to measure).
    """
    core = ndimage.binary_erosion(prev, _disk(band))
    if tendon is not None:
        pale = lab_distance_below(source, tendon.mean_lab, tendon.distance)
        muscle = prev & ~ndimage.binary_dilation(pale, _disk(1))
        core = core & muscle
        if core.sum() < MIN_REFERENCE_PX:
            core = ndimage.binary_erosion(prev, _disk(1)) & muscle
    if core.sum() >= MIN_REFERENCE_PX:
        return colour_reference(source, core), True
    if fallback is not None:
        return fallback, False
    return colour_reference(source, prev), False


def _grow(prev, prev_rival, targets, colour_ok, free, reach, params, lab):
    """The new outline within ``reach`` px of the previous one: (component, rival's new area, spill)."""
    banded = ndimage.binary_dilation(targets, _disk(reach))
    allowed = banded & free
    beyond_band = colour_ok & ~banded
    accepted = colour_ok & allowed
    rival_new = None
    if prev_rival is not None:
        joined = _components_touching(accepted, targets)
        nearer_prev = ndimage.distance_transform_edt(~prev) <= ndimage.distance_transform_edt(~prev_rival)
        rival_new = _components_touching(joined & ~nearer_prev, prev_rival)
        accepted = joined & nearer_prev
    component = best_component(accepted, prev, min_containment=params.min_overlap)
    if lab is not None and component.any():
        snap_allowed = allowed if rival_new is None else allowed & ~rival_new
        component = best_component(_snap(component, lab, snap_allowed, reach), prev)
    if params.neck_px > 0 and component.any():
        component = cut_necks(component, prev, params.neck_px)
    if component.any():
        filled = ndimage.binary_fill_holes(component)
        component = fill_small_holes(component, filled, params.fill_holes_px)
    return component, rival_new, _spill(component, beyond_band)


def propagate_outline(
    image: np.ndarray,
    previous: SliceOutline,
    *,
    threshold: Threshold = DEFAULT_THRESHOLD,
    params: PropagateParams = PropagateParams(),
    reference: ColourReference | None = None,
    previous_image: np.ndarray | None = None,
    exclude: np.ndarray | None = None,
    barriers: tuple = (),
    slice_index: int = -1,
    tendon: TendonColour | None = None,
    fallback_reference: ColourReference | None = None,
    rival: np.ndarray | None = None,
) -> PropagationStep:
    """Carry ``previous`` (an outline of the neighbouring slice) onto ``image``.

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray
        The slice to outline.
    previous : SliceOutline
        The muscle's outline on the neighbouring slice.
    threshold : Threshold
        The colour threshold; a Lab or neighbourhood threshold measures its
        reference colour inside the previous outline (away from its border
        and from tendon-coloured pixels) on ``previous_image``, the previous
        slice, unless ``reference`` is given (without either, on this slice).
    params : PropagateParams
    exclude : (H, W) bool ndarray, optional
        Pixels that belong to another muscle on this slice.
    barriers : sequence of (N, 2) polylines
        Cut lines (x, y) the outline may not cross; the side overlapping the
        previous outline is kept.
    tendon : TendonColour, optional
        The user's tendon sample: tendon-coloured pixels are accepted too
        (so propagation carries on into a tendinous end) and make the new
        outline's tendon part.
    fallback_reference : ColourReference, optional
        The muscle colour to use when the previous outline holds too little
        muscle-coloured area to measure it (an end that is nearly all
        tendon); typically the last one measured.
    rival : (H, W) bool ndarray, optional
        The area of a touching neighbour on the previous slice, the side a
        cut removed. Where the threshold joins the two, each pixel goes to
        the nearer of the previous outline and the rival, so the shared
        border follows the cut from slice to slice; the rival's new area is
        returned in ``PropagationStep.rival``.

    Returns
    -------
    PropagationStep
        ``outline`` is ``None`` when propagation stopped; ``message`` says why.
    """
    image = check_image(image)
    shape = image.shape[:2]
    prev_full = rasterize(previous, shape)
    if not prev_full.any():
        raise MuscleBenchError("the previous outline is empty (or outside the image): nothing to propagate")
    rival_full = None
    if rival is not None:
        rival_full = np.asarray(rival, bool)
        if rival_full.shape != shape:
            raise MuscleBenchError(f"the rival mask is {rival_full.shape}, the slice {shape}")
        rival_full = rival_full & ~prev_full
        if not rival_full.any():
            rival_full = None
    band = params.band_px
    rows, cols = window_around(prev_full if rival_full is None else prev_full | rival_full, band + 8, shape)
    frame = Frame(cols.start, rows.start, (rows.stop - rows.start, cols.stop - cols.start))
    prev = prev_full[rows, cols]
    prev_rival = rival_full[rows, cols] if rival_full is not None else None
    filtered = filtered_window(image, rows, cols, threshold.prefilter)
    measured = None
    if reference is None and threshold.needs_reference:
        source = (
            filtered
            if previous_image is None
            else filtered_window(check_image(previous_image), rows, cols, threshold.prefilter)
        )
        reference, was_measured = _muscle_reference(source, prev, band, tendon, fallback_reference)
        measured = reference if was_measured else None
    free = np.ones(prev.shape, bool)
    if exclude is not None:
        free &= ~np.asarray(exclude, bool)[rows, cols]
    for line in barriers:
        free &= ~polyline_mask(check_polyline(line), frame)
    colour_ok, pale = accept_with_tendon(filtered, threshold, reference, tendon)
    lab = rgb_to_lab(filtered) if params.snap else None
    targets = prev if prev_rival is None else prev | prev_rival
    # A border that spills into muscle-coloured pixels beyond the band may be
    # a thin seam the blur let through: try once more with a 1 px band
    # before concluding the muscle ended.
    for reach in (band, 1) if band > 1 else (band,):
        component, rival_new, spill = _grow(prev, prev_rival, targets, colour_ok, free, reach, params, lab)
        if spill <= params.max_spill:
            break
    area = float(component.sum())
    overlap = _containment(component, prev)
    k = f"slice {slice_index}" if slice_index >= 0 else "the slice"

    def stopped(message: str) -> PropagationStep:
        return PropagationStep(slice_index, None, overlap, area, message, measured)

    if area < params.min_area_px:
        return stopped(f"{k}: no muscle left near the previous outline (the muscle ended); stopped")
    prev_area = float(prev.sum())
    if area > params.max_growth * prev_area + params.min_area_px:
        return stopped(
            f"{k}: the outline would grow from {prev_area:.0f} to {area:.0f} px (the muscle ended and "
            "the threshold found another structure); stopped"
        )
    if spill > params.max_spill:
        return stopped(
            f"{k}: {100 * spill:.0f}% of the outline's border runs on into muscle-coloured pixels beyond "
            "the band (the muscle ended beside another structure); stopped"
        )
    if overlap < params.min_overlap:
        return stopped(
            f"{k}: overlap with the previous outline {overlap:.2f} is below {params.min_overlap:.2f} "
            "(the muscle ended or split); stopped"
        )
    if tendon is not None:
        tendon_mask = pale & component
    elif previous.tendon:
        tendon_mask = rasterize_tendon(previous, shape)[rows, cols] & component
    else:
        tendon_mask = None
    outline = SliceOutline(
        regions=frame.regions(component),
        tendon=frame.regions(tendon_mask) if tendon_mask is not None and tendon_mask.any() else [],
        status="propagated",
        author=default_author(),
        time=now_stamp(),
    )
    rival_out = None
    if rival_new is not None and rival_new.any():
        rival_out = np.zeros(shape, bool)
        rival_out[rows, cols] = rival_new & ~component
    return PropagationStep(
        slice_index,
        outline,
        overlap,
        area,
        f"{k}: propagated (overlap {overlap:.2f}, spill {spill:.2f})",
        measured,
        rival_out,
    )


def slice_report(
    step_slice: int,
    outline: SliceOutline | None,
    status: str,
    pixel_mm: float,
    message: str,
    overlap: float | None = None,
) -> dict:
    return {
        "slice": int(step_slice),
        "area_mm2": round(float(outline.area_px) * pixel_mm**2, 3) if outline is not None else 0.0,
        "points": int(outline.n_points) if outline is not None else 0,
        "status": status,
        "overlap": None if overlap is None else round(float(overlap), 4),
        "message": message,
    }


def other_muscles_mask(study, k: int, others) -> np.ndarray | None:
    """Union of the outlines of other muscles (``MuscleOutlines``) on slice ``k``."""
    mask = None
    for o in others:
        s = o.slices.get(int(k))
        if s is not None:
            m = rasterize(s, study.shape)
            mask = m if mask is None else (mask | m)
    return mask


def propagate_muscle(
    study,
    outlines: MuscleOutlines,
    *,
    start: int,
    stop: int,
    threshold: Threshold = DEFAULT_THRESHOLD,
    params: PropagateParams = PropagateParams(),
    others=(),
    barriers: tuple = (),
    overwrite_edited: bool = False,
    tendon: TendonColour | None = None,
    reference: ColourReference | None = None,
    rival: np.ndarray | None = None,
) -> tuple[MuscleOutlines, list[dict]]:
    """Propagate the outline of slice ``start`` slice by slice towards ``stop`` (inclusive).

    Slices already ``"edited"`` by a user are not overwritten (propagation
    stops before them) unless ``overwrite_edited``. ``others`` are outlines
    of other muscles, used as barriers on each slice.

    Parameters
    ----------
    tendon : TendonColour, optional
        The user's tendon sample (see :func:`propagate_outline`).
    reference : ColourReference, optional
        The muscle colour to fall back on where an outline is nearly all
        tendon (e.g. the seed's); each slice's measured colour replaces it
        for the next.
    rival : (H, W) bool ndarray, optional
        A touching neighbour's area on slice ``start`` (the side a cut
        removed), tracked along so the shared border follows the cut.

    Returns
    -------
    (MuscleOutlines, list of dict)
        The new outlines and one report per slice visited:
        ``{"slice", "area_mm2", "points", "status", "overlap", "message"}``;
        the last has status ``"stopped"`` when propagation stopped early.
    """
    if start not in outlines.slices:
        raise MuscleBenchError(f"{outlines.muscle} has no outline on slice {start} to propagate from")
    study._check_index(stop)
    step = 1 if stop >= start else -1
    reports = []
    current = outlines
    fallback = reference
    for k in range(start + step, stop + step, step):
        existing = current.slices.get(k)
        if existing is not None and existing.status == "edited" and not overwrite_edited:
            reports.append(
                slice_report(k, existing, "stopped", study.pixel_mm, f"slice {k} is edited by hand: kept, stopped")
            )
            break
        result = propagate_outline(
            study.image(k),
            current.slices[k - step],
            threshold=threshold,
            params=params,
            previous_image=study.image(k - step),
            exclude=other_muscles_mask(study, k, others),
            barriers=barriers,
            slice_index=k,
            tendon=tendon,
            fallback_reference=fallback,
            rival=rival,
        )
        if result.measured_reference is not None:
            fallback = result.measured_reference
        if not result.ok:
            reports.append(slice_report(k, None, "stopped", study.pixel_mm, result.message, result.overlap))
            break
        rival = result.rival
        current = current.with_slice(k, result.outline)
        reports.append(slice_report(k, result.outline, "propagated", study.pixel_mm, result.message, result.overlap))
    return current, reports

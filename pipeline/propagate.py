"""Propagation and interpolation of outlines along the stack (SPEC section 3).

Beyond the thesis, because this is where the days go:

* :func:`propagate_outline` carries an outline to the neighbouring slice: the
  slice is re-thresholded only within a band around the previous outline
  (a muscle's border moves a few pixels between slices 4 mm apart), the
  component that overlaps the previous outline most is kept, and its border
  is snapped to the colour edge (border pixels go to whichever of the
  inside and outside colours they are closer to). Another muscle's outline
  on that slice, and cut lines the user drew, are barriers. When the
  overlap with the previous outline falls below a ratio, the muscle ended or
  split, and propagation stops with a message.
* :func:`interpolate_outlines` fills the slices between two outlined ones by
  shape-based interpolation of signed distance fields.

:func:`outline_muscle_from_seed` is the whole workflow of a user: one seed
click, an optional cut on one slice, propagation both ways; it returns the
outlines and what was done per slice, and counts the user's actions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from pipeline.errors import MuscleBenchError
from pipeline.outline import (
    MuscleOutlines,
    SliceOutline,
    default_author,
    now_stamp,
    rasterize,
    rasterize_regions,
    rasterize_tendon,
    regions_from_mask,
    save_outlines,
)
from pipeline.refine import _polyline_mask, Frame, check_polyline, cut_mask
from pipeline.rough_outline import RoughOutlineParams, _fill_small_holes, check_image, filtered_window, rough_outline
from pipeline.threshold import (
    DEFAULT_THRESHOLD,
    ColourReference,
    Threshold,
    accept_pixels,
    colour_reference,
    rgb_to_lab,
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
        Snap the border to the colour edge (nearest of inside and outside colours).
    fill_holes_px : float
        Fill holes up to this area (px), as the rough outline does.
    min_area_px : float
        Stop when the new outline is smaller than this (the muscle ended).
    max_growth : float
        Stop when the outline would grow more than this factor in one slice.
    """

    band_px: int = 4
    min_overlap: float = 0.5
    snap: bool = True
    fill_holes_px: float = 400.0
    min_area_px: float = 12.0
    max_growth: float = 2.0

    def __post_init__(self) -> None:
        if not isinstance(self.band_px, int) or not 1 <= self.band_px <= 100:
            raise MuscleBenchError(f"band_px must be an integer from 1 to 100, got {self.band_px!r}")
        if not 0 <= self.min_overlap < 1:
            raise MuscleBenchError(f"min_overlap must be a ratio in [0, 1), got {self.min_overlap!r}")
        if not self.fill_holes_px >= 0 or not self.min_area_px >= 0:
            raise MuscleBenchError("fill_holes_px and min_area_px must be non-negative")


@dataclass(frozen=True)
class PropagationStep:
    """What happened on one slice: the new outline (``None`` when stopped) and why."""

    slice: int
    outline: SliceOutline | None
    overlap: float
    area_px: float
    message: str

    @property
    def ok(self) -> bool:
        return self.outline is not None


def _disk(radius: int) -> np.ndarray:
    r = int(radius)
    y, x = np.ogrid[-r:r + 1, -r:r + 1]
    return x * x + y * y <= r * r + r


def _window(previous: np.ndarray, margin: int, shape) -> tuple[slice, slice]:
    rows = np.flatnonzero(previous.any(axis=1))
    cols = np.flatnonzero(previous.any(axis=0))
    h, w = shape
    return (slice(max(rows[0] - margin, 0), min(rows[-1] + margin + 1, h)),
            slice(max(cols[0] - margin, 0), min(cols[-1] + margin + 1, w)))


def _overlap(a: np.ndarray, b: np.ndarray) -> float:
    total = int(a.sum()) + int(b.sum())
    return 2.0 * int(np.count_nonzero(a & b)) / total if total else 0.0


def _containment(new: np.ndarray, prev: np.ndarray) -> float:
    """Fraction of the new outline lying on the previous one (a tapering muscle keeps it near 1)."""
    n = int(new.sum())
    return int(np.count_nonzero(new & prev)) / n if n else 0.0


def _best_component(mask: np.ndarray, previous: np.ndarray) -> np.ndarray:
    labels, n = ndimage.label(mask)
    if n == 0:
        return mask
    votes = np.bincount(labels[previous], minlength=n + 1)
    votes[0] = 0
    if votes.max() == 0:
        return np.zeros_like(mask)
    return labels == int(np.argmax(votes))


def _snap(component: np.ndarray, lab: np.ndarray, allowed: np.ndarray, band_px: int) -> np.ndarray:
    """Give border pixels to the nearer of the inside and outside mean colours."""
    inner = ndimage.binary_erosion(component, _disk(2))
    outer_ring = ndimage.binary_dilation(component, _disk(band_px)) & ~ndimage.binary_dilation(component, _disk(1))
    if inner.sum() < 10 or outer_ring.sum() < 10:
        return component
    inside = lab[inner].mean(axis=0)
    outside = lab[outer_ring & ~allowed].mean(axis=0) if (outer_ring & ~allowed).sum() >= 10 else lab[outer_ring].mean(axis=0)
    ring = ndimage.binary_dilation(component, _disk(2)) & ~inner
    d_in = ((lab - inside) ** 2).sum(axis=-1)
    d_out = ((lab - outside) ** 2).sum(axis=-1)
    closer = d_in <= d_out
    return (inner | (ring & closer)) & allowed | (component & ~ring)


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
        reference colour inside the previous outline (away from its border)
        on ``previous_image``, the previous slice, unless ``reference`` is
        given (without either, on this slice).
    params : PropagateParams
    exclude : (H, W) bool ndarray, optional
        Pixels that belong to another muscle on this slice.
    barriers : sequence of (N, 2) polylines
        Cut lines (x, y) the outline may not cross; the side overlapping the
        previous outline is kept.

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
    band = params.band_px
    rows, cols = _window(prev_full, band + 8, shape)
    frame = Frame(cols.start, rows.start, (rows.stop - rows.start, cols.stop - cols.start))
    prev = prev_full[rows, cols]
    filtered = filtered_window(image, rows, cols, threshold.prefilter)
    if reference is None and threshold.needs_reference:
        core = ndimage.binary_erosion(prev, _disk(band))
        source = filtered if previous_image is None else filtered_window(check_image(previous_image), rows, cols, threshold.prefilter)
        reference = colour_reference(source, core if core.sum() >= 20 else prev)
    allowed = ndimage.binary_dilation(prev, _disk(band))
    if exclude is not None:
        allowed &= ~np.asarray(exclude, bool)[rows, cols]
    for line in barriers:
        allowed &= ~_polyline_mask(check_polyline(line), frame)
    accepted = accept_pixels(filtered, threshold, reference) & allowed
    component = _best_component(accepted, prev)
    if params.snap and component.any():
        lab = rgb_to_lab(filtered)
        component = _best_component(_snap(component, lab, allowed, band), prev)
    if component.any():
        filled = ndimage.binary_fill_holes(component)
        component = _fill_small_holes(component, filled, params.fill_holes_px)
    area = float(component.sum())
    overlap = _containment(component, prev)
    k = f"slice {slice_index}" if slice_index >= 0 else "the slice"
    if area < params.min_area_px:
        return PropagationStep(slice_index, None, overlap, area, f"{k}: no muscle left near the previous outline (the muscle ended); stopped")
    prev_area = float(prev.sum())
    if area > params.max_growth * prev_area + params.min_area_px:
        return PropagationStep(
            slice_index, None, overlap, area,
            f"{k}: the outline would grow from {prev_area:.0f} to {area:.0f} px (the muscle ended and the threshold "
            "found another structure); stopped",
        )
    if overlap < params.min_overlap:
        return PropagationStep(
            slice_index, None, overlap, area,
            f"{k}: overlap with the previous outline {overlap:.2f} is below {params.min_overlap:.2f} (the muscle ended or split); stopped",
        )
    tendon = None
    if previous.tendon:
        tendon = rasterize_tendon(previous, shape)[rows, cols] & component
    regions = frame.regions(component)
    outline = SliceOutline(
        regions=regions,
        tendon=frame.regions(tendon) if tendon is not None and tendon.any() else [],
        status="propagated", author=default_author(), time=now_stamp(),
    )
    return PropagationStep(slice_index, outline, overlap, area, f"{k}: propagated (overlap {overlap:.2f})")


def _slice_report(step_slice: int, outline: SliceOutline | None, status: str, pixel_mm: float, message: str,
                  overlap: float | None = None) -> dict:
    return {
        "slice": int(step_slice),
        "area_mm2": round(float(outline.area_px) * pixel_mm ** 2, 3) if outline is not None else 0.0,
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
) -> tuple[MuscleOutlines, list[dict]]:
    """Propagate the outline of slice ``start`` slice by slice towards ``stop`` (inclusive).

    Slices already ``"edited"`` by a user are not overwritten (propagation
    stops before them) unless ``overwrite_edited``. ``others`` are outlines
    of other muscles, used as barriers on each slice.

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
    for k in range(start + step, stop + step, step):
        existing = current.slices.get(k)
        if existing is not None and existing.status == "edited" and not overwrite_edited:
            reports.append(_slice_report(k, existing, "stopped", study.pixel_mm, f"slice {k} is edited by hand: kept, stopped"))
            break
        result = propagate_outline(
            study.image(k), current.slices[k - step], threshold=threshold, params=params,
            previous_image=study.image(k - step),
            exclude=other_muscles_mask(study, k, others), barriers=barriers, slice_index=k,
        )
        if not result.ok:
            reports.append(_slice_report(k, None, "stopped", study.pixel_mm, result.message, result.overlap))
            break
        current = current.with_slice(k, result.outline)
        reports.append(_slice_report(k, result.outline, "propagated", study.pixel_mm, result.message, result.overlap))
    return current, reports


# -- interpolation ---------------------------------------------------------------
def signed_distance(mask: np.ndarray) -> np.ndarray:
    """Signed distance (px) to the border of ``mask``: negative inside, positive outside."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        return np.full(mask.shape, np.inf, np.float32)
    inside = ndimage.distance_transform_edt(mask)
    outside = ndimage.distance_transform_edt(~mask)
    return (outside - inside).astype(np.float32) + np.where(mask, 0.5, -0.5).astype(np.float32)


def interpolate_masks(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """Shape-based interpolation: the zero level of ``(1 - t) sdf(a) + t sdf(b)``."""
    return ((1.0 - t) * signed_distance(a) + t * signed_distance(b)) < 0


def interpolate_outlines(outlines: MuscleOutlines, shape: tuple[int, int], *,
                         pixel_mm: float = 1.0) -> tuple[MuscleOutlines, list[dict]]:
    """Fill the slices between consecutive outlined slices by shape-based interpolation.

    Key slices are those with an outline that is not ``"interpolated"``;
    every slice strictly between two keys that has no outline, or an
    interpolated one, gets the interpolated outline (and tendon).

    Returns the new outlines and one report per filled slice.
    """
    keys = sorted(k for k, s in outlines.slices.items() if s.status != "interpolated")
    if len(keys) < 2:
        raise MuscleBenchError(f"{outlines.muscle}: interpolation needs outlines on at least two slices, got {len(keys)}")
    current = outlines
    reports = []
    for ka, kb in zip(keys[:-1], keys[1:]):
        if kb - ka < 2:
            continue
        sa, sb = outlines.slices[ka], outlines.slices[kb]
        full_a, full_b = rasterize(sa, shape), rasterize(sb, shape)
        union = full_a | full_b
        if not union.any():
            continue
        rows, cols = _window(union, 3, shape)
        frame = Frame(cols.start, rows.start, (rows.stop - rows.start, cols.stop - cols.start))
        ma, mb = full_a[rows, cols], full_b[rows, cols]
        da, db = signed_distance(ma), signed_distance(mb)
        ta, tb = rasterize_tendon(sa, shape)[rows, cols], rasterize_tendon(sb, shape)[rows, cols]
        dta = signed_distance(ta) if ta.any() else None
        dtb = signed_distance(tb) if tb.any() else None
        for k in range(ka + 1, kb):
            existing = current.slices.get(k)
            if existing is not None and existing.status != "interpolated":
                continue
            t = (k - ka) / (kb - ka)
            mask = ((1 - t) * da + t * db) < 0
            if not mask.any():
                reports.append(_slice_report(k, None, "empty", pixel_mm, f"slice {k}: interpolation is empty"))
                continue
            tendon = []
            if dta is not None or dtb is not None:
                big = np.float32(1e6)
                tm = ((1 - t) * (dta if dta is not None else big) + t * (dtb if dtb is not None else big)) < 0
                tendon = frame.regions(tm & mask) if (tm & mask).any() else []
            outline = SliceOutline(regions=frame.regions(mask), tendon=tendon, status="interpolated",
                                   author=default_author(), time=now_stamp())
            current = current.with_slice(k, outline)
            reports.append(_slice_report(k, outline, "interpolated", pixel_mm, f"slice {k}: interpolated between {ka} and {kb}"))
    return current, reports


# -- the workflow ---------------------------------------------------------------------
@dataclass(frozen=True)
class SeedWorkflowResult:
    """Outlines made from one seed, per-slice reports and the user actions it took."""

    outlines: MuscleOutlines
    reports: list
    actions: int
    action_log: list = field(default_factory=list)


def outline_muscle_from_seed(
    study,
    muscle: str,
    seed: dict,
    *,
    threshold: Threshold = DEFAULT_THRESHOLD,
    rough: RoughOutlineParams | None = None,
    params: PropagateParams = PropagateParams(),
    cut: tuple | None = None,
    others=(),
    save: bool = True,
) -> SeedWorkflowResult:
    """Outline a whole muscle as a user would: one seed click, propagation both ways.

    Parameters
    ----------
    study : Study
    muscle : str
    seed : dict
        ``{"slice": k, "x": col, "y": row}``, the click.
    threshold, rough, params
        The threshold, rough-outline and propagation options.
    cut : (slice, polyline, keep_xy), optional
        One cut the user draws on ``slice`` across the join with a touching
        muscle, keeping the side of point ``keep_xy``. The cut applies when
        propagation reaches that slice (or at once on the seed slice); the
        line then stays a barrier for the following slices.
    others : sequence of MuscleOutlines
        Muscles outlined already: their outlines are barriers.
    save : bool
        Write ``outlines/<muscle>.json`` at the end.

    Returns
    -------
    SeedWorkflowResult
        ``actions`` counts the seed click, each propagation command and the cut.
    """
    from pipeline.refine import cut_outline

    rough = rough or RoughOutlineParams(threshold=threshold)
    k0 = int(seed["slice"])
    log = [f"seed click on slice {k0} at ({seed['x']}, {seed['y']})"]
    first = rough_outline(study.image(k0), (seed["x"], seed["y"]), params=rough)
    exclude = other_muscles_mask(study, k0, others)
    outline = first.outline
    if exclude is not None:
        mask = rasterize(outline, study.shape) & ~exclude
        outline = SliceOutline(regions=regions_from_mask(_best_component(mask, mask)), status="edited",
                               author=outline.author, time=outline.time)
    outlines = MuscleOutlines(muscle, {k0: outline})
    reports = [_slice_report(k0, outline, "edited", study.pixel_mm, f"slice {k0}: rough outline from the seed")]
    cut_slice = int(cut[0]) if cut is not None else None
    barriers: tuple = ()
    if cut_slice == k0:
        outline = cut_outline(outline, cut[1], cut[2])
        outlines = outlines.with_slice(k0, outline)
        barriers = (np.asarray(cut[1], float),)
        log.append(f"cut on slice {k0}")
        reports[-1] = _slice_report(k0, outline, "edited", study.pixel_mm, f"slice {k0}: rough outline, cut")
    for stop in (study.n_slices - 1, 0):
        if stop == k0:
            continue
        log.append(f"propagate from {k0} to {stop}")
        outlines, part = _propagate_with_cut(study, outlines, k0, stop, threshold, params, others, barriers, cut, log)
        reports.extend(part)
    if save:
        save_outlines(study, outlines)
    reports.sort(key=lambda r: r["slice"])
    return SeedWorkflowResult(outlines, reports, len(log), log)


def _propagate_with_cut(study, outlines, start, stop, threshold, params, others, barriers, cut, log):
    """Propagate; if a pending cut lies on the way, stop there, cut, then carry on with its line as a barrier."""
    from pipeline.refine import cut_outline

    step = 1 if stop > start else -1
    cut_slice = int(cut[0]) if cut is not None else None
    pending = cut_slice is not None and not barriers and (cut_slice - start) * step > 0 and (stop - cut_slice) * step >= 0
    if not pending:
        return propagate_muscle(study, outlines, start=start, stop=stop, threshold=threshold, params=params,
                                others=others, barriers=barriers)
    outlines, reports = propagate_muscle(study, outlines, start=start, stop=cut_slice, threshold=threshold,
                                         params=params, others=others, barriers=barriers)
    if cut_slice not in outlines.slices or (reports and reports[-1]["status"] == "stopped"):
        return outlines, reports
    cut_done = cut_outline(outlines.slices[cut_slice], cut[1], cut[2])
    outlines = outlines.with_slice(cut_slice, cut_done)
    log.append(f"cut on slice {cut_slice}")
    reports[-1] = _slice_report(cut_slice, cut_done, "edited", study.pixel_mm, f"slice {cut_slice}: propagated, then cut")
    if cut_slice != stop:
        log.append(f"propagate from {cut_slice} to {stop}")
        outlines, more = propagate_muscle(study, outlines, start=cut_slice, stop=stop, threshold=threshold,
                                          params=params, others=others, barriers=(np.asarray(cut[1], float),))
        reports.extend(more)
    return outlines, reports

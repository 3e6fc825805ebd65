"""A user's whole workflow on one muscle: one seed click, an optional cut on one
slice, propagation both ways; it returns the outlines and what was done per
slice, and counts the user's actions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.io.outlines import (
    MuscleOutlines,
    SliceOutline,
    save_outlines,
)
from pipeline.outline.frame import Frame
from pipeline.outline.propagate import (
    PropagateParams,
    best_component,
    other_muscles_mask,
    propagate_muscle,
    slice_report,
)
from pipeline.outline.raster import outline_from_mask, rasterize, rasterize_tendon
from pipeline.outline.refine import check_polyline, cut_mask, polyline_mask
from pipeline.outline.rough import (
    RoughOutlineParams,
    check_seed,
    rough_outline,
)
from pipeline.outline.threshold import (
    DEFAULT_THRESHOLD,
    Threshold,
    sample_tendon_colour,
)


@dataclass(frozen=True)
class SeedWorkflowResult:
    """Outlines made from one seed, per-slice reports and the user actions it took."""

    outlines: MuscleOutlines
    reports: list
    actions: int
    action_log: list = field(default_factory=list)


def cut_keeping(
    outline: SliceOutline, polyline, keep: np.ndarray, shape: tuple[int, int]
) -> tuple[SliceOutline, np.ndarray]:
    """Cut ``outline`` along ``polyline``, keeping the side that overlaps ``keep`` most.

    The cut a user draws on a propagated slice: the side to keep is the one
    that continues the muscle's outline of the previous slice (``keep``, an
    ``(H, W)`` bool mask). Returns the cut outline (status ``"edited"``) and
    the removed side as an ``(H, W)`` bool mask, the touching neighbour to
    track along (the ``rival`` of :func:`propagate_outline`).
    """
    p = check_polyline(polyline)
    mask = rasterize(outline, shape)
    line = polyline_mask(p, Frame(0, 0, tuple(shape)))
    kept = cut_mask(mask, line, np.asarray(keep, bool) & mask)
    if not kept.any() or kept.sum() == mask.sum():
        raise MuscleBenchError("the cut line does not divide the outline; draw it across the whole join")
    tendon = rasterize_tendon(outline, shape) & kept if outline.tendon else None
    return outline_from_mask(kept, tendon_mask=tendon, status="edited"), mask & ~kept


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
    tendon_sample: dict | None = None,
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
        muscle. On the seed's slice the side of ``keep_xy`` (default: the
        seed) is kept; on another slice, reached by propagation, the side
        that continues the previous slice's outline (``keep_xy`` may be
        ``None``). From there on, the removed side is tracked along as the
        touching neighbour, so the shared border follows the cut.
    others : sequence of MuscleOutlines
        Muscles outlined already: their outlines are barriers.
    save : bool
        Write ``outlines/<muscle>.json`` at the end.
    tendon_sample : dict, optional
        ``{"slice": k, "x": col, "y": row}``, a click on the muscle's lighter
        tendon (any slice): tendon-coloured pixels are accepted as well,
        which carries the outline into the tendinous ends, and mark its
        tendon part.

    Returns
    -------
    SeedWorkflowResult
        ``actions`` counts the user's actions: the seed click, the tendon
        sample, each propagation command and the cut.
    """
    rough = rough or RoughOutlineParams(threshold=threshold)
    shape = study.shape
    log: list[str] = []
    tendon = None
    if tendon_sample is not None:
        kt = int(tendon_sample["slice"])
        study._check_index(kt)
        tendon = sample_tendon_colour(
            study.image(kt), (tendon_sample["x"], tendon_sample["y"]), prefilter=rough.threshold.prefilter
        )
        log.append(f"tendon colour sample on slice {kt} at ({tendon_sample['x']}, {tendon_sample['y']})")
    k0 = int(seed["slice"])
    log.insert(0, f"seed click on slice {k0} at ({seed['x']}, {seed['y']})")
    first = rough_outline(study.image(k0), (seed["x"], seed["y"]), params=rough, tendon=tendon)
    exclude = other_muscles_mask(study, k0, others)
    outline = first.outline
    if exclude is not None:
        mask = rasterize(outline, shape) & ~exclude
        tendon_mask = rasterize_tendon(outline, shape) if outline.tendon else None
        outline = outline_from_mask(best_component(mask, mask), tendon_mask=tendon_mask, status="edited")
    outlines = MuscleOutlines(muscle, {k0: outline})
    reports = [slice_report(k0, outline, "edited", study.pixel_mm, f"slice {k0}: rough outline from the seed")]
    cut_slice = int(cut[0]) if cut is not None else None
    rival = None
    if cut is not None and cut_slice == k0:
        keep_xy = cut[2] if len(cut) > 2 and cut[2] is not None else (seed["x"], seed["y"])
        keep = np.zeros(shape, bool)
        r, c = check_seed(shape, keep_xy)
        keep[r, c] = True
        outline, rival = cut_keeping(outline, cut[1], keep, shape)
        outlines = outlines.with_slice(k0, outline)
        log.append(f"cut on slice {k0}")
        reports[-1] = slice_report(k0, outline, "edited", study.pixel_mm, f"slice {k0}: rough outline, cut")
    options = dict(threshold=threshold, params=params, others=others, tendon=tendon, reference=first.reference)
    for stop in (study.n_slices - 1, 0):
        if stop == k0:
            continue
        log.append(f"propagate from {k0} to {stop}")
        pending = cut if cut_slice is not None and cut_slice != k0 and (cut_slice - k0) * (stop - k0) > 0 else None
        outlines, part = _propagate_with_cut(study, outlines, k0, stop, pending, rival, options, log)
        reports.extend(part)
    if save:
        save_outlines(study, outlines)
    reports.sort(key=lambda r: r["slice"])
    return SeedWorkflowResult(outlines, reports, len(log), log)


def _propagate_with_cut(study, outlines, start, stop, cut, rival, options, log):
    """Propagate; if a pending cut lies on the way, stop there, cut, then carry on tracking the removed side."""
    if cut is None:
        return propagate_muscle(study, outlines, start=start, stop=stop, rival=rival, **options)
    cut_slice = int(cut[0])
    outlines, reports = propagate_muscle(study, outlines, start=start, stop=cut_slice, rival=rival, **options)
    if cut_slice not in outlines.slices or (reports and reports[-1]["status"] == "stopped"):
        return outlines, reports
    step = 1 if cut_slice > start else -1
    keep = rasterize(outlines.slices[cut_slice - step], study.shape)
    cut_done, rival = cut_keeping(outlines.slices[cut_slice], cut[1], keep, study.shape)
    outlines = outlines.with_slice(cut_slice, cut_done)
    log.append(f"cut on slice {cut_slice}")
    reports[-1] = slice_report(
        cut_slice, cut_done, "edited", study.pixel_mm, f"slice {cut_slice}: propagated, then cut"
    )
    if cut_slice != stop:
        log.append(f"propagate from {cut_slice} to {stop}")
        outlines, more = propagate_muscle(study, outlines, start=cut_slice, stop=stop, rival=rival, **options)
        reports.extend(more)
    return outlines, reports

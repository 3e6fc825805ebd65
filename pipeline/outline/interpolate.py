"""Interpolation of outlines between outlined slices: shape-based, by signed distance fields."""

from __future__ import annotations

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.geometry import signed_distance
from pipeline.io.outlines import (
    MuscleOutlines,
    SliceOutline,
    default_author,
    now_stamp,
)
from pipeline.outline.frame import Frame
from pipeline.outline.propagate import slice_report, window_around
from pipeline.outline.raster import rasterize, rasterize_tendon


def interpolate_masks(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """Shape-based interpolation: the zero level of ``(1 - t) sdf(a) + t sdf(b)``."""
    return ((1.0 - t) * signed_distance(a, at_pixel_edges=True) + t * signed_distance(b, at_pixel_edges=True)) < 0


def interpolate_outlines(
    outlines: MuscleOutlines, shape: tuple[int, int], *, pixel_mm: float = 1.0
) -> tuple[MuscleOutlines, list[dict]]:
    """Fill the slices between consecutive outlined slices by shape-based interpolation.

    Key slices are those with an outline that is not ``"interpolated"``;
    every slice strictly between two keys that has no outline, or an
    interpolated one, gets the interpolated outline (and tendon).

    Returns the new outlines and one report per filled slice.
    """
    keys = sorted(k for k, s in outlines.slices.items() if s.status != "interpolated")
    if len(keys) < 2:
        raise MuscleBenchError(
            f"{outlines.muscle}: interpolation needs outlines on at least two slices, got {len(keys)}"
        )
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
        rows, cols = window_around(union, 3, shape)
        frame = Frame(cols.start, rows.start, (rows.stop - rows.start, cols.stop - cols.start))
        ma, mb = full_a[rows, cols], full_b[rows, cols]
        da, db = signed_distance(ma, at_pixel_edges=True), signed_distance(mb, at_pixel_edges=True)
        ta, tb = rasterize_tendon(sa, shape)[rows, cols], rasterize_tendon(sb, shape)[rows, cols]
        dta = signed_distance(ta, at_pixel_edges=True) if ta.any() else None
        dtb = signed_distance(tb, at_pixel_edges=True) if tb.any() else None
        for k in range(ka + 1, kb):
            existing = current.slices.get(k)
            if existing is not None and existing.status != "interpolated":
                continue
            t = (k - ka) / (kb - ka)
            mask = ((1 - t) * da + t * db) < 0
            if not mask.any():
                reports.append(slice_report(k, None, "empty", pixel_mm, f"slice {k}: interpolation is empty"))
                continue
            tendon = []
            if dta is not None or dtb is not None:
                big = np.float32(1e6)
                tm = ((1 - t) * (dta if dta is not None else big) + t * (dtb if dtb is not None else big)) < 0
                tendon = frame.regions(tm & mask) if (tm & mask).any() else []
            outline = SliceOutline(
                regions=frame.regions(mask),
                tendon=tendon,
                status="interpolated",
                author=default_author(),
                time=now_stamp(),
            )
            current = current.with_slice(k, outline)
            reports.append(
                slice_report(k, outline, "interpolated", pixel_mm, f"slice {k}: interpolated between {ka} and {kb}")
            )
    return current, reports

"""Outlines against the phantom's ground truth: Dice and contour distance.

The phantom (SPEC section 9) knows every muscle's label image, so the
outlining tools are measured, not guessed: per slice the Dice coefficient of
the filled outline against the truth, and the mean distance between their
borders in mm; per muscle the mean and worst over the slices where either
has pixels.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from pipeline.errors import MuscleBenchError


def dice(a: np.ndarray, b: np.ndarray) -> float:
    """Dice coefficient ``2|A & B| / (|A| + |B|)`` of two bool masks (1.0 when both are empty)."""
    a = np.asarray(a, bool)
    b = np.asarray(b, bool)
    if a.shape != b.shape:
        raise MuscleBenchError(f"masks differ in shape: {a.shape} and {b.shape}")
    total = int(a.sum()) + int(b.sum())
    if total == 0:
        return 1.0
    return 2.0 * int(np.count_nonzero(a & b)) / total


def _border(mask: np.ndarray) -> np.ndarray:
    return mask & ~ndimage.binary_erosion(mask, border_value=0)


def mean_contour_distance(a: np.ndarray, b: np.ndarray, *, pixel_mm: float = 1.0) -> float:
    """Symmetric mean distance (mm) between the border pixels of two masks.

    Each border pixel of one mask is measured to the nearest border pixel of
    the other; the two means are averaged. ``inf`` when exactly one mask is
    empty, 0 when both are.
    """
    a = np.asarray(a, bool)
    b = np.asarray(b, bool)
    if a.shape != b.shape:
        raise MuscleBenchError(f"masks differ in shape: {a.shape} and {b.shape}")
    if not a.any() and not b.any():
        return 0.0
    if not a.any() or not b.any():
        return float("inf")
    rows = np.flatnonzero((a | b).any(axis=1))
    cols = np.flatnonzero((a | b).any(axis=0))
    window = (slice(max(rows[0] - 2, 0), rows[-1] + 3), slice(max(cols[0] - 2, 0), cols[-1] + 3))
    ba, bb = _border(a[window]), _border(b[window])
    da = ndimage.distance_transform_edt(~bb)[ba]
    db = ndimage.distance_transform_edt(~ba)[bb]
    return float(pixel_mm) * 0.5 * (float(da.mean()) + float(db.mean()))


def evaluate_stack(outlined: np.ndarray, truth: np.ndarray, *, pixel_mm: float) -> dict:
    """Per-slice Dice and contour distance of an ``(K, H, W)`` outline stack against truth.

    Slices where neither has pixels are skipped.
    """
    if outlined.shape != truth.shape:
        raise MuscleBenchError(f"outline stack {outlined.shape} and truth {truth.shape} differ")
    per_slice = []
    for k in range(truth.shape[0]):
        a, t = outlined[k], truth[k]
        if not a.any() and not t.any():
            continue
        per_slice.append({
            "slice": k,
            "dice": dice(a, t),
            "contour_distance_mm": mean_contour_distance(a, t, pixel_mm=pixel_mm),
            "outlined": bool(a.any()),
            "in_truth": bool(t.any()),
        })
    dices = np.array([s["dice"] for s in per_slice]) if per_slice else np.array([0.0])
    dists = np.array([s["contour_distance_mm"] for s in per_slice if np.isfinite(s["contour_distance_mm"])])
    return {
        "dice_mean": float(dices.mean()),
        "dice_min": float(dices.min()),
        "mean_contour_distance_mm": float(dists.mean()) if dists.size else float("inf"),
        "slices_outlined": int(sum(s["outlined"] for s in per_slice)),
        "slices_in_truth": int(sum(s["in_truth"] for s in per_slice)),
        "slices": per_slice,
    }


def evaluate_muscle(study, muscle: str, truth=None) -> dict:
    """Evaluate ``outlines/<muscle>.json`` against the phantom truth of ``study``.

    Returns ``{"name", "dice_mean", "dice_min", "mean_contour_distance_mm",
    "slices_outlined", "slices_in_truth", "slices": [...]}``.
    """
    from pipeline.outline import outline_mask_stack
    from pipeline.phantom import load_truth

    truth = truth if truth is not None else load_truth(study)
    by_name = {m.name: m for m in truth.muscles}
    if muscle not in by_name:
        raise MuscleBenchError(f"the phantom has no muscle {muscle!r}; it has {', '.join(by_name)}")
    m = by_name[muscle]
    result = evaluate_stack(outline_mask_stack(study, muscle), truth.labels == m.label, pixel_mm=study.pixel_mm)
    return {"name": muscle, **result}

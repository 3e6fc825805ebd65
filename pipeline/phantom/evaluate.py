"""Outlines against the phantom's ground truth: Dice and contour distance.

The phantom knows every muscle's label image, so the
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
        per_slice.append(
            {
                "slice": k,
                "dice": dice(a, t),
                "contour_distance_mm": mean_contour_distance(a, t, pixel_mm=pixel_mm),
                "outlined": bool(a.any()),
                "in_truth": bool(t.any()),
            }
        )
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
    from pipeline.outline.masks import OUTLINES, MaskSource

    true = MaskSource.truth(study, muscle, truth=truth).muscle_masks()
    outlined = MaskSource(study, muscle, OUTLINES).muscle_masks()  # empty when it has no outlines yet
    result = evaluate_stack(outlined, true, pixel_mm=study.pixel_mm)
    return {"name": muscle, **result}


# -- the phantom user -----------------------------------------------------------
def tendon_click(truth, muscle: str) -> dict | None:
    """Where a user samples the muscle's tendon colour: ``{"slice", "x", "y"}``, or ``None``.

    The pixel deepest inside the tendon on the slice where the muscle's
    tendon is largest (a user clicks the middle of the plainly pale area).
    """
    m = truth.muscle(muscle)
    tendon = (truth.labels == m.label) & truth.tendon
    areas = tendon.sum(axis=(1, 2))
    if areas.max() == 0:
        return None
    k = int(np.argmax(areas))
    depth = ndimage.distance_transform_edt(np.pad(tendon[k], 1))[1:-1, 1:-1]
    row, col = np.unravel_index(int(np.argmax(depth)), depth.shape)
    return {"slice": k, "x": int(col), "y": int(row)}


def shared_border_polyline(
    labels: np.ndarray, label: int, other: int, *, points: int = 8, extend_px: float = 8.0
) -> np.ndarray:
    """A cut line along the border two labels share on one slice, reaching past both its ends.

    Where a user draws the cut between two touching muscles: along the seam
    between them, from beyond the join on one side to beyond it on the other.
    The seam's points (midpoints of the pixel edges between the two labels)
    are ordered along their principal direction, averaged into ``points``
    vertices and the ends extended by ``extend_px``.

    Returns
    -------
    (N, 2) ndarray
        The polyline, ``(x, y)`` pixels.
    """
    labels = np.asarray(labels)
    a = labels == label
    b = labels == other
    pts = []
    for axis in (0, 1):
        first = np.take(a, range(labels.shape[axis] - 1), axis=axis)
        second = np.take(b, range(1, labels.shape[axis]), axis=axis)
        for p, q in (
            (first, second),
            (np.take(b, range(labels.shape[axis] - 1), axis=axis), np.take(a, range(1, labels.shape[axis]), axis=axis)),
        ):
            r, c = np.nonzero(p & q)
            pts.append(np.column_stack([c + 0.5 * axis, r + 0.5 * (1 - axis)]))
    seam = np.concatenate(pts).astype(float)
    if len(seam) < 2:
        raise MuscleBenchError(f"labels {label} and {other} share no border on this slice")
    centre = seam.mean(axis=0)
    _, _, vt = np.linalg.svd(seam - centre, full_matrices=False)
    t = (seam - centre) @ vt[0]
    order = np.argsort(t)
    groups = np.array_split(order, min(points, len(seam)))
    line = np.array([seam[g].mean(axis=0) for g in groups if len(g)])
    if len(line) < 2:
        line = np.array([seam[order[0]], seam[order[-1]]])
    start_dir = line[0] - line[1]
    end_dir = line[-1] - line[-2]
    start = line[0] + extend_px * start_dir / max(np.linalg.norm(start_dir), 1e-9)
    end = line[-1] + extend_px * end_dir / max(np.linalg.norm(end_dir), 1e-9)
    return np.vstack([start, line, end])


def _stack(outlines, shape_kh: tuple) -> np.ndarray:
    from pipeline.outline.raster import rasterize

    stack = np.zeros(shape_kh, bool)
    for k, s in outlines.slices.items():
        if 0 <= k < shape_kh[0]:
            stack[k] = rasterize(s, shape_kh[1:])
    return stack


def _first_join(
    stack: np.ndarray, labels: np.ndarray, label: int, neighbours: list[int], k0: int, *, fraction: float = 0.05
) -> tuple[int, int] | None:
    """The first slice, walking out from ``k0``, where the outline runs into a neighbour it touches there."""

    def joined(k):
        n = int(stack[k].sum())
        if n == 0:
            return None
        own = ndimage.binary_dilation(labels[k] == label)
        counts = [
            (int((stack[k] & (labels[k] == lab)).sum()), lab)
            for lab in neighbours
            if (own & (labels[k] == lab)).sum() >= 3
        ]
        best = max(counts) if counts else (0, 0)
        return best[1] if best[0] > fraction * n else None

    if joined(k0) is not None:
        return k0, joined(k0)
    found = []
    for step in (1, -1):
        k = k0 + step
        while 0 <= k < stack.shape[0] and stack[k].any():
            lab = joined(k)
            if lab is not None:
                found.append((abs(k - k0), k, lab))
                break
            k += step
    if not found:
        return None
    _, k, lab = min(found)
    return k, lab


def outline_phantom_muscle(study, muscle: str, *, truth=None, save: bool = False, **options) -> dict:
    """Outline a phantom muscle as a user would, and measure it against the truth.

    The user's actions, each counted: one seed click (the phantom's seed),
    a click on the lighter tendon when the muscle has one
    (:func:`tendon_click`), propagation forward and backward
    (:func:`pipeline.outline.propagate.outline_muscle_from_seed`), and, when the
    outline runs into a touching muscle, one cut along their shared border
    on the first slice where it does (walking out from the seed), after
    which propagation continues from there. The truth only decides where the
    user clicks and draws, never what the algorithm does.

    Parameters
    ----------
    study : Study
        A phantom study.
    muscle : str
    truth : PhantomTruth, optional
        ``load_truth(study)`` when not given.
    save : bool
        Write the outlines to the study.
    **options
        Passed to ``outline_muscle_from_seed`` (threshold, rough, params).

    Returns
    -------
    dict
        ``{"name", "dice_mean", "dice_min", "dice_3d", "mean_contour_distance_mm",
        "slices_outlined", "slices_in_truth", "actions", "action_log", "cut_slice",
        "slices": [...]}``.
    """
    from pipeline.outline.workflow import outline_muscle_from_seed
    from pipeline.phantom.truth import load_truth

    truth = truth if truth is not None else load_truth(study)
    m = truth.muscle(muscle)
    shape_kh = (study.n_slices, *study.shape)
    click = tendon_click(truth, muscle)
    result = outline_muscle_from_seed(study, muscle, m.seed, tendon_sample=click, save=False, **options)
    stack = _stack(result.outlines, shape_kh)
    neighbours = [truth.muscle(n).label for n in m.touches]
    join = _first_join(stack, truth.labels, m.label, neighbours, int(m.seed["slice"])) if neighbours else None
    cut_slice = None
    if join is not None:
        cut_slice, other = join
        line = shared_border_polyline(truth.labels[cut_slice], m.label, other)
        result = outline_muscle_from_seed(
            study, muscle, m.seed, tendon_sample=click, save=False, cut=(cut_slice, line, None), **options
        )
        stack = _stack(result.outlines, shape_kh)
    if save:
        from pipeline.io.outlines import save_outlines

        save_outlines(study, result.outlines)
    target = truth.labels == m.label
    scores = evaluate_stack(stack, target, pixel_mm=study.pixel_mm)
    return {
        "name": muscle,
        **{k: v for k, v in scores.items() if k != "slices"},
        "dice_3d": dice(stack, target),
        "actions": result.actions,
        "action_log": list(result.action_log),
        "cut_slice": cut_slice,
        "slices": scores["slices"],
    }

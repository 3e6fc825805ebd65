"""Benchmark of the outlining pipeline: rough outline and propagation on a 2048x1216 slice.

The slice is the Visible Human arm (``shared/data``) when present, else a
synthetic slice of the same size (a dark ellipse in yellow fat). Baselines
run in the same process: scikit-image's equivalent of the rough outline
(threshold, flood fill, find contours on the whole slice) and OpenCV's
(inRange, floodFill, findContours).

Unless ``quick``, it also outlines every muscle of the default phantom the
way a user would (:func:`pipeline.phantom.evaluate.outline_phantom_muscle`: a seed
click, a tendon colour click, propagation both ways, one cut where two
muscles join) and prints the Dice table and the user's actions per muscle.

When a display is available (``make bench`` runs under Xvfb) it also drags a
vertex through the real slice editor (:func:`app.bench.outline_gui.measure_drag`)
and reports the frame times; without one it says so instead. The machine's
load average is reported with the figures: other work on the cores shows up
in every timing.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

REAL_SLICE = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "visible-female-avf1432a.png"


def _slice() -> tuple[np.ndarray, tuple[int, int], str]:
    from pipeline.io.images import load_image

    if REAL_SLICE.is_file():
        return load_image(REAL_SLICE), (390, 275), "visible-female-avf1432a (arm)"
    h, w = 1216, 2048
    yy, xx = np.mgrid[:h, :w]
    image = np.empty((h, w, 3), np.uint8)
    image[:] = (168, 146, 95)
    inside = ((xx - 420) / 100.0) ** 2 + ((yy - 380) / 140.0) ** 2 < 1
    image[inside] = (62, 37, 27)
    noise = np.random.default_rng(0).integers(-8, 9, size=image.shape)
    return np.clip(image.astype(int) + noise, 0, 255).astype(np.uint8), (420, 380), "synthetic 2048x1216"


def _best_ms(fn, repeats: int) -> float:
    fn()
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best * 1e3


def phantom_table() -> dict:
    """Per-muscle Dice (per-slice mean and 3D) and user actions on the default phantom, with a printed table."""
    import tempfile

    from pipeline.phantom.evaluate import outline_phantom_muscle
    from pipeline.phantom.generate import make_phantom_study
    from pipeline.phantom.truth import load_truth

    with tempfile.TemporaryDirectory() as tmp:
        study = make_phantom_study(Path(tmp) / "phantom", seed=0)
        truth = load_truth(study)
        rows = []
        for m in truth.muscles:
            t = time.perf_counter()
            r = outline_phantom_muscle(study, m.name, truth=truth)
            rows.append(
                {
                    "name": m.name,
                    "dice_mean": round(r["dice_mean"], 4),
                    "dice_min": round(r["dice_min"], 4),
                    "dice_3d": round(r["dice_3d"], 4),
                    "slices": f"{r['slices_outlined']}/{r['slices_in_truth']}",
                    "actions": r["actions"],
                    "cut_slice": r["cut_slice"],
                    "touches": list(m.touches),
                    "seconds": round(time.perf_counter() - t, 2),
                }
            )
    lines = [f"{'muscle':<18} {'Dice mean':>9} {'min':>6} {'3D':>6} {'slices':>7} {'actions':>7}  cut"]
    lines += [
        f"{r['name']:<18} {r['dice_mean']:>9.3f} {r['dice_min']:>6.2f} {r['dice_3d']:>6.3f} {r['slices']:>7} "
        f"{r['actions']:>7}  {'' if r['cut_slice'] is None else r['cut_slice']}"
        for r in rows
    ]
    print("\n".join(lines), file=sys.stderr)
    return {"phantom_dice": rows, "phantom_targets": {"dice_mean_alone": 0.97, "dice_mean_touching_pair": 0.93}}


def has_display() -> bool:
    """Whether Qt can open windows here: an X or Wayland display, or Qt's offscreen platform."""
    platform = os.environ.get("QT_QPA_PLATFORM", "")
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or platform in ("offscreen", "minimal")


def drag_figures(quick: bool) -> dict:
    """The slice editor's drag benchmark, or a note saying why it did not run."""
    if not has_display():
        return {
            "drag_note": "no display (DISPLAY is unset): the drag benchmark needs one; "
            "run under xvfb-run, as make bench does"
        }
    from app.bench.outline_gui import measure_drag

    try:
        drag = measure_drag(frames=30 if quick else 200)
    except Exception as exc:  # noqa: BLE001 - a benchmark reports what failed and goes on
        return {"drag_note": f"the drag benchmark failed: {type(exc).__name__}: {exc}"}
    return {**drag, "drag_note": "ok"}


def run(quick: bool = False) -> dict:
    import cv2
    from skimage.measure import find_contours
    from skimage.segmentation import flood

    from pipeline.outline.colour import rgb_to_lab
    from pipeline.outline.propagate import propagate_outline
    from pipeline.outline.rough import RoughOutlineParams, rough_outline
    from pipeline.outline.threshold import DEFAULT_THRESHOLD, THESIS_THRESHOLD

    image, seed, name = _slice()
    repeats = 3 if quick else 15
    x, y = seed
    found = rough_outline(image, seed)
    reference = np.asarray(found.reference.mean_lab, np.float32)

    def skimage_lab():
        lab = rgb_to_lab(image)
        accepted = ((lab - reference) ** 2).sum(axis=-1) <= DEFAULT_THRESHOLD.distance**2
        region = flood(accepted, (y, x))
        find_contours(region.astype(np.float32), 0.5)

    def opencv_box():
        accepted = cv2.inRange(image, (0, 0, 0), (80, 60, 50))
        mask = np.zeros((image.shape[0] + 2, image.shape[1] + 2), np.uint8)
        cv2.floodFill(accepted, mask, (x, y), 128, flags=4)
        cv2.findContours((accepted == 128).astype(np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)

    rough_ms = _best_ms(lambda: rough_outline(image, seed), repeats)
    box = RoughOutlineParams(threshold=THESIS_THRESHOLD.__class__(hi=(80, 60, 50)))
    rough_box_ms = _best_ms(lambda: rough_outline(image, seed, params=box), repeats)
    skimage_ms = _best_ms(skimage_lab, max(2, repeats // 3))
    opencv_ms = _best_ms(opencv_box, repeats)
    shifted = np.roll(image, (2, 3), axis=(0, 1))
    propagate_ms = _best_ms(lambda: propagate_outline(shifted, found.outline), repeats)
    phantom = {} if quick else phantom_table()
    drag = drag_figures(quick)
    load = os.getloadavg()
    summary = (
        f"rough_outline_ms {rough_ms:.2f} (target 15), propagate_ms {propagate_ms:.2f} (target 150), "
        + (
            f"drag_max_frame_ms {drag['drag_max_frame_ms']:.2f}, drag_mean_frame_ms {drag['drag_mean_frame_ms']:.2f} "
            "(target: no frame over 50)"
            if "drag_max_frame_ms" in drag
            else drag["drag_note"]
        )
        + f"; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores"
    )
    print(summary, file=sys.stderr)
    return {
        **drag,
        **phantom,
        "slice": name,
        "shape": list(image.shape[:2]),
        "outline_area_px": float(found.outline.area_px),
        "rough_outline_ms": round(rough_ms, 2),
        "rough_outline_rgb_box_ms": round(rough_box_ms, 2),
        "baseline_skimage_lab_full_slice_ms": round(skimage_ms, 2),
        "baseline_opencv_box_full_slice_ms": round(opencv_ms, 2),
        "propagate_ms": round(propagate_ms, 2),
        "ratio_skimage_to_rough": round(skimage_ms / rough_ms, 2),
        "ratio_opencv_to_rough": round(opencv_ms / rough_ms, 2),
        "load_average": [round(v, 2) for v in load],
        "cpu_count": os.cpu_count(),
        "targets": {"rough_outline_ms": 15.0, "propagate_ms": 150.0, "drag_max_frame_ms": 50.0},
    }

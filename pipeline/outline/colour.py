"""Colour on a slice: the edge-preserving pre-filters, CIE Lab, the reference
colour of a seed's neighbourhood and the Lab distance test the thresholds share."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pipeline.errors import MuscleBenchError

PREFILTERS = ("none", "median", "bilateral")


def check_prefilter(value: str) -> None:
    if value not in PREFILTERS:
        raise MuscleBenchError(f"pre-filter must be one of {', '.join(PREFILTERS)}, got {value!r}")


def check_radius(value: int) -> None:
    if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or not 1 <= value <= 50:
        raise MuscleBenchError(f"neighbourhood radius must be an integer from 1 to 50 px, got {value!r}")


def prefilter_image(image: np.ndarray, mode: str) -> np.ndarray:
    """Edge-preserving smoothing of an ``(H, W, 3) uint8`` image (``"none"`` returns it)."""
    check_prefilter(mode)
    if mode == "none":
        return image
    image = np.ascontiguousarray(image)
    if mode == "median":
        return cv2.medianBlur(image, 5)
    return cv2.bilateralFilter(image, 5, 30.0, 3.0)


_LAB8_SCALE = np.array([100.0 / 255.0, 1.0, 1.0], np.float32)
_LAB8_OFFSET = np.array([0.0, -128.0, -128.0], np.float32)


def rgb_to_lab(image: np.ndarray) -> np.ndarray:
    """``(..., 3) uint8`` sRGB to float32 CIE Lab (L 0..100, D65).

    Uses OpenCV's 8-bit conversion, a table lookup; its quantisation is far
    below any useful threshold.
    """
    a = np.ascontiguousarray(np.asarray(image, np.uint8).reshape(-1, 1, 3))
    lab8 = cv2.cvtColor(a, cv2.COLOR_RGB2Lab).reshape(np.shape(image))
    return lab8.astype(np.float32) * _LAB8_SCALE + _LAB8_OFFSET


@dataclass(frozen=True)
class ColourReference:
    """Colour statistics of the seed's neighbourhood (or of a previous outline)."""

    mean_rgb: tuple
    std_rgb: tuple
    mean_lab: tuple
    n_pixels: int


def colour_reference(filtered: np.ndarray, sample: np.ndarray) -> ColourReference:
    """Statistics of the pixels ``filtered[sample]`` (``sample`` a bool mask)."""
    pixels = filtered[sample]
    if pixels.shape[0] == 0:
        raise MuscleBenchError("no pixels to measure the reference colour on")
    rgb = pixels.astype(np.float64)
    lab = rgb_to_lab(pixels.reshape(-1, 1, 3).astype(np.uint8)).reshape(-1, 3).astype(np.float64)
    return ColourReference(tuple(rgb.mean(axis=0)), tuple(rgb.std(axis=0)), tuple(lab.mean(axis=0)), int(len(rgb)))


def seed_reference(
    filtered: np.ndarray,
    seed_rc: tuple[int, int],
    radius: int,
    *,
    exclude: np.ndarray | None = None,
    within: float | None = None,
) -> ColourReference:
    """Statistics of the square of half-size ``radius`` around ``seed_rc`` (row, col).

    ``exclude`` (an ``(H, W)`` bool mask, e.g. the tendon-coloured pixels)
    leaves pixels out of the sample, unless that would leave fewer than 5.

    ``within`` (a Lab distance, Delta E) keeps only the square's pixels of
    the seed's own colour: starting from the seed pixel's colour, the
    pixels within ``within`` of the current mean are averaged, three times
    (mean shift). Where the muscle is thinner than the square (a rim of
    muscle around tendon, a tapering end), the plain mean mixes in the
    tissue around it and may end up rejecting the very pixel clicked; the
    shifted mean stays on the muscle's colour, and on a uniform patch it is
    the plain mean.
    """
    r, c = seed_rc
    h, w = filtered.shape[:2]
    sample = np.zeros((h, w), bool)
    rows, cols = slice(max(0, r - radius), r + radius + 1), slice(max(0, c - radius), c + radius + 1)
    sample[rows, cols] = True
    if exclude is not None and (sample & ~exclude).sum() >= 5:
        sample &= ~exclude
    if within is not None:
        lab = rgb_to_lab(filtered[rows, cols])
        keep = sample[rows, cols]
        centre = lab[r - rows.start, c - cols.start]
        for _ in range(3):
            near = keep & (((lab - centre) ** 2).sum(axis=-1) <= float(within) ** 2)
            if near.sum() < 5:
                break
            centre = lab[near].mean(axis=0)
            sample[rows, cols] = near
    return colour_reference(filtered, sample)


def lab_distance_below(filtered: np.ndarray, mean_lab, distance: float) -> np.ndarray:
    """``(H, W)`` bool: pixels of ``filtered`` (RGB uint8) within ``distance`` of ``mean_lab``.

    The squared distance is a sum of one term per 8-bit Lab channel, so each
    term is read from a 256-entry table (``cv2.LUT``) rather than computed
    per pixel.
    """
    lab8 = cv2.cvtColor(np.ascontiguousarray(filtered), cv2.COLOR_RGB2Lab)
    ref8 = (np.asarray(mean_lab, np.float32) - _LAB8_OFFSET) / _LAB8_SCALE
    levels = np.arange(256, dtype=np.float32)[:, None]
    table = (((levels - ref8[None, :]) * _LAB8_SCALE[None, :]) ** 2).astype(np.float32).reshape(256, 1, 3)
    dist2 = cv2.transform(cv2.LUT(lab8, table), np.ones((1, 3), np.float32))
    return dist2.reshape(filtered.shape[:2]) <= np.float32(distance) ** 2

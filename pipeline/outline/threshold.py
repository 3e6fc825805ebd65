"""Colour thresholds that decide which pixels may belong to a muscle.

Three kinds, each a frozen dataclass validated on creation and stored in the
study's ``thresholds`` as a plain dict (:func:`threshold_to_dict`,
:func:`threshold_from_dict`):

* :class:`RGBBoxThreshold`: the thesis' box on R, G and B (section 2.2.5:
  0 to 50 of 255 on each channel, adjustable);
* :class:`NeighbourhoodBoxThreshold`: a box fitted to the seed's
  neighbourhood, mean plus or minus ``k`` standard deviations per channel;
* :class:`LabThreshold`: the CIE Lab distance (Delta E 1976) from the mean
  colour of the seed's neighbourhood, which separates red-brown muscle from
  yellow fat however bright the slice was photographed.

Each may run after an edge-preserving pre-filter (median or bilateral) that
removes the speckle of fibres and fat septa without moving borders.

On the Visible Human arm the thesis box holds only about a fifth of the
muscle pixels (the muscle averages RGB (62, 37, 27)), so the default,
:data:`DEFAULT_THRESHOLD`, is the Lab distance; :data:`THESIS_THRESHOLD` is one
click away.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Union

import cv2
import numpy as np

from pipeline.errors import MuscleBenchError

PREFILTERS = ("none", "median", "bilateral")


def _check_prefilter(value: str) -> None:
    if value not in PREFILTERS:
        raise MuscleBenchError(f"pre-filter must be one of {', '.join(PREFILTERS)}, got {value!r}")


def _check_radius(value: int) -> None:
    if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or not 1 <= value <= 50:
        raise MuscleBenchError(f"neighbourhood radius must be an integer from 1 to 50 px, got {value!r}")


@dataclass(frozen=True)
class RGBBoxThreshold:
    """Accept pixels with ``lo <= (R, G, B) <= hi`` on every channel (the thesis)."""

    lo: tuple = (0, 0, 0)
    hi: tuple = (50, 50, 50)
    prefilter: str = "none"

    def __post_init__(self) -> None:
        for name in ("lo", "hi"):
            value = tuple(getattr(self, name))
            if len(value) != 3 or not all(isinstance(v, (int, np.integer)) and 0 <= v <= 255 for v in value):
                raise MuscleBenchError(
                    f"RGB box {name} must be three integers from 0 to 255, got {getattr(self, name)!r}"
                )
            object.__setattr__(self, name, tuple(int(v) for v in value))
        if any(a > b for a, b in zip(self.lo, self.hi)):
            raise MuscleBenchError(f"RGB box lo {self.lo} must not exceed hi {self.hi} on any channel")
        _check_prefilter(self.prefilter)

    kind = "rgb-box"
    needs_reference = False


@dataclass(frozen=True)
class NeighbourhoodBoxThreshold:
    """Accept pixels within ``k`` standard deviations of the neighbourhood's mean, per channel.

    ``radius`` is the half-size (px) of the square the mean and standard
    deviation are measured on.
    """

    k: float = 2.5
    radius: int = 5
    prefilter: str = "median"

    def __post_init__(self) -> None:
        if not np.isfinite(self.k) or not 0 < self.k <= 10:
            raise MuscleBenchError(
                f"neighbourhood box k must be a number of standard deviations in (0, 10], got {self.k!r}"
            )
        _check_radius(self.radius)
        _check_prefilter(self.prefilter)

    kind = "neighbourhood-box"
    needs_reference = True


@dataclass(frozen=True)
class LabThreshold:
    """Accept pixels whose CIE Lab colour is within ``distance`` of the neighbourhood's mean."""

    distance: float = 18.0
    radius: int = 5
    prefilter: str = "bilateral"

    def __post_init__(self) -> None:
        if not np.isfinite(self.distance) or not 0 < self.distance <= 200:
            raise MuscleBenchError(f"Lab distance must be in (0, 200] Delta E, got {self.distance!r}")
        _check_radius(self.radius)
        _check_prefilter(self.prefilter)

    kind = "lab"
    needs_reference = True


Threshold = Union[RGBBoxThreshold, NeighbourhoodBoxThreshold, LabThreshold]

#: The thesis' threshold (section 2.2.5).
THESIS_THRESHOLD = RGBBoxThreshold()
#: What the rough outline uses when none is given: works on the real slice untuned.
DEFAULT_THRESHOLD = LabThreshold()

_KINDS = {cls.kind: cls for cls in (RGBBoxThreshold, NeighbourhoodBoxThreshold, LabThreshold)}


def threshold_to_dict(threshold: Threshold) -> dict:
    """``{"kind": ..., <fields>}``, JSON-ready."""
    d = {"kind": threshold.kind, **asdict(threshold)}
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


def threshold_from_dict(obj: dict) -> Threshold:
    """Inverse of :func:`threshold_to_dict`; names the bad kind or field."""
    if not isinstance(obj, dict) or obj.get("kind") not in _KINDS:
        got = obj.get("kind") if isinstance(obj, dict) else obj
        raise MuscleBenchError(f"threshold kind must be one of {', '.join(_KINDS)}, got {got!r}")
    cls = _KINDS[obj["kind"]]
    fields = {k: v for k, v in obj.items() if k != "kind"}
    unknown = set(fields) - set(cls.__dataclass_fields__)
    if unknown:
        raise MuscleBenchError(f"{obj['kind']} threshold has no field {sorted(unknown)[0]!r}")
    for name in ("lo", "hi"):
        if name in fields:
            fields[name] = tuple(fields[name])
    try:
        return cls(**fields)
    except TypeError as exc:
        raise MuscleBenchError(f"{obj['kind']} threshold: {exc}") from None


def study_threshold(study) -> Threshold:
    """The study's outline threshold (``thresholds["outline"]``), else the default."""
    obj = (study.thresholds or {}).get("outline")
    return threshold_from_dict(obj) if obj else DEFAULT_THRESHOLD


# -- pixels -------------------------------------------------------------------
def prefilter_image(image: np.ndarray, mode: str) -> np.ndarray:
    """Edge-preserving smoothing of an ``(H, W, 3) uint8`` image (``"none"`` returns it)."""
    _check_prefilter(mode)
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

    Uses OpenCV's 8-bit conversion (a table lookup, several times faster
    than the float one); its quantisation, under 0.4 Delta E, is far below
    any useful threshold.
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


def accept_pixels(filtered: np.ndarray, threshold: Threshold, reference: ColourReference | None) -> np.ndarray:
    """``(H, W)`` bool: the pixels of the (pre-filtered) image the threshold accepts."""
    if isinstance(threshold, RGBBoxThreshold):
        return cv2.inRange(np.ascontiguousarray(filtered), threshold.lo, threshold.hi).astype(bool)
    if reference is None:
        raise MuscleBenchError(f"a {threshold.kind} threshold needs a reference colour (a seed)")
    if isinstance(threshold, NeighbourhoodBoxThreshold):
        mean = np.asarray(reference.mean_rgb)
        half = threshold.k * np.maximum(np.asarray(reference.std_rgb), 2.0)
        lo = tuple(int(v) for v in np.clip(np.floor(mean - half), 0, 255))
        hi = tuple(int(v) for v in np.clip(np.ceil(mean + half), 0, 255))
        return cv2.inRange(np.ascontiguousarray(filtered), lo, hi).astype(bool)
    return lab_distance_below(filtered, reference.mean_lab, threshold.distance)


# -- tendon -------------------------------------------------------------------
@dataclass(frozen=True)
class TendonColour:
    """A sample of the lighter tendon colour the user clicked: accept it as muscle too.

    The thesis included "lighter colored tendon in the outline" by hand
    (section 2.2.5); a second click on the tendon widens the accepted set to
    pixels within ``distance`` (Delta E 1976) of the sampled colour, and
    pixels between the tendon and the muscle (the blurred seam, whose colour
    is a mixture of the two) where they touch both.

    Attributes
    ----------
    mean_lab : (L, a, b)
        The sampled tendon colour in CIE Lab.
    distance : float
        Lab distance accepted around it. Tighter than the muscle's: tendon
        is near in colour to connective tissue and cortical bone.
    """

    mean_lab: tuple
    distance: float = 10.0

    def __post_init__(self) -> None:
        lab = tuple(float(v) for v in self.mean_lab)
        if len(lab) != 3 or not all(np.isfinite(lab)) or not 0 <= lab[0] <= 100:
            raise MuscleBenchError(
                f"tendon colour must be a finite Lab triple with L in [0, 100], got {self.mean_lab!r}"
            )
        object.__setattr__(self, "mean_lab", lab)
        if not np.isfinite(self.distance) or not 0 < self.distance <= 100:
            raise MuscleBenchError(f"tendon Lab distance must be in (0, 100] Delta E, got {self.distance!r}")


def sample_tendon_colour(
    image: np.ndarray, xy, *, radius: int = 2, distance: float = 10.0, prefilter: str = "bilateral"
) -> TendonColour:
    """The tendon colour around a click ``(x, y)`` on an ``(H, W, 3) uint8`` slice.

    The mean Lab colour of the ``(2 radius + 1)`` square around the click on
    the pre-filtered image (the same pre-filter the threshold uses, so the
    sample and the pixels it is compared with are alike).
    """
    _check_radius(radius)
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise MuscleBenchError(f"expected an (H, W, 3) uint8 RGB image, got {image.shape} {image.dtype}")
    h, w = image.shape[:2]
    try:
        c, r = int(round(float(xy[0]))), int(round(float(xy[1])))
    except (TypeError, ValueError, IndexError):
        raise MuscleBenchError(f"a tendon sample is two numbers x, y; got {xy!r}") from None
    if not (0 <= c < w and 0 <= r < h):
        raise MuscleBenchError(f"tendon sample ({c}, {r}) is outside the {w}x{h} image")
    m = radius + 4
    r0, r1, c0, c1 = max(r - m, 0), min(r + m + 1, h), max(c - m, 0), min(c + m + 1, w)
    filtered = prefilter_image(image[r0:r1, c0:c1], prefilter)
    sample = np.zeros(filtered.shape[:2], bool)
    lr, lc = r - r0, c - c0
    sample[max(lr - radius, 0) : lr + radius + 1, max(lc - radius, 0) : lc + radius + 1] = True
    return TendonColour(colour_reference(filtered, sample).mean_lab, distance)


def lab_distance_below(filtered: np.ndarray, mean_lab, distance: float) -> np.ndarray:
    """``(H, W)`` bool: pixels of ``filtered`` (RGB uint8) within ``distance`` of ``mean_lab``.

    The squared distance is a sum of one term per 8-bit Lab channel, so each
    term is read from a 256-entry table (``cv2.LUT``) rather than computed
    per pixel: about twice as fast as the arithmetic on a muscle's window.
    """
    lab8 = cv2.cvtColor(np.ascontiguousarray(filtered), cv2.COLOR_RGB2Lab)
    ref8 = (np.asarray(mean_lab, np.float32) - _LAB8_OFFSET) / _LAB8_SCALE
    levels = np.arange(256, dtype=np.float32)[:, None]
    table = (((levels - ref8[None, :]) * _LAB8_SCALE[None, :]) ** 2).astype(np.float32).reshape(256, 1, 3)
    dist2 = cv2.transform(cv2.LUT(lab8, table), np.ones((1, 3), np.float32))
    return dist2.reshape(filtered.shape[:2]) <= np.float32(distance) ** 2


_CROSS = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))


def accept_with_tendon(
    filtered: np.ndarray, threshold: Threshold, reference: ColourReference | None, tendon: TendonColour | None
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels the threshold accepts, widened by the tendon colour.

    Returns
    -------
    accepted : (H, W) bool ndarray
        Muscle-coloured pixels, tendon-coloured pixels, and the seam between
        them: rejected pixels that touch both a muscle- and a tendon-coloured
        pixel (their colour is the blur's mixture of the two).
    tendon_px : (H, W) bool ndarray
        The tendon-coloured part of ``accepted`` (with its seam).
    """
    muscle = accept_pixels(filtered, threshold, reference)
    if tendon is None:
        return muscle, np.zeros_like(muscle)
    pale = lab_distance_below(filtered, tendon.mean_lab, tendon.distance) & ~muscle
    seam = np.zeros_like(muscle)
    if pale.any():
        near_pale = cv2.dilate(pale.view(np.uint8), _CROSS).astype(bool)
        near_muscle = cv2.dilate(muscle.view(np.uint8), _CROSS).astype(bool)
        seam = near_pale & near_muscle & ~muscle & ~pale
    return muscle | pale | seam, pale | seam

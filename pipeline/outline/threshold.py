"""Colour thresholds that decide which pixels may belong to a muscle.

The methods are registered in :data:`THRESHOLD_METHODS`, one module each in
:mod:`pipeline.outline.thresholds`:

* ``lab``: the CIE Lab distance (Delta E 1976) from the mean colour of the
  seed's neighbourhood, which separates red-brown muscle from yellow fat
  however bright the slice was photographed;
* ``neighbourhood-box``: a box fitted to the seed's neighbourhood, mean plus
  or minus ``k`` standard deviations per channel;
* ``rgb-box``: the thesis' box on R, G and B (section 2.2.5: 0 to 50 of 255
  on each channel, adjustable).

Each is a frozen dataclass validated on creation and stored in the study's
``thresholds`` as a plain dict (:func:`threshold_to_dict`,
:func:`threshold_from_dict`), and may run after an edge-preserving
pre-filter (median or bilateral) that removes the speckle of fibres and fat
septa without moving borders.

The thesis box holds only part of a muscle photographed darker or lighter
than the thesis' slices, so the default, :data:`DEFAULT_THRESHOLD`, is the
Lab distance; :data:`THESIS_THRESHOLD` is one click away.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from dataclasses import fields as dataclass_fields

import cv2
import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.outline.colour import (
    ColourReference,
    check_radius,
    colour_reference,
    lab_distance_below,
    prefilter_image,
)
from pipeline.outline.thresholds import THRESHOLD_METHODS, Threshold
from pipeline.outline.thresholds.lab import LabThreshold
from pipeline.outline.thresholds.neighbourhood_box import NeighbourhoodBoxThreshold
from pipeline.outline.thresholds.rgb_box import RGBBoxThreshold

__all__ = [
    "DEFAULT_THRESHOLD",
    "THESIS_THRESHOLD",
    "THRESHOLD_METHODS",
    "LabThreshold",
    "NeighbourhoodBoxThreshold",
    "RGBBoxThreshold",
    "TendonColour",
    "Threshold",
    "accept_pixels",
    "accept_with_tendon",
    "is_threshold",
    "sample_tendon_colour",
    "study_threshold",
    "threshold_from_dict",
    "threshold_to_dict",
]

#: The thesis' threshold (section 2.2.5).
THESIS_THRESHOLD = RGBBoxThreshold()
#: What the rough outline uses when none is given: works on the real slice untuned.
DEFAULT_THRESHOLD = LabThreshold()


def is_threshold(obj: object) -> bool:
    """Whether ``obj`` is an instance of a registered threshold method."""
    return any(type(obj) is m.cls for m in THRESHOLD_METHODS.values())


def threshold_to_dict(threshold: Threshold) -> dict:
    """``{"kind": ..., <fields>}``, JSON-ready."""
    d = {"kind": threshold.kind, **asdict(threshold)}
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


def threshold_from_dict(obj: dict) -> Threshold:
    """Inverse of :func:`threshold_to_dict`; names the bad kind or field."""
    if not isinstance(obj, dict) or obj.get("kind") not in THRESHOLD_METHODS:
        got = obj.get("kind") if isinstance(obj, dict) else obj
        raise MuscleBenchError(f"threshold kind must be one of {', '.join(THRESHOLD_METHODS)}, got {got!r}")
    cls = THRESHOLD_METHODS[obj["kind"]].cls
    fields = {k: v for k, v in obj.items() if k != "kind"}
    unknown = set(fields) - {f.name for f in dataclass_fields(cls)}
    if unknown:
        raise MuscleBenchError(f"{obj['kind']} threshold has no field {sorted(unknown)[0]!r}")
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()}
    try:
        return cls(**fields)
    except TypeError as exc:
        raise MuscleBenchError(f"{obj['kind']} threshold: {exc}") from None


def study_threshold(study) -> Threshold:
    """The study's outline threshold (``thresholds["outline"]``), else the default."""
    obj = (study.thresholds or {}).get("outline")
    return threshold_from_dict(obj) if obj else DEFAULT_THRESHOLD


def accept_pixels(filtered: np.ndarray, threshold: Threshold, reference: ColourReference | None) -> np.ndarray:
    """``(H, W)`` bool: the pixels of the (pre-filtered) image the threshold accepts."""
    if threshold.needs_reference and reference is None:
        raise MuscleBenchError(f"a {threshold.kind} threshold needs a reference colour (a seed)")
    return threshold.accept(filtered, reference)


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
    check_radius(radius)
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

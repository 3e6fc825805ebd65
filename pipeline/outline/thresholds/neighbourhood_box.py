"""A box on R, G and B fitted to the seed's neighbourhood: its mean plus or minus ``k`` standard deviations."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.outline.colour import ColourReference, check_prefilter, check_radius
from pipeline.outline.thresholds import Param, ThresholdMethod, register_threshold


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
        check_radius(self.radius)
        check_prefilter(self.prefilter)

    kind = "neighbourhood-box"
    needs_reference = True

    def accept(self, filtered: np.ndarray, reference: ColourReference | None) -> np.ndarray:
        if reference is None:
            raise MuscleBenchError(f"a {self.kind} threshold needs a reference colour (a seed)")
        mean = np.asarray(reference.mean_rgb)
        half = self.k * np.maximum(np.asarray(reference.std_rgb), 2.0)
        lo = tuple(int(v) for v in np.clip(np.floor(mean - half), 0, 255))
        hi = tuple(int(v) for v in np.clip(np.ceil(mean + half), 0, 255))
        return cv2.inRange(np.ascontiguousarray(filtered), lo, hi).astype(bool)


register_threshold(
    ThresholdMethod(
        kind=NeighbourhoodBoxThreshold.kind,
        label="Neighbourhood box",
        cls=NeighbourhoodBoxThreshold,
        params=(
            Param("k", "Width", 0.5, 10, step=0.1, unit="σ"),
            Param("radius", "Seed patch", 1, 25, unit="px", integer=True),
        ),
        summary="the seed patch's mean RGB plus or minus k standard deviations",
    )
)

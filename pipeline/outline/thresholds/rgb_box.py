"""The thesis' threshold: a box on R, G and B (0 to 50 of 255 on each channel, adjustable)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.outline.colour import ColourReference, check_prefilter
from pipeline.outline.thresholds import Param, ThresholdMethod, register_threshold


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
        check_prefilter(self.prefilter)

    kind = "rgb-box"
    needs_reference = False

    def accept(self, filtered: np.ndarray, reference: ColourReference | None) -> np.ndarray:
        return cv2.inRange(np.ascontiguousarray(filtered), self.lo, self.hi).astype(bool)


register_threshold(
    ThresholdMethod(
        kind=RGBBoxThreshold.kind,
        label="Thesis RGB box",
        cls=RGBBoxThreshold,
        params=(
            Param("lo", "from", 0, 255, unit="", integer=True, channels=3),
            Param("hi", "to", 0, 255, unit="", integer=True, channels=3),
        ),
        summary="a fixed box on R, G, B (the thesis: 0 to 50)",
    )
)

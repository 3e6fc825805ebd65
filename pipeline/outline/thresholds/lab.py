"""The CIE Lab distance (Delta E 1976) from the mean colour of the seed's neighbourhood.

It separates red-brown muscle from yellow fat however bright the slice was
photographed, so it is the default threshold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.outline.colour import ColourReference, check_prefilter, check_radius, lab_distance_below
from pipeline.outline.thresholds import Param, ThresholdMethod, register_threshold


@dataclass(frozen=True)
class LabThreshold:
    """Accept pixels whose CIE Lab colour is within ``distance`` of the neighbourhood's mean."""

    distance: float = 18.0
    radius: int = 5
    prefilter: str = "bilateral"

    def __post_init__(self) -> None:
        if not np.isfinite(self.distance) or not 0 < self.distance <= 200:
            raise MuscleBenchError(f"Lab distance must be in (0, 200] Delta E, got {self.distance!r}")
        check_radius(self.radius)
        check_prefilter(self.prefilter)

    kind = "lab"
    needs_reference = True

    @property
    def reference_within(self) -> float:
        """The seed's colour is measured on the pixels within this distance of it (a mean shift)."""
        return self.distance

    def accept(self, filtered: np.ndarray, reference: ColourReference | None) -> np.ndarray:
        if reference is None:
            raise MuscleBenchError(f"a {self.kind} threshold needs a reference colour (a seed)")
        return lab_distance_below(filtered, reference.mean_lab, self.distance)


register_threshold(
    ThresholdMethod(
        kind=LabThreshold.kind,
        label="Lab colour distance",
        cls=LabThreshold,
        params=(
            Param("distance", "Distance", 1, 80, step=0.5, unit="ΔE"),
            Param("radius", "Seed patch", 1, 25, unit="px", integer=True),
        ),
        summary="CIE Lab distance from the seed patch's mean colour (the default)",
    )
)

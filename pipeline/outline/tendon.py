"""Whether a tendon colour sample is light enough to be tendon.

A click with the tendon colour tool samples a colour
(:func:`pipeline.outline.threshold.sample_tendon_colour`); it is kept only
when it is clearly lighter than the muscle it belongs to, so a click on the
dark muscle itself does not teach the outline that muscle is tendon.
"""

from __future__ import annotations

import inspect
import math
from typing import Literal

from pipeline.errors import MuscleBenchError
from pipeline.outline.refine import mark_tendon_lightness

#: How much lighter (CIE L*) than the muscle a tendon colour sample must be.
TENDON_CONTRAST = 10.0
#: The least L* of tendon when the muscle's own lightness is unknown:
#: :func:`pipeline.outline.refine.mark_tendon_lightness`'s default.
TENDON_LIGHTNESS = inspect.signature(mark_tendon_lightness).parameters["min_lightness"].default

TendonVerdict = Literal["accepted", "not lighter than the muscle", "darker than tendon"]


def judge_tendon_sample(
    sample_lightness: float,
    muscle_lightness: float | None,
    *,
    contrast: float = TENDON_CONTRAST,
    min_lightness: float = TENDON_LIGHTNESS,
) -> TendonVerdict:
    """Accept or refuse a tendon colour sample by its lightness.

    Parameters
    ----------
    sample_lightness : float
        The sample's CIE L*.
    muscle_lightness : float or None
        The muscle's L* near the click, None when it has neither outline
        nor seed to measure it on.
    contrast : float, keyword-only
        How much lighter than the muscle the sample must be.
    min_lightness : float, keyword-only
        The least L* of the sample when the muscle's lightness is unknown.

    Returns
    -------
    str
        ``"accepted"``, ``"not lighter than the muscle"`` (by less than
        ``contrast``) or ``"darker than tendon"`` (below ``min_lightness``,
        the muscle unknown).
    """
    values = {"sample_lightness": sample_lightness, "contrast": contrast, "min_lightness": min_lightness}
    if muscle_lightness is not None:
        values["muscle_lightness"] = muscle_lightness
    for name, value in values.items():
        if not math.isfinite(value):
            raise MuscleBenchError(f"tendon sample: expected a finite {name}, got {value!r}")
    if muscle_lightness is not None:
        return "accepted" if sample_lightness >= muscle_lightness + contrast else "not lighter than the muscle"
    return "accepted" if sample_lightness >= min_lightness else "darker than tendon"

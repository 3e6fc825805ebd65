"""Worker jobs of the slice editor: one pipeline call each, run by :func:`app.worker.run_task`."""

from __future__ import annotations

from pipeline.outline.interpolate import interpolate_outlines
from pipeline.outline.propagate import propagate_muscle
from pipeline.outline.rough import rough_outline


def rough_task(image, seed, params, tendon, *, progress, cancelled):
    progress("rough outline", 0.0)
    return rough_outline(image, seed, params=params, tendon=tendon)


def propagate_task(study, outlines, start, stop, threshold, others, tendon, reference, *, progress, cancelled):
    progress("propagate", 0.0)
    return propagate_muscle(
        study, outlines, start=start, stop=stop, threshold=threshold, others=others, tendon=tendon, reference=reference
    )


def interpolate_task(outlines, shape, pixel_mm, *, progress, cancelled):
    progress("interpolate", 0.0)
    return interpolate_outlines(outlines, shape, pixel_mm=pixel_mm)

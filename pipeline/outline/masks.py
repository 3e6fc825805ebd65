"""A muscle's mask stack from its outlines: the volume reconstruction starts from."""

from __future__ import annotations

import numpy as np

from pipeline.io.outlines import load_outlines
from pipeline.outline.raster import rasterize, rasterize_tendon


# -- stacks -----------------------------------------------------------------
def outline_mask_stack(study, muscle: str) -> np.ndarray:
    """``(K, H, W)`` bool: the muscle's filled outline on every slice of ``study``."""
    outlines = load_outlines(study, muscle)
    stack = np.zeros((study.n_slices, *study.shape), bool)
    for k, s in outlines.slices.items():
        if 0 <= k < study.n_slices:
            stack[k] = rasterize(s, study.shape)
    return stack


def tendon_mask_stack(study, muscle: str) -> np.ndarray:
    """``(K, H, W)`` bool: the tendon part of the muscle's outline on every slice."""
    outlines = load_outlines(study, muscle)
    stack = np.zeros((study.n_slices, *study.shape), bool)
    for k, s in outlines.slices.items():
        if 0 <= k < study.n_slices:
            stack[k] = rasterize_tendon(s, study.shape)
    return stack

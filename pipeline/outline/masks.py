"""A muscle's mask stacks, the start of its volume: from its outlines or from a phantom's truth.

:class:`MaskSource` is the one place that decides where a muscle's voxels
come from, so the reconstruction, the slicer's tendon values, the evaluation
and the CLI all read the same masks.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.io.outlines import MuscleOutlines, Region, list_outlined_muscles, load_outlines
from pipeline.io.study import Study
from pipeline.io.truth import has_truth, read_truth
from pipeline.outline.raster import rasterize, rasterize_regions, rasterize_tendon

OUTLINES = "outlines"
TRUTH = "phantom truth"
#: Where a muscle's masks may come from.
MASK_SOURCES = (OUTLINES, TRUTH)


class LabelledTruth(Protocol):
    """What a mask source needs of a phantom's truth (its files, or the loaded truth)."""

    @property
    def labels(self) -> np.ndarray: ...

    @property
    def tendon(self) -> np.ndarray: ...

    def label_of(self, muscle: str) -> int: ...


@dataclass(frozen=True)
class MaskSource:
    """Where the masks of ``muscle`` in ``study`` come from.

    Build one with :meth:`outlines`, :meth:`truth`, :meth:`best` or
    :meth:`named`, which check that the source holds the muscle; built
    directly, ``MaskSource(study, muscle, OUTLINES)`` reads whatever outlines
    there are (empty masks when there are none).

    Attributes
    ----------
    study : Study
    muscle : str
    kind : str
        ``"outlines"`` or ``"phantom truth"`` (:data:`MASK_SOURCES`).
    """

    study: Study
    muscle: str
    kind: str
    _truth: LabelledTruth | None = field(default=None, repr=False, compare=False)
    _outlines: MuscleOutlines | None = field(default=None, repr=False, compare=False)

    @classmethod
    def outlines(cls, study: Study, muscle: str) -> MaskSource:
        """The muscle's saved outlines; raises when it has none."""
        if muscle not in list_outlined_muscles(study):
            raise MuscleBenchError(f"muscle {muscle!r} has no outlines in {study.outlines_dir}: outline it first")
        return cls(study, muscle, OUTLINES, _outlines=load_outlines(study, muscle))

    @classmethod
    def truth(cls, study: Study, muscle: str, *, truth: LabelledTruth | None = None) -> MaskSource:
        """The phantom's true labels of the muscle (``truth`` when already loaded).

        Raises
        ------
        MuscleBenchError
            When the study is no phantom or its truth has no such muscle.
        """
        if truth is None:
            if not (study.synthetic and has_truth(study)):
                raise MuscleBenchError(f"{study.root}: not a phantom study, so there is no true label of {muscle!r}")
            truth = read_truth(study)
        truth.label_of(muscle)
        return cls(study, muscle, TRUTH, _truth=truth)

    @classmethod
    def best(cls, study: Study, muscle: str, *, truth: LabelledTruth | None = None) -> MaskSource:
        """The outlines when the muscle has any, else the phantom's truth.

        Raises
        ------
        MuscleBenchError
            When the muscle has no outlines and the study is no phantom with
            a muscle of that name.
        """
        outlines = load_outlines(study, muscle)
        if outlines.slices:
            return cls(study, muscle, OUTLINES, _outlines=outlines)
        if truth is None and not has_truth(study):
            raise MuscleBenchError(f"{study.root}: expected outlines of {muscle!r} or a phantom's truth, got neither")
        return cls.truth(study, muscle, truth=truth if truth is not None else read_truth(study))

    @classmethod
    def named(cls, study: Study, muscle: str, kind: str, *, truth: LabelledTruth | None = None) -> MaskSource:
        """The source of the given ``kind`` (one of :data:`MASK_SOURCES`)."""
        if kind == OUTLINES:
            return cls.outlines(study, muscle)
        if kind == TRUTH:
            return cls.truth(study, muscle, truth=truth)
        raise MuscleBenchError(f"mask source must be one of {', '.join(MASK_SOURCES)}, got {kind!r}")

    def muscle_masks(self) -> np.ndarray:
        """``(K, H, W)`` bool: the whole muscle on every slice."""
        if self._truth is not None:
            return self._truth.labels == self._truth.label_of(self.muscle)
        return self._stack(rasterize)

    def tendon_masks(self) -> np.ndarray:
        """``(K, H, W)`` bool: the tendon part of the muscle on every slice."""
        if self._truth is not None:
            return self._truth.tendon & self.muscle_masks()
        return self._stack(rasterize_tendon)

    def muscle_box(self) -> tuple[np.ndarray, tuple[int, int, int]]:
        """The muscle's voxels on the smallest box of the study's grid that
        holds them, and the box's ``(k, row, col)`` origin in the study.

        The same voxels as :meth:`muscle_masks` without the whole stack: a
        long muscle on a large study needs its box only. A muscle with no
        voxels gives an empty ``(0, 0, 0)`` box at the origin.
        """
        if self._truth is not None:
            return _crop(self.muscle_masks())
        outlines = self._outlines if self._outlines is not None else load_outlines(self.study, self.muscle)
        h, w = self.study.shape
        slices = {k: s for k, s in outlines.slices.items() if 0 <= k < self.study.n_slices and s.regions}
        if not slices:
            return np.zeros((0, 0, 0), bool), (0, 0, 0)
        rings = np.concatenate([ring for s in slices.values() for r in s.regions for ring in r.rings])
        c0, r0 = (max(int(np.floor(v)), 0) for v in rings.min(axis=0))
        c1, r1 = np.minimum(np.ceil(rings.max(axis=0)).astype(int) + 1, (w, h))
        c0, r0 = min(c0, int(c1)), min(r0, int(r1))
        k0, k1 = min(slices), max(slices) + 1
        box = np.zeros((k1 - k0, int(r1) - r0, int(c1) - c0), bool)
        shift = np.array([c0, r0], float)
        for k, s in slices.items():
            moved = [Region(r.outer - shift, [hole - shift for hole in r.holes]) for r in s.regions]
            box[k - k0] = rasterize_regions(moved, box.shape[1:])
        return box, (k0, r0, c0)

    def _stack(self, draw) -> np.ndarray:
        outlines = self._outlines if self._outlines is not None else load_outlines(self.study, self.muscle)
        stack = np.zeros((self.study.n_slices, *self.study.shape), bool)
        for k, s in outlines.slices.items():
            if 0 <= k < self.study.n_slices:
                stack[k] = draw(s, self.study.shape)
        return stack


def _crop(mask: np.ndarray) -> tuple[np.ndarray, tuple[int, int, int]]:
    """``mask`` cut to the box of its set voxels, and the box's origin."""
    if not mask.any():
        return np.zeros((0, 0, 0), bool), (0, 0, 0)
    spans = [np.flatnonzero(mask.any(axis=tuple(a for a in range(3) if a != ax))) for ax in range(3)]
    lo = [int(s[0]) for s in spans]
    hi = [int(s[-1]) + 1 for s in spans]
    return mask[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]].copy(), (lo[0], lo[1], lo[2])

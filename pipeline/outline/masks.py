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
from pipeline.io.outlines import MuscleOutlines, list_outlined_muscles, load_outlines
from pipeline.io.study import Study
from pipeline.io.truth import has_truth, read_truth
from pipeline.outline.raster import rasterize, rasterize_tendon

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

    def _stack(self, draw) -> np.ndarray:
        outlines = self._outlines if self._outlines is not None else load_outlines(self.study, self.muscle)
        stack = np.zeros((self.study.n_slices, *self.study.shape), bool)
        for k, s in outlines.slices.items():
            if 0 <= k < self.study.n_slices:
                stack[k] = draw(s, self.study.shape)
        return stack

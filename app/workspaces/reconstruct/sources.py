"""What the surface workspace reconstructs from: a muscle's outlines or a
phantom's true labels, as voxels and as rings; and the worker job."""

from __future__ import annotations

import numpy as np

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.outline.masks import OUTLINES, TRUTH
from pipeline.surface.reconstruct import ReconstructParams, reconstruct, write_reconstruction

#: The sources the workspace offers, as :class:`pipeline.outline.masks.MaskSource` names them.
SOURCE_OUTLINES, SOURCE_TRUTH = OUTLINES, TRUTH


def muscle_mask_stack(study, muscle: str, source: str, truth=None) -> np.ndarray:
    """``(K, H, W)`` bool voxels of ``muscle``: its filled outlines, or the
    phantom's true labels (``source`` ``"phantom truth"``, needs ``truth``)."""
    from pipeline.outline.masks import MaskSource

    if source == SOURCE_TRUTH and truth is None:
        raise MuscleBenchError(f"{study.root}: not a phantom study, so there is no true label of {muscle!r}")
    return MaskSource.named(study, muscle, source, truth=truth).muscle_masks()


def meshes_out_of_date(study, muscle: str) -> bool:
    """Whether ``muscle``'s stored meshes were written before its outlines last changed."""
    from pipeline.io.outlines import outlines_path
    from pipeline.surface.reconstruct import mesh_paths

    low, outlines = mesh_paths(study.meshes_dir, muscle)["low"], outlines_path(study, muscle)
    return low.is_file() and outlines.is_file() and outlines.stat().st_mtime_ns > low.stat().st_mtime_ns


def outline_rings_world(study, muscle: str, source: str, truth=None) -> list[np.ndarray]:
    """The muscle's outline rings (outer and holes) in world mm at their slice
    heights: its saved outlines, or the phantom's labels traced.

    Outline vertices are in pixel-centre coordinates (pixel ``c`` centred on
    ``c``), the indices the study's affine maps, so the rings lie exactly on
    the marching-cubes surface of the same outlines.
    """
    from pipeline.io.outlines import load_outlines
    from pipeline.outline.raster import outline_from_mask

    if source == SOURCE_TRUTH:
        mask = muscle_mask_stack(study, muscle, source, truth)
        outlines = {int(k): outline_from_mask(mask[k]) for k in np.flatnonzero(mask.any(axis=(1, 2)))}
    else:
        outlines = load_outlines(study, muscle).slices
    rings = []
    for k, outline in sorted(outlines.items()):
        for region in outline.regions:
            for ring in region.rings:
                ring = np.asarray(ring, float)
                rings.append(study.pixel_to_world(ring[:, 0], ring[:, 1], np.full(len(ring), k)))
    return rings


def reconstruct_muscles(
    study, muscles: list[str], source: str, params: ReconstructParams, truth=None, *, progress, cancelled
) -> list[tuple[str, object, dict]]:
    """Reconstruct and store each muscle in turn (the worker's job).

    Each muscle's files appear only once all of them are written
    (:func:`write_reconstruction` is all or nothing), so a cancel leaves no
    file of the muscle being built.

    A muscle whose input is bad (no outlines, a single outlined slice) is
    named in ``failures`` and the others are still built; when every muscle
    fails, the first failure is raised.

    Returns
    -------
    Batch
        The list of (muscle, Reconstruction, paths) built.
    """
    done = Batch()
    for i, muscle in enumerate(muscles):
        prefix = f"{muscle} ({i + 1}/{len(muscles)}): " if len(muscles) > 1 else ""
        try:
            mask = muscle_mask_stack(study, muscle, source, truth)
            rec = reconstruct(
                mask, study.affine, params, progress=lambda s, f, p=prefix: progress(p + s, f), cancelled=cancelled
            )
        except MuscleBenchError as exc:
            if len(muscles) == 1:
                raise
            done.failures.append((muscle, exc))
            continue
        if cancelled():
            raise CancelledError("reconstruction cancelled before writing")
        progress(prefix + "writing", 1.0)
        paths = write_reconstruction(study, muscle, rec, cancelled=cancelled)
        done.append((muscle, rec, paths))
    if not done and done.failures:
        muscle, exc = done.failures[0]
        raise MuscleBenchError(f"{muscle}: {exc}" + _others(done.failures[1:]))
    return done


class Batch(list):
    """The muscles a run built, as (muscle, Reconstruction, paths), and
    ``failures``: (muscle, error) of those it could not."""

    def __init__(self, *args):
        super().__init__(*args)
        self.failures: list[tuple[str, MuscleBenchError]] = []


def _others(failures) -> str:
    return "".join(f"; {m}: {e}" for m, e in failures)

"""Label maps to outlines and back: importing a segmentation made elsewhere, exporting a study's.

Importing traces each segment, slice by slice, into the muscle's outlines
with status ``imported`` (:func:`pipeline.outline.raster.outline_from_mask`,
so rasterising the outlines gives the label voxels back exactly). Exporting
rasterises each muscle's outlines into one segment; segments that overlap go
to separate layers, as 3D Slicer keeps them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.io.atomic import atomic_write_json
from pipeline.io.label_grid import fit_to_grid, reorient_labels
from pipeline.io.label_map import PALETTE, STUDY_ORIENTATION, LabelMap, Segment
from pipeline.io.outlines import (
    MuscleOutlines,
    OutlineEdit,
    default_author,
    list_outlined_muscles,
    load_outlines,
    now_stamp,
    outlines_path,
    outlines_to_json,
    save_outlines,
)
from pipeline.io.study import Study, is_study
from pipeline.outline.raster import outline_from_mask, rasterize


def trace_labels(lm: LabelMap, *, author: str | None = None, time: str | None = None) -> dict[str, MuscleOutlines]:
    """Each non-empty segment's outlines (status ``imported``), traced inside its bounding box."""
    author = default_author() if author is None else author
    time = now_stamp() if time is None else time
    out = {}
    boxes = lm.boxes()
    for seg in lm.segments:
        box = boxes.get(seg.name)
        if box is None:
            continue
        _, rows, cols = box
        slices = {}
        for k in range(box[0].start, box[0].stop):
            mask = np.zeros(lm.shape[1:], bool)
            mask[rows, cols] = lm.layers[seg.layer, k, rows, cols] == seg.value
            if mask.any():
                slices[k] = outline_from_mask(mask, status="imported", author=author, time=time)
        out[seg.name] = MuscleOutlines(seg.name, slices)
    return out


def _same_shape(a, b) -> bool:
    """Two slice outlines with the same regions and tendon, whoever made them and when."""
    return (
        len(a.regions) == len(b.regions)
        and len(a.tendon) == len(b.tendon)
        and all(x == y for x, y in zip(a.regions, b.regions))
        and all(x == y for x, y in zip(a.tendon, b.tendon))
    )


@dataclass
class LabelImport:
    """A label import, not yet saved: each muscle's outlines before and after, and what was left out.

    ``before`` and ``after`` make the import one undoable step in the GUI.
    """

    before: dict
    after: dict
    empty: list
    unknown: list
    resampled: list = field(default_factory=list)

    def replaced(self, name: str) -> list[int]:
        """Slices of ``name`` whose earlier outline the import replaces by another shape."""
        old = self.before[name].slices
        return [k for k, s in self.after[name].slices.items() if k in old and s is not old[k]]

    def edits(self, label: str = "import labels") -> dict[str, list[OutlineEdit]]:
        """Per muscle, the slice edits that turn ``before`` into ``after`` (the GUI's one undo step)."""
        out = {}
        for name, after in self.after.items():
            old = self.before[name].slices
            edits = [OutlineEdit(name, k, old.get(k), s, label) for k, s in after.slices.items() if old.get(k) is not s]
            if edits:
                out[name] = edits
        return out

    def to_dict(self) -> dict:
        return {
            "muscles": [
                {
                    "name": name,
                    "slices": sum(1 for s in o.slices.values() if s.status == "imported"),
                    "first_slice": min(o.slices),
                    "last_slice": max(o.slices),
                    "area_px": float(sum(s.area_px for s in o.slices.values() if s.status == "imported")),
                    "replaced_slices": self.replaced(name),
                }
                for name, o in self.after.items()
            ],
            "empty": list(self.empty),
            "unknown_values": [{"layer": layer, "value": value} for layer, value in self.unknown],
            "resampled": self.resampled,
        }


def plan_label_import(study, lm: LabelMap, *, resample: bool = False) -> LabelImport:
    """Trace ``lm`` into outlines of ``study`` (nothing is written).

    The label map must lie on the study's grid within half a voxel, or be
    resampled onto it when ``resample`` is True (see
    :func:`pipeline.io.label_grid.fit_to_grid`). An imported muscle keeps its
    earlier outlines on slices the label does not reach.
    """
    grid = (study.n_slices, *study.shape)
    fitted, resampled = fit_to_grid(lm, study.affine, grid, resample=resample)
    traced = trace_labels(fitted)
    empty = [s.name for s in lm.segments if s.name not in traced]
    before, after = {}, {}
    for name, outlines in traced.items():
        old = load_outlines(study, name)
        before[name] = old
        merged = dict(old.slices)
        for k, s in outlines.slices.items():
            if not (k in old.slices and _same_shape(old.slices[k], s)):
                merged[k] = s
        after[name] = MuscleOutlines(name, merged)
    return LabelImport(before, after, empty, list(lm.unknown), resampled=resampled)


def save_label_import(study, plan: LabelImport) -> list:
    """Save the imported outlines; a muscle whose outlines change keeps a copy as ``.<muscle>.before-import.json``.

    Returns the paths written.
    """
    paths = []
    for name, outlines in plan.after.items():
        old = plan.before[name]
        if old.slices and plan.replaced(name):
            target = outlines_path(study, name)
            paths.append(atomic_write_json(target.with_name(f".{name}.before-import.json"), outlines_to_json(old)))
        paths.append(save_outlines(study, outlines))
    return paths


def segment_colors(study) -> dict[str, tuple[float, ...]]:
    """Colours the study keeps for its muscles (from the label map it was made from), by name."""
    out = {}
    for s in study.meta.get("segments", []) if isinstance(study.meta, dict) else []:
        try:
            out[str(s["name"])] = tuple(float(c) for c in s["color"])[:3]
        except (KeyError, TypeError, ValueError):
            continue
    return out


def labels_from_study(study, muscles: list[str] | None = None) -> LabelMap:
    """The muscles' outlines rasterised into a label map on the study's grid.

    Each muscle is one segment with its own value; a muscle that overlaps one
    already placed goes to the first layer where it overlaps none.
    """
    names = list_outlined_muscles(study) if not muscles else list(muscles)
    if not names:
        raise MuscleBenchError(f"{study.root}: no outlined muscles to export")
    colors = segment_colors(study)
    grid = (study.n_slices, *study.shape)
    layers: list[np.ndarray] = []
    segments = []
    for i, name in enumerate(names):
        outlines = load_outlines(study, name)
        if not outlines.slices:
            raise MuscleBenchError(f"{study.root}: muscle {name!r} has no outlines")
        layer = next(
            (
                j
                for j, data in enumerate(layers)
                if not any(data[k][rasterize(s, study.shape)].any() for k, s in outlines.slices.items())
            ),
            len(layers),
        )
        if layer == len(layers):
            layers.append(np.zeros(grid, np.uint8 if len(names) < 256 else np.uint16))
        for k, s in outlines.slices.items():
            if 0 <= k < study.n_slices:
                layers[layer][k][rasterize(s, study.shape)] = i + 1
        segments.append(Segment(name, i + 1, layer, colors.get(name, PALETTE[i % len(PALETTE)])))
    return LabelMap(np.stack(layers), study.affine, segments, str(study.root))


def label_images(lm: LabelMap, *, background=(0, 0, 0)):
    """Yield each slice as an ``(H, W, 3) uint8`` image with every segment in its colour (later layers on top)."""
    for k in range(lm.shape[0]):
        image = np.empty((*lm.shape[1:], 3), np.uint8)
        image[:] = background
        for seg in lm.segments:
            inside = lm.layers[seg.layer, k] == seg.value
            image[inside] = np.round(np.asarray(seg.color) * 255).astype(np.uint8)
        yield image


def study_from_labels(lm: LabelMap, root: str | Path, *, name: str | None = None) -> tuple[Study, LabelImport]:
    """A new study at ``root`` whose slices show the labels in their colours, with the label map's geometry.

    The axes are reordered losslessly to the study's (columns to the left,
    rows posterior, slices inferior); the study's affine is then the label
    map's, so meshes and ``.points`` come out in its physical space. Each
    segment becomes a muscle with outlines of status ``imported``.

    Raises
    ------
    MuscleBenchError
        When ``root`` holds a study or other files, when the in-plane voxels
        are not square or the axes are oblique (a study's pixels are square
        and its slices transverse).
    """
    root = Path(root)
    if is_study(root) or (root.exists() and any(root.iterdir())):
        raise MuscleBenchError(f"{root}: expected a new or empty folder for the study, got one with files in it")
    oriented = reorient_labels(lm, STUDY_ORIENTATION)
    spacing = oriented.spacing
    extent = np.array(oriented.shape[::-1], float)
    if abs(spacing[0] - spacing[1]) * extent[:2].max() > 0.5 * spacing[:2].min():
        raise MuscleBenchError(
            f"{lm.source}: a study's pixels are square, the label map's are {spacing[0]:.4g} x {spacing[1]:.4g} mm"
            " (resample it to square pixels first)"
        )
    pixel = float(spacing[:2].mean())
    expected = np.diag([pixel, pixel, -spacing[2]])
    drift = np.linalg.norm(oriented.affine[:3, :3] - expected, axis=0) * extent
    if np.any(drift > 0.5 * spacing.min()):
        raise MuscleBenchError(
            f"{lm.source}: the label map's axes are oblique (directions "
            f"{np.round(oriented.affine[:3, :3].T, 4).tolist()}); a study's slices are transverse"
        )
    origin = oriented.affine[:3, 3]
    meta = {
        "source": f"label map {lm.source}",
        "segments": [s.to_dict() for s in oriented.segments],
    }
    study = Study.create(
        root,
        name or Path(lm.source).name.split(".")[0],
        label_images(oriented),
        pixel_mm=pixel,
        slice_spacing_mm=float(spacing[2]),
        z0_mm=float(origin[2]),
        origin_xy_mm=(float(origin[0]), float(origin[1])),
        meta=meta,
    )
    plan = plan_label_import(study, oriented)
    save_label_import(study, plan)
    return study, plan

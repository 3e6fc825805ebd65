"""Label maps in and out: 3D Slicer segmentations, NRRD and NIfTI label maps, PNG masks.

A :class:`LabelMap` is a stack of integer layers on one voxel grid, its
affine (``[col, row, k, 1]`` to world mm in
:data:`pipeline.geometry.WORLD_SPACE`, left-posterior-superior, as a study's)
and the segments it holds: a name, a colour, a layer and the value that marks
the segment's voxels in that layer. Layers let segments overlap, as in 3D
Slicer; a plain label map has one.

Files are read and written with pynrrd (``.seg.nrrd``, ``.nrrd``) and
nibabel (``.nii``, ``.nii.gz``; NIfTI's world is right-anterior-superior, so
x and y are negated on the way in and out); PNG masks with Pillow. Arrays are
``(K, H, W)`` (slice, row, column) like the study's mask stacks; files store
the column first.

:func:`fit_to_grid` puts a label map on a study's grid: losslessly when
:func:`geometry_differences` finds the grids the same within half a voxel,
by :func:`resample_labels` only when the user asks.
:mod:`pipeline.outline.labels` turns the labels into outlines and back.
"""

from __future__ import annotations

import csv
import io
import os
import shlex
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.geometry import WORLD_SPACE
from pipeline.io.atomic import atomic_write_text, temporary_path
from pipeline.io.images import MAX_IMAGE_BYTES, image_header, natural_key
from pipeline.io.outlines import check_muscle_name
from pipeline.io.validate import MAX_LABEL_MAP_BYTES, MAX_LABEL_VOXELS, check_file, read_bytes

#: File names :func:`read_labels` and :func:`write_labels` know.
LABEL_SUFFIXES = (".seg.nrrd", ".nrrd", ".nii", ".nii.gz")

#: NIfTI's world (RAS) from ours (LPS): x and y negated.
LPS_TO_RAS = np.diag([-1.0, -1.0, 1.0, 1.0])

#: Index axes (col, row, k) of a study's grid as world axes and signs (nibabel orientation).
STUDY_ORIENTATION = np.array([[0.0, 1.0], [1.0, 1.0], [2.0, -1.0]])

#: Segment colours when a file names none (RGB 0 to 1).
PALETTE = (
    (0.89, 0.10, 0.11),
    (0.22, 0.49, 0.72),
    (0.30, 0.69, 0.29),
    (0.60, 0.31, 0.64),
    (1.00, 0.50, 0.00),
    (1.00, 1.00, 0.20),
    (0.65, 0.34, 0.16),
    (0.97, 0.51, 0.75),
    (0.40, 0.76, 0.65),
    (0.99, 0.55, 0.38),
)


@dataclass(frozen=True)
class Segment:
    """One labelled structure: its name, colour, layer and label value."""

    name: str
    value: int = 1
    layer: int = 0
    color: tuple[float, ...] = PALETTE[0]

    def to_dict(self) -> dict:
        return {"name": self.name, "value": self.value, "layer": self.layer, "color": list(self.color)}


@dataclass
class LabelMap:
    """Integer layers on one grid, its affine and the segments they hold.

    Attributes
    ----------
    layers : (L, K, H, W) ndarray of unsigned int
        0 is background; a segment's voxels hold its value in its layer.
    affine : (4, 4) ndarray
        ``[col, row, k, 1]`` to world mm, left-posterior-superior.
    segments : list of Segment
    source : str
        Where the map came from, for messages.
    unknown : list of (int, int)
        ``(layer, value)`` pairs found in the data that no segment names.
    cropped : bool
        The file may hold a crop of the grid it was drawn on (3D Slicer
        writes segmentations cropped to their extent), so it is placed on a
        study's grid by its origin, whole voxels away.
    """

    layers: np.ndarray
    affine: np.ndarray
    segments: list = field(default_factory=list)
    source: str = "label map"
    unknown: list = field(default_factory=list)
    cropped: bool = False

    def __post_init__(self) -> None:
        layers = np.asarray(self.layers)
        if layers.ndim == 3:
            layers = layers[None]
        if layers.ndim != 4 or 0 in layers.shape:
            raise MuscleBenchError(f"{self.source}: expected a non-empty 3D label volume, got shape {layers.shape}")
        if not np.issubdtype(layers.dtype, np.integer):
            raise MuscleBenchError(f"{self.source}: label values must be integers, got {layers.dtype}")
        self.layers = layers
        self.affine = _check_affine(self.affine, self.source)

    @property
    def shape(self) -> tuple[int, ...]:
        """``(K, H, W)`` of the grid."""
        return tuple(int(n) for n in self.layers.shape[1:])

    @property
    def spacing(self) -> np.ndarray:
        """Voxel size in mm along col, row and slice."""
        return np.linalg.norm(self.affine[:3, :3], axis=0)

    def segment(self, name: str) -> Segment:
        for s in self.segments:
            if s.name == name:
                return s
        raise MuscleBenchError(f"{self.source}: no segment {name!r}; it has {', '.join(s.name for s in self.segments)}")

    def mask(self, segment: Segment | str) -> np.ndarray:
        """``(K, H, W)`` bool voxels of ``segment``."""
        seg = self.segment(segment) if isinstance(segment, str) else segment
        return self.layers[seg.layer] == seg.value

    def boxes(self) -> dict[str, tuple[slice, slice, slice] | None]:
        """Each segment's bounding box as ``(K, H, W)`` slices (None when empty), in one pass per layer."""
        from scipy.ndimage import find_objects

        out: dict[str, tuple[slice, slice, slice] | None] = {}
        for layer in range(self.layers.shape[0]):
            segs = [s for s in self.segments if s.layer == layer]
            if not segs:
                continue
            top = max(s.value for s in segs)
            data = self.layers[layer]
            if data.max(initial=0) > top:
                data = np.where(data <= top, data, 0)
            objects = find_objects(data, max_label=top)
            for s in segs:
                out[s.name] = objects[s.value - 1] if s.value >= 1 else None
        return out

    def empty_segments(self) -> list[str]:
        """Names of the segments with no voxels."""
        return [name for name, box in self.boxes().items() if box is None]


def _check_affine(affine, source: str) -> np.ndarray:
    a = np.asarray(affine, float)
    if a.shape != (4, 4) or not np.all(np.isfinite(a)):
        raise MuscleBenchError(f"{source}: expected a finite 4x4 affine, got {a.tolist() if a.size <= 16 else a.shape}")
    if abs(np.linalg.det(a[:3, :3])) < 1e-12:
        raise MuscleBenchError(f"{source}: the voxel axes are degenerate (space directions {a[:3, :3].T.tolist()})")
    return a


def _unknown_values(layers: np.ndarray, segments: list[Segment]) -> list[tuple[int, int]]:
    named = {(s.layer, s.value) for s in segments}
    return [
        (layer, int(v))
        for layer in range(layers.shape[0])
        for v in np.unique(layers[layer])
        if v != 0 and (layer, int(v)) not in named
    ]


def _as_labels(data: np.ndarray, source: str) -> np.ndarray:
    """Integer label values from whatever the file stored (floats must be whole, non-negative)."""
    data = np.asarray(data)
    if np.issubdtype(data.dtype, np.bool_):
        return data.astype(np.uint8)
    if np.issubdtype(data.dtype, np.floating):
        if not np.all(np.isfinite(data)):
            raise MuscleBenchError(f"{source}: expected label values, got NaN or infinity")
        if not np.array_equal(data, np.round(data)):
            raise MuscleBenchError(f"{source}: expected whole-number label values, got fractions (an intensity image?)")
    elif not np.issubdtype(data.dtype, np.integer):
        raise MuscleBenchError(f"{source}: expected integer label values, got {data.dtype}")
    lo, hi = (data.min(), data.max()) if data.size else (0, 0)
    if lo < 0:
        raise MuscleBenchError(f"{source}: expected label values >= 0, got {lo}")
    dtype = np.uint8 if hi < 256 else np.uint16 if hi < 65536 else np.uint32
    return data.astype(dtype, copy=False)


# -- names --------------------------------------------------------------------
def read_names(path: str | Path) -> dict[int, tuple[str, tuple[float, ...] | None]]:
    """Label names (and colours) by value from a CSV or an ITK-SNAP label description file.

    CSV rows are ``value,name[,r,g,b]`` (a header row is skipped; colours 0 to
    255 or 0 to 1); ITK-SNAP's ``IDX R G B A VIS MSH "LABEL"`` lines and 3D
    Slicer colour tables (``value name r g b a``) are read too.
    """
    path = Path(path)
    if not path.is_file():
        raise FormatError(path, None, "expected a label names file, got no such file")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise FormatError(path, None, f"expected UTF-8 text, got {exc}") from None
    names: dict[int, tuple[str, tuple[float, ...] | None]] = {}
    comma = "," in text
    rows = csv.reader(text.splitlines()) if comma else (shlex.split(line, comments=True) for line in text.splitlines())
    for line_no, row in enumerate(rows, start=1):
        row = [c.strip() for c in row]
        if not row or not row[0] or row[0].startswith("#"):
            continue
        try:
            value = int(row[0])
        except ValueError:
            if line_no == 1 or not names:
                continue  # a header row
            raise FormatError(path, line_no, f"expected a label value, got {row[0]!r}") from None
        if comma or len(row) < 8:
            if len(row) < 2:
                raise FormatError(path, line_no, f"expected value,name[,r,g,b], got {','.join(row)!r}")
            name, rgb = row[1], row[2:5]
        else:  # ITK-SNAP: IDX R G B A VIS MSH LABEL
            name, rgb = row[7], row[1:4]
        color = None
        if len(rgb) == 3:
            try:
                c = np.array([float(v) for v in rgb])
            except ValueError:
                raise FormatError(path, line_no, f"expected three colour numbers, got {rgb}") from None
            color = tuple(float(v) for v in (c / 255.0 if c.max() > 1.0 else c))
        if value <= 0:
            continue  # background ("Clear Label" in ITK-SNAP)
        check_muscle_name(name)
        names[value] = (name, color)
    if not names:
        raise FormatError(path, None, "expected at least one label value and name, got none")
    return names


def _named_segments(layers: np.ndarray, names: dict | None) -> list[Segment]:
    """Segments of a plain label map: the named values, or every value found when there are no names."""
    if names:
        return [
            Segment(name, value, 0, color or PALETTE[i % len(PALETTE)])
            for i, (value, (name, color)) in enumerate(sorted(names.items()))
        ]
    values = [int(v) for v in np.unique(layers) if v != 0]
    return [Segment(f"label_{v}", v, 0, PALETTE[i % len(PALETTE)]) for i, v in enumerate(values)]


# -- reading ----------------------------------------------------------------
def label_kind(path: str | Path) -> str:
    """``"seg.nrrd"``, ``"nrrd"``, ``"nifti"`` or ``"png"`` (a folder) for ``path``."""
    path = Path(path)
    name = path.name.lower()
    if path.is_dir():
        return "png"
    if name.endswith(".seg.nrrd"):
        return "seg.nrrd"
    if name.endswith(".nrrd"):
        return "nrrd"
    if name.endswith((".nii", ".nii.gz")):
        return "nifti"
    raise MuscleBenchError(
        f"{path}: expected a label map ({', '.join(LABEL_SUFFIXES)}) or a folder of PNG masks, got {path.name!r}"
    )


def read_labels(
    path: str | Path, *, names: dict | None = None, grid: tuple[np.ndarray, tuple[int, ...]] | None = None
) -> LabelMap:
    """Read a label map from a ``.seg.nrrd``, ``.nrrd``, ``.nii``/``.nii.gz`` file or a folder of PNG masks.

    Parameters
    ----------
    path : str or Path
    names : dict, optional
        Value to ``(name, colour)`` (:func:`read_names`) for plain label maps;
        values in the data missing from it are listed in ``unknown``.
    grid : (affine, (K, H, W)), optional
        The geometry of PNG masks, which carry none (a study's).
    """
    path = Path(path)
    kind = label_kind(path)
    if not path.exists():
        raise FormatError(path, None, "expected a label map, got no such file")
    if kind == "seg.nrrd":
        lm = read_segmentation(path)
    elif kind == "nrrd":
        lm = _read_nrrd_labels(path, names)
    elif kind == "nifti":
        lm = _read_nifti(path, names)
    else:
        if grid is None:
            raise MuscleBenchError(f"{path}: PNG masks carry no geometry; they are read onto a study's grid")
        lm = read_png_masks(path, affine=grid[0], shape=grid[1], names=names)
    return lm


def _nrrd(path: Path):
    import nrrd

    check_file(path, limit=MAX_LABEL_MAP_BYTES, what="NRRD file")
    try:
        header = nrrd.read_header(str(path))
        voxels = int(np.prod([int(s) for s in header.get("sizes", [])], dtype=np.int64))
    except Exception as exc:  # pynrrd raises its own error types and ValueError
        raise FormatError(path, None, f"expected an NRRD volume, got an unreadable header ({exc})") from exc
    if voxels > MAX_LABEL_VOXELS:
        raise FormatError(path, None, f"expected at most {MAX_LABEL_VOXELS} voxels, got {voxels}")
    try:
        return nrrd.read(str(path), index_order="F")
    except Exception as exc:  # pynrrd raises its own error types and ValueError
        raise FormatError(path, None, f"expected an NRRD volume, got an unreadable file ({exc})") from exc


def _nrrd_affine(header: dict, path: Path, axes: list[int]) -> np.ndarray:
    """The LPS affine of the NRRD spatial ``axes`` from ``space``, ``space directions`` and ``space origin``."""
    affine = np.eye(4)
    if "space directions" in header:
        directions = np.asarray(header["space directions"], float)
        affine[:3, :3] = directions[axes].T
    elif "spacings" in header:
        affine[:3, :3] = np.diag(np.asarray(header["spacings"], float)[axes])
    if "space origin" in header:
        affine[:3, 3] = np.asarray(header["space origin"], float)
    space = str(header.get("space", WORLD_SPACE)).lower()
    if space in ("right-anterior-superior", "ras"):
        affine = LPS_TO_RAS @ affine
    elif space not in (WORLD_SPACE, "lps", "scanner-xyz", "3d-right-handed"):
        raise FormatError(path, None, f"expected an anatomical 3D space, got space {space!r}")
    if not np.all(np.isfinite(affine)):
        raise FormatError(path, None, f"expected finite space directions and origin, got {affine[:3].tolist()}")
    return affine


def read_segmentation(path: str | Path) -> LabelMap:
    """Read a 3D Slicer ``.seg.nrrd``: its layers, segment names, colours and label values."""
    path = Path(path)
    data, header = _nrrd(path)
    kinds = [str(k).lower() for k in header.get("kinds", ["domain"] * data.ndim)]
    if data.ndim == 4 and kinds and kinds[0] not in ("domain", "space"):
        axes, layers = [1, 2, 3], data
    elif data.ndim == 3:
        axes, layers = [0, 1, 2], data[None]
    else:
        raise FormatError(path, None, f"expected a 3D segmentation (with an optional layer axis), got {data.shape}")
    affine = _nrrd_affine(header, path, axes)
    layers = np.ascontiguousarray(_as_labels(layers, str(path)).transpose(0, 3, 2, 1))
    segments = []
    i = 0
    while f"Segment{i}_ID" in header or f"Segment{i}_Name" in header:
        key = f"Segment{i}_"
        try:
            name = str(header.get(key + "Name") or header.get(key + "ID"))
            value = int(header.get(key + "LabelValue", 1))
            layer = int(header.get(key + "Layer", 0))
            rgb = [float(v) for v in str(header.get(key + "Color", "")).split()] or list(PALETTE[i % len(PALETTE)])
        except ValueError as exc:
            raise FormatError(path, None, f"expected numbers in the {key}* keys, got {exc}") from None
        if len(rgb) != 3 or not 0 <= layer < layers.shape[0]:
            raise FormatError(path, None, f"expected an RGB colour and a layer below {layers.shape[0]} for {key}")
        segments.append(Segment(check_muscle_name(name.strip()), value, layer, tuple(rgb)))
        i += 1
    if not segments:
        segments = _named_segments(layers, None)
    cropped = "Segmentation_ReferenceImageExtentOffset" in header
    return LabelMap(layers, affine, segments, str(path), _unknown_values(layers, segments), cropped)


def _read_nrrd_labels(path: Path, names: dict | None) -> LabelMap:
    data, header = _nrrd(path)
    if data.ndim != 3:
        raise FormatError(path, None, f"expected a 3D label volume, got {data.ndim} dimensions")
    affine = _nrrd_affine(header, path, [0, 1, 2])
    layers = np.ascontiguousarray(_as_labels(data, str(path)).transpose(2, 1, 0))[None]
    segments = _named_segments(layers, names)
    return LabelMap(layers, affine, segments, str(path), _unknown_values(layers, segments))


def _read_nifti(path: Path, names: dict | None) -> LabelMap:
    import nibabel as nib

    check_file(path, limit=MAX_LABEL_MAP_BYTES, what="NIfTI file")
    try:
        img: Any = nib.load(str(path))
        voxels = int(np.prod(img.shape, dtype=np.int64))
        if voxels > MAX_LABEL_VOXELS:
            raise FormatError(path, None, f"expected at most {MAX_LABEL_VOXELS} voxels, got {voxels}")
        data = np.asanyarray(img.dataobj)
    except FormatError:
        raise
    except Exception as exc:  # nibabel raises ImageFileError, EOFError, zlib errors...
        raise FormatError(path, None, f"expected a NIfTI image, got an unreadable file ({exc})") from exc
    while data.ndim > 3 and data.shape[-1] == 1:
        data = data[..., 0]
    if data.ndim != 3:
        raise FormatError(path, None, f"expected a 3D label volume, got shape {data.shape}")
    affine = LPS_TO_RAS @ np.asarray(img.affine, dtype=float)
    layers = np.ascontiguousarray(_as_labels(data, str(path)).transpose(2, 1, 0))[None]
    segments = _named_segments(layers, names)
    return LabelMap(layers, affine, segments, str(path), _unknown_values(layers, segments))


def _png_values(path: Path) -> np.ndarray:
    from PIL import Image

    data = read_bytes(path, limit=MAX_IMAGE_BYTES, what="mask image")
    image_header(path, data)
    try:
        with Image.open(io.BytesIO(data)) as im:
            if im.mode in ("RGB", "RGBA"):
                rgb = np.asarray(im.convert("RGB"))
                if not (np.array_equal(rgb[..., 0], rgb[..., 1]) and np.array_equal(rgb[..., 0], rgb[..., 2])):
                    raise FormatError(path, None, "expected a grey or palette mask, got colours in an RGB image")
                return rgb[..., 0]
            return np.asarray(im if im.mode in ("P", "L", "I;16", "I") else im.convert("L"))
    except FormatError:
        raise
    except Exception as exc:  # Pillow raises many kinds on broken files
        raise FormatError(path, None, f"expected a PNG mask, got an unreadable file ({exc})") from exc


def _png_files(folder: Path) -> list[Path]:
    return sorted((p for p in folder.iterdir() if p.suffix.lower() == ".png"), key=lambda p: natural_key(p.name))


def read_png_masks(
    folder: str | Path, *, affine: np.ndarray, shape: tuple[int, ...], names: dict | None = None
) -> LabelMap:
    """Read PNG masks onto a grid: one label image per slice, or one folder of binary masks per muscle.

    Files are taken in natural order (``2.png`` before ``10.png``), one per
    slice. In a folder of folders each sub-folder is a muscle named after it
    and any non-zero pixel is inside; otherwise the pixel values are the labels.
    """
    folder = Path(folder)
    shape = tuple(int(n) for n in shape)
    subfolders = sorted(
        (p for p in folder.iterdir() if p.is_dir() and _png_files(p)), key=lambda p: natural_key(p.name)
    )
    stacks = [(p.name, _png_files(p)) for p in subfolders] if subfolders else [(None, _png_files(folder))]
    if not stacks[0][1]:
        raise FormatError(folder, None, "expected PNG masks (one per slice) or folders of them, got none")
    layers = np.zeros((1, *shape), np.uint16 if len(stacks) > 255 else np.uint8)
    segments: list[Segment] = []
    for index, (muscle, files) in enumerate(stacks):
        where = folder / muscle if muscle else folder
        if len(files) != shape[0]:
            raise FormatError(where, None, f"size: expected {shape[0]} masks (one per slice), got {len(files)}")
        for k, f in enumerate(files):
            values = _png_values(f)
            if values.shape != shape[1:]:
                raise FormatError(
                    f, None, f"size: expected a {shape[2]}x{shape[1]} mask, got {values.shape[1]}x{values.shape[0]}"
                )
            if muscle is None:
                layers[0, k] = _as_labels(values, str(f))
            else:
                inside = values != 0
                if np.any(layers[0, k][inside]):
                    raise FormatError(f, None, f"expected {muscle} not to overlap an earlier muscle's mask")
                layers[0, k][inside] = index + 1
        if muscle is not None:
            segments.append(Segment(check_muscle_name(muscle), index + 1, 0, PALETTE[index % len(PALETTE)]))
    if not subfolders:
        segments = _named_segments(layers, names)
    return LabelMap(layers, affine, segments, str(folder), _unknown_values(layers, segments))


# -- geometry -----------------------------------------------------------------
def reorient_labels(lm: LabelMap, orientation: np.ndarray = STUDY_ORIENTATION) -> LabelMap:
    """The same voxels with the index axes flipped and swapped to ``orientation`` (a study's by default).

    Lossless: only the order in which the voxels are stored changes, and the
    affine with it, so every voxel keeps its place in the world.
    """
    from nibabel.orientations import apply_orientation, inv_ornt_aff, io_orientation, ornt_transform

    current = io_orientation(lm.affine)
    transform = ornt_transform(current, np.asarray(orientation, float))
    if np.array_equal(transform, [[0, 1], [1, 1], [2, 1]]):
        return lm
    ijk = lm.layers.transpose(3, 2, 1, 0)
    moved = apply_orientation(ijk, transform)
    affine = lm.affine @ inv_ornt_aff(transform, ijk.shape[:3])
    return LabelMap(
        np.ascontiguousarray(moved.transpose(3, 2, 1, 0)), affine, lm.segments, lm.source, lm.unknown, lm.cropped
    )


def geometry_differences(
    lm: LabelMap, affine: np.ndarray, shape: tuple[int, ...], *, tolerance_voxels: float = 0.5
) -> list[str]:
    """How the label map's grid differs from ``affine`` and ``shape`` by more than ``tolerance_voxels``.

    Size must match exactly; spacing, orientation and origin are compared by
    how far they move a voxel centre (at the far corner of the grid), in
    voxels of the study. An empty list means the grids agree.
    """
    a = np.asarray(affine, float)
    shape = tuple(int(n) for n in shape)
    diffs = []
    if lm.shape != shape:
        diffs.append(f"size {_xyz(lm.shape[::-1], '{:d}')} voxels, the study's {_xyz(shape[::-1], '{:d}')}")
    extent = np.array(shape[::-1], float) - 1.0
    spacing = np.linalg.norm(a[:3, :3], axis=0)
    mine = lm.spacing
    if np.any(np.abs(mine - spacing) * np.maximum(extent, 1.0) > tolerance_voxels * spacing):
        diffs.append(f"spacing {_xyz(mine)} mm, the study's {_xyz(spacing)} mm")
    units = lm.affine[:3, :3] / mine
    study_units = a[:3, :3] / spacing
    drift = np.linalg.norm(units - study_units, axis=0) * extent * spacing
    if np.any(drift > tolerance_voxels * spacing.min()):
        angles = np.degrees(np.arccos(np.clip((units * study_units).sum(axis=0), -1.0, 1.0)))
        diffs.append(
            "orientation: the column, row and slice axes turn by "
            f"{_xyz(angles, '{:.2f}')} degrees from the study's (directions {np.round(lm.affine[:3, :3].T, 4).tolist()}"
            f", the study's {np.round(a[:3, :3].T, 4).tolist()})"
        )
    offset = np.linalg.solve(a[:3, :3], lm.affine[:3, 3] - a[:3, 3])
    if np.any(np.abs(offset) > tolerance_voxels):
        diffs.append(
            f"origin {_xyz(lm.affine[:3, 3])} mm, the study's {_xyz(a[:3, 3])} mm "
            f"(off by {_xyz(offset, '{:.2f}')} voxels)"
        )
    return diffs


def place_crop(lm: LabelMap, affine: np.ndarray, shape: tuple[int, ...]) -> LabelMap | None:
    """A cropped label map padded onto a grid with the same spacing and orientation, by its origin.

    Returns None when spacing or orientation differ (the full check then
    names them). Raises when labelled voxels would fall outside the grid.
    """
    shape = tuple(int(n) for n in shape)
    a = np.asarray(affine, float)
    axes = [d for d in geometry_differences(lm, a, shape) if d.startswith(("spacing", "orientation"))]
    if axes:
        return None
    start = np.round(np.linalg.solve(a[:3, :3], lm.affine[:3, 3] - a[:3, 3])).astype(int)[::-1]  # (k, row, col)
    stop = start + np.array(lm.shape)
    lo, hi = np.maximum(start, 0), np.minimum(stop, shape)
    out = np.zeros((lm.layers.shape[0], *shape), lm.layers.dtype)
    inside = tuple(slice(int(a0 - s0), int(b0 - s0)) for a0, b0, s0 in zip(lo, hi, start))
    kept = int(np.count_nonzero(lm.layers[(slice(None), *inside)])) if np.all(hi > lo) else 0
    lost = int(np.count_nonzero(lm.layers)) - kept
    if lost:
        raise MuscleBenchError(
            f"{lm.source}: {lost} labelled voxels lie outside the study's grid "
            f"(the label map starts at voxel {_xyz(start[::-1], '{:d}')} of the study, which has "
            f"{_xyz(shape[::-1], '{:d}')})"
        )
    if np.all(hi > lo):
        out[(slice(None), *(slice(int(l0), int(h0)) for l0, h0 in zip(lo, hi)))] = lm.layers[(slice(None), *inside)]
    return LabelMap(out, a, lm.segments, lm.source, lm.unknown)


def _xyz(values, fmt: str = "{:.4g}") -> str:
    return " x ".join(fmt.format(int(v)) if "d" in fmt else fmt.format(float(v) + 0.0) for v in values)


def resample_labels(lm: LabelMap, affine: np.ndarray, shape: tuple[int, ...]) -> LabelMap:
    """The label map on another grid, nearest voxel (labels never blend)."""
    from scipy.ndimage import affine_transform

    a = _check_affine(affine, "study")
    shape = tuple(int(n) for n in shape)
    to_source = np.linalg.solve(lm.affine, a)  # study ijk -> label ijk
    out = np.empty((lm.layers.shape[0], *shape), lm.layers.dtype)
    for i, layer in enumerate(lm.layers):
        moved = affine_transform(
            layer.transpose(2, 1, 0),
            to_source[:3, :3],
            offset=to_source[:3, 3],
            output_shape=shape[::-1],
            order=0,
            mode="constant",
            cval=0,
        )
        out[i] = moved.transpose(2, 1, 0)
    return LabelMap(out, a, lm.segments, lm.source, lm.unknown)


def fit_to_grid(
    lm: LabelMap, affine: np.ndarray, shape: tuple[int, ...], *, resample: bool = False
) -> tuple[LabelMap, list[str]]:
    """The label map on a study's grid: reoriented losslessly, then checked, or resampled when asked.

    Returns the label map on the grid and the differences resampling removed
    (empty when none was needed).

    Raises
    ------
    MuscleBenchError
        When the grids differ beyond half a voxel and ``resample`` is False,
        naming every difference.
    """
    oriented = reorient_labels(lm, io_study_orientation(affine))
    if oriented.cropped:
        placed = place_crop(oriented, affine, shape)
        if placed is not None:
            return placed, []
    diffs = geometry_differences(oriented, affine, shape)
    if not diffs:
        return LabelMap(oriented.layers, np.asarray(affine, float), lm.segments, lm.source, lm.unknown), []
    if not resample:
        raise MuscleBenchError(
            f"{lm.source}: the label map's geometry differs from the study's: {'; '.join(diffs)} "
            "(resample it onto the study's grid with --resample)"
        )
    return resample_labels(lm, affine, shape), diffs


def io_study_orientation(affine: np.ndarray) -> np.ndarray:
    """The nibabel orientation of a grid's index axes."""
    from nibabel.orientations import io_orientation

    return io_orientation(np.asarray(affine, float))


# -- writing ----------------------------------------------------------------
def _temporary_with(path: Path, suffix: str) -> Path:
    """A fresh temporary name beside ``path`` ending in ``suffix`` (nibabel picks compression by name)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    return Path(tmp)


def _replace(write, tmp: Path, path: Path) -> Path:
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _segment_extent(box) -> str:
    if box is None:
        return "0 -1 0 -1 0 -1"
    k, r, c = box
    return f"{c.start} {c.stop - 1} {r.start} {r.stop - 1} {k.start} {k.stop - 1}"


def write_segmentation(path: str | Path, lm: LabelMap) -> Path:
    """Write a 3D Slicer segmentation (``.seg.nrrd``), atomically.

    One layer is a 3D volume; several are 4D with the layer axis first (kind
    ``list``), as Slicer writes overlapping segments. Each segment's
    ``SegmentN_ID``, ``_Name``, ``_Color``, ``_LabelValue``, ``_Layer``,
    ``_Extent`` and ``_Tags`` are in the header; the space is
    left-posterior-superior.
    """
    import nrrd

    path = Path(path)
    if not path.name.lower().endswith(".seg.nrrd"):
        raise MuscleBenchError(f"{path}: a segmentation is written as .seg.nrrd")
    data = lm.layers.transpose(0, 3, 2, 1)  # (L, col, row, k)
    directions = lm.affine[:3, :3].T
    header: dict = {"type": str(np.dtype(data.dtype)), "space": WORLD_SPACE, "space origin": lm.affine[:3, 3].copy()}
    if data.shape[0] == 1:
        data = data[0]
        header.update({"dimension": 3, "space directions": directions, "kinds": ["domain"] * 3})
    else:
        header.update(
            {
                "dimension": 4,
                "space directions": np.vstack([np.full(3, np.nan), directions]),
                "kinds": ["list", "domain", "domain", "domain"],
            }
        )
    header["encoding"] = "gzip"
    boxes = lm.boxes()
    for i, seg in enumerate(lm.segments):
        if not seg.name or "|" in seg.name:
            raise MuscleBenchError(f"segment name must be non-empty without '|', got {seg.name!r}")
        key = f"Segment{i}_"
        header.update(
            {
                key + "ID": f"Segment_{i + 1}",
                key + "Name": seg.name,
                key + "NameAutoGenerated": "0",
                key + "Color": " ".join(f"{c:.6g}" for c in seg.color),
                key + "ColorAutoGenerated": "0",
                key + "LabelValue": str(seg.value),
                key + "Layer": str(seg.layer),
                key + "Extent": _segment_extent(boxes.get(seg.name)),
                key + "Tags": "Segmentation.Status:inprogress|Source:MuscleBench|",
            }
        )
    header.update(
        {
            "Segmentation_MasterRepresentation": "Binary labelmap",
            "Segmentation_ContainedRepresentationNames": "Binary labelmap|",
            "Segmentation_ReferenceImageExtentOffset": "0 0 0",
            "Segmentation_ConversionParameters": "",
        }
    )
    return _replace(
        lambda tmp: nrrd.write(str(tmp), np.ascontiguousarray(data), header, index_order="F"),
        temporary_path(path),
        path,
    )


def flatten_layers(lm: LabelMap) -> tuple[np.ndarray, list[Segment], int]:
    """One ``(K, H, W)`` layer holding every segment, each with its own value.

    Returns the layer, the renumbered segments and the number of voxels where
    a later segment covered an earlier one (a single label map cannot hold
    overlaps).
    """
    top = len(lm.segments)
    flat = np.zeros(lm.shape, np.uint8 if top < 256 else np.uint16)
    segments, overlaps = [], 0
    boxes = lm.boxes()
    for i, seg in enumerate(lm.segments):
        box = boxes.get(seg.name)
        segments.append(Segment(seg.name, i + 1, 0, seg.color))
        if box is None:
            continue
        inside = lm.layers[seg.layer][box] == seg.value
        overlaps += int(np.count_nonzero(flat[box][inside]))
        flat[box][inside] = i + 1
    return flat, segments, overlaps


def write_nifti(path: str | Path, lm: LabelMap) -> tuple[Path, Path, int]:
    """Write a NIfTI label map (``.nii`` or ``.nii.gz``) and an ITK-SNAP label description beside it.

    The affine is stored as both the qform and the sform (scanner space, mm)
    in NIfTI's right-anterior-superior world, so ITK-SNAP, 3D Slicer and
    nibabel place the voxels where the study does. Segments get the values 1
    to N; their names and colours go to ``<name>.label.txt`` (ITK-SNAP's
    *Import label descriptions*; :func:`read_names` reads it back).

    Returns
    -------
    path, names_path, overlapping_voxels
    """
    import nibabel as nib

    path = Path(path)
    name = path.name.lower()
    suffix = ".nii.gz" if name.endswith(".nii.gz") else ".nii" if name.endswith(".nii") else None
    if suffix is None:
        raise MuscleBenchError(f"{path}: a NIfTI label map is written as .nii or .nii.gz")
    flat, segments, overlaps = flatten_layers(lm)
    ras = LPS_TO_RAS @ lm.affine
    img = nib.Nifti1Image(np.ascontiguousarray(flat.transpose(2, 1, 0)), ras)
    img.set_qform(ras, code=1)
    img.set_sform(ras, code=1)
    img.header.set_xyzt_units("mm")
    img.header.set_intent("label")
    _replace(lambda tmp: nib.save(img, str(tmp)), _temporary_with(path, suffix), path)
    names_path = path.with_name(path.name[: -len(suffix)] + ".label.txt")
    lines = [
        "# ITK-SnAP Label Description File",
        "# IDX   -R-  -G-  -B-  -A--  VIS MSH  LABEL",
        '    0     0    0    0        0  0  0    "Clear Label"',
    ]
    for seg in segments:
        r, g, b = (int(round(255 * c)) for c in seg.color)
        lines.append(f'{seg.value:5d} {r:5d} {g:4d} {b:4d}        1  1  1    "{seg.name}"')
    atomic_write_text(names_path, "\n".join(lines) + "\n")
    return path, names_path, overlaps


def write_labels(path: str | Path, lm: LabelMap) -> dict:
    """Write ``lm`` as ``.seg.nrrd`` or NIfTI by the name of ``path``; what was written."""
    kind = label_kind(path)
    if kind == "seg.nrrd":
        return {"path": str(write_segmentation(path, lm)), "format": "3D Slicer segmentation", "overlapping_voxels": 0}
    if kind == "nifti":
        out, names, overlaps = write_nifti(path, lm)
        return {"path": str(out), "names": str(names), "format": "NIfTI label map", "overlapping_voxels": overlaps}
    raise MuscleBenchError(f"{path}: labels are exported as .seg.nrrd, .nii or .nii.gz")

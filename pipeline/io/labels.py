"""Label maps in: 3D Slicer segmentations, NRRD and NIfTI label maps, PNG masks.

Reads a :class:`~pipeline.io.label_map.LabelMap` (the model, in
:mod:`pipeline.io.label_map`) from a file, checking it as untrusted input.

Files are read and written with pynrrd (``.seg.nrrd``, ``.nrrd``) and
nibabel (``.nii``, ``.nii.gz``; NIfTI's world is right-anterior-superior, so
x and y are negated on the way in and out); PNG masks with Pillow. Arrays are
``(K, H, W)`` (slice, row, column) like the study's mask stacks; files store
the column first.

:func:`pipeline.io.label_grid.fit_to_grid` puts a label map on a study's
grid: losslessly when the grids are the same within half a voxel, by
resampling only when the user asks. :mod:`pipeline.io.label_write` writes
label maps out. The public names of the model, the grid fitting and the
writers are importable from here too. :mod:`pipeline.outline.labels` turns the labels into outlines and back.
"""

from __future__ import annotations

import csv
import io
import shlex
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.geometry import WORLD_SPACE
from pipeline.io.images import MAX_IMAGE_BYTES, image_header, natural_key
from pipeline.io.label_grid import (
    fit_to_grid,
    geometry_differences,
    io_study_orientation,
    place_crop,
    reorient_labels,
    resample_labels,
)
from pipeline.io.label_map import LABEL_SUFFIXES, LPS_TO_RAS, PALETTE, STUDY_ORIENTATION, LabelMap, Segment, label_kind
from pipeline.io.label_write import flatten_layers, write_labels, write_nifti, write_segmentation
from pipeline.io.outlines import check_muscle_name
from pipeline.io.validate import MAX_LABEL_MAP_BYTES, MAX_LABEL_VOXELS, check_file, read_bytes

__all__ = [
    "LABEL_SUFFIXES",
    "LPS_TO_RAS",
    "PALETTE",
    "STUDY_ORIENTATION",
    "LabelMap",
    "Segment",
    "fit_to_grid",
    "flatten_layers",
    "geometry_differences",
    "io_study_orientation",
    "label_kind",
    "place_crop",
    "read_labels",
    "read_names",
    "read_png_masks",
    "read_segmentation",
    "reorient_labels",
    "resample_labels",
    "write_labels",
    "write_nifti",
    "write_segmentation",
]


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

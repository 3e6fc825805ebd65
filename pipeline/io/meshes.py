"""Writing and reading reconstructed meshes and label volumes.

Meshes are VTK XML PolyData (``.vtp``) with the parameters and reports of
every stage that made them in the field data (one JSON string, key
``musclebench``), so a mesh says how it was built. They export for other
programs in the formats registered in :data:`EXPORT_FORMATS` (STL, PLY,
OBJ). A muscle's binary volume is written as a plain NRRD label map and
as a 3D Slicer segmentation (``.seg.nrrd``: a standard
NRRD whose header carries ``Segment0_Name``, ``Segment0_Color`` and the other
``SegmentN_*`` keys). World space is the study's: x along columns, y along
rows (posterior is larger y), z superior, which NRRD names
``left-posterior-superior`` (:data:`pipeline.geometry.WORLD_SPACE`). Every write goes to
a temporary file in the target folder, renamed when complete.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyvista as pv

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.geometry import WORLD_SPACE
from pipeline.io.atomic import temporary_path
from pipeline.io.validate import MAX_MESH_BYTES, check_file
from pipeline.registry import Registry

#: Field-data key holding a mesh's JSON metadata.
METADATA_KEY = "musclebench"


@dataclass(frozen=True)
class MeshFormat:
    """A format :func:`export_mesh` writes.

    Attributes
    ----------
    suffix : str
        The file extension, with its dot (``".stl"``).
    label : str
        Its name for a user.
    write : callable
        ``write(mesh, path)`` writes a triangle mesh to ``path`` (a
        temporary file with the format's suffix).
    """

    suffix: str
    label: str
    write: Callable[[pv.PolyData, Path], None]

    @property
    def name(self) -> str:
        """The suffix without its dot, as the command line takes it."""
        return self.suffix.lstrip(".")


#: Formats :func:`export_mesh` writes, by file extension (with its dot).
EXPORT_FORMATS: Registry[MeshFormat] = Registry("export format")


def register_export_format(fmt: MeshFormat) -> MeshFormat:
    """Register ``fmt`` under its suffix."""
    return EXPORT_FORMATS.register(fmt.suffix, fmt)


def _pyvista_writer(*, binary: bool) -> Callable[[pv.PolyData, Path], None]:
    def write(mesh: pv.PolyData, path: Path) -> None:
        pv.PolyData(mesh.points, mesh.faces).save(path, binary=binary)

    return write


register_export_format(MeshFormat(".stl", "STL (binary)", _pyvista_writer(binary=True)))
register_export_format(MeshFormat(".ply", "PLY (binary)", _pyvista_writer(binary=True)))
register_export_format(MeshFormat(".obj", "Wavefront OBJ", _pyvista_writer(binary=False)))


def export_format_names() -> list[str]:
    """The registered formats as the command line names them (``stl``, ``ply``, ...)."""
    return [f.name for f in EXPORT_FORMATS.values()]


#: NRRD ``space`` of a study's world coordinates.
NRRD_SPACE = WORLD_SPACE


def _replace_into(tmp: Path, path: Path) -> Path:
    os.replace(tmp, path)
    return path


def write_vtp(path: str | Path, mesh: pv.PolyData, metadata: dict | None = None) -> Path:
    """Write ``mesh`` as binary ``.vtp`` with ``metadata`` in its field data, atomically.

    Parameters
    ----------
    path : str or Path
        Target file; must end in ``.vtp``.
    mesh : pyvista.PolyData
    metadata : dict, optional
        JSON-serialisable: stored as one string under :data:`METADATA_KEY`.
    """
    path = Path(path)
    if path.suffix.lower() != ".vtp":
        raise MuscleBenchError(f"{path}: a mesh is written as .vtp, got {path.suffix or 'no extension'}")
    out = mesh.copy(deep=False)
    out.field_data.clear()
    if metadata is not None:
        out.field_data[METADATA_KEY] = np.array([json.dumps(metadata, default=_json_default)])
    tmp = temporary_path(path)
    try:
        out.save(tmp, binary=True)
        return _replace_into(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (tuple, set)):
        return list(value)
    raise TypeError(f"cannot store {type(value).__name__} in mesh metadata")


def read_mesh(path: str | Path) -> pv.PolyData:
    """A surface from any mesh file pyvista reads (``.vtp``, ``.stl``, ``.ply``, ``.obj``, ...).

    Raises
    ------
    FormatError
        When the file is missing, not a regular file, over
        :data:`~pipeline.io.validate.MAX_MESH_BYTES`, unreadable, or no surface.
    """
    path = check_file(path, limit=MAX_MESH_BYTES, what="file")
    try:
        mesh = pv.read(path)
    except Exception as exc:  # pyvista/VTK raise many kinds for unreadable files
        raise FormatError(path, None, f"expected a mesh pyvista reads (.vtp, .stl, .ply, .obj), got {exc}") from exc
    if not isinstance(mesh, pv.PolyData):
        try:
            mesh = mesh.extract_surface()
        except Exception as exc:  # noqa: BLE001 - composite or empty datasets have no surface
            raise FormatError(path, None, f"expected a surface mesh, got a {type(mesh).__name__}") from exc
    return mesh


def read_vtp(path: str | Path) -> tuple[pv.PolyData, dict]:
    """Read a ``.vtp`` mesh and its MuscleBench metadata (empty if none).

    Raises
    ------
    FormatError
        When the file is missing, not a mesh, or its metadata is not JSON.
    """
    path = check_file(path, limit=MAX_MESH_BYTES, what=".vtp mesh file")
    try:
        mesh = pv.read(path)
    except Exception as exc:  # VTK raises various errors on broken files
        raise FormatError(path, None, f"expected a VTK XML PolyData mesh, got an unreadable file ({exc})") from exc
    if not isinstance(mesh, pv.PolyData):
        raise FormatError(path, None, f"expected a PolyData mesh, got {type(mesh).__name__}")
    metadata: dict = {}
    if METADATA_KEY in mesh.field_data:
        raw = mesh.field_data[METADATA_KEY]
        try:
            metadata = json.loads(str(raw[0]))
        except (json.JSONDecodeError, IndexError) as exc:
            raise FormatError(
                path, None, f"expected JSON in field data {METADATA_KEY!r}, got {str(raw)[:60]!r}"
            ) from exc
    return mesh, metadata


def export_mesh(mesh: pv.PolyData, path: str | Path) -> Path:
    """Export ``mesh`` in the registered format of the extension of ``path``, atomically."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in EXPORT_FORMATS:
        raise MuscleBenchError(
            f"{path}: export format must be one of {', '.join(EXPORT_FORMATS)}, got {suffix or 'no extension'}"
        )
    tmp = temporary_path(path)
    try:
        EXPORT_FORMATS[suffix].write(mesh, tmp)
        return _replace_into(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _nrrd_geometry(mask: np.ndarray, affine: np.ndarray) -> tuple[np.ndarray, dict]:
    m = np.asarray(mask)
    if m.ndim != 3:
        raise MuscleBenchError(f"label volume must be (slices, rows, cols), got shape {m.shape}")
    a = np.asarray(affine, dtype=float)
    if a.shape != (4, 4) or not np.all(np.isfinite(a)):
        raise MuscleBenchError(f"affine must be a finite 4x4 matrix, got shape {a.shape}")
    header = {
        "type": "unsigned char",
        "dimension": 3,
        "space": NRRD_SPACE,
        # one row per axis of the data as written (col, row, k)
        "space directions": a[:3, :3].T.copy(),
        "space origin": a[:3, 3].copy(),
        "kinds": ["domain", "domain", "domain"],
        "encoding": "gzip",
    }
    return np.ascontiguousarray(m.astype(np.uint8).transpose(2, 1, 0)), header


#: gzip level of label volumes: level 9 costs twenty times level 3's time on
#: a large mask for a file half the size.
NRRD_GZIP_LEVEL = 3


def _write_nrrd(path: Path, data: np.ndarray, header: dict) -> Path:
    import nrrd

    tmp = temporary_path(path)
    try:
        nrrd.write(str(tmp), data, header, index_order="F", compression_level=NRRD_GZIP_LEVEL)
        return _replace_into(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_label_nrrd(path: str | Path, labels: np.ndarray, affine: np.ndarray) -> Path:
    """Write a ``(K, H, W)`` label volume (0 = outside) as NRRD with the study's geometry.

    The first NRRD axis is the column, the second the row, the third the
    slice; ``space directions`` and ``space origin`` are the affine's columns
    and translation, so any NRRD reader places the voxels where the study
    does.
    """
    data, header = _nrrd_geometry(labels, affine)
    return _write_nrrd(Path(path), data, header)


def write_seg_nrrd(
    path: str | Path,
    mask: np.ndarray,
    affine: np.ndarray,
    *,
    name: str,
    color: tuple[float, float, float] = (0.8, 0.05, 0.04),
) -> Path:
    """Write one muscle's mask as a 3D Slicer segmentation (``.seg.nrrd``).

    Parameters
    ----------
    path : str or Path
        Target, ending in ``.seg.nrrd``.
    mask : (K, H, W) array_like of bool
        The muscle's voxels.
    affine : (4, 4) array_like
        ``[col, row, k, 1]`` to world mm.
    name : str
        The segment's name.
    color : tuple of float
        RGB 0 to 1 (default: the thesis' muscle diffuse colour, Table 4.1).
    """
    path = Path(path)
    if not path.name.lower().endswith(".seg.nrrd"):
        raise MuscleBenchError(f"{path}: a segmentation is written as .seg.nrrd")
    if not name or "|" in name:
        raise MuscleBenchError(f"segment name must be non-empty without '|', got {name!r}")
    rgb = [float(c) for c in color]
    if len(rgb) != 3 or not all(0.0 <= c <= 1.0 for c in rgb):
        raise MuscleBenchError(f"segment colour must be three numbers 0 to 1, got {color!r}")
    data, header = _nrrd_geometry(np.asarray(mask, dtype=bool), affine)
    nz = [np.flatnonzero(data.any(axis=axes)) for axes in ((1, 2), (0, 2), (0, 1))]
    extent = [int(v) for idx in nz for v in ((idx[0], idx[-1]) if idx.size else (0, -1))]
    segment = {
        "Segment0_ID": "Segment_1",
        "Segment0_Name": name,
        "Segment0_NameAutoGenerated": "0",
        "Segment0_Color": " ".join(f"{c:.6g}" for c in rgb),
        "Segment0_ColorAutoGenerated": "0",
        "Segment0_LabelValue": "1",
        "Segment0_Layer": "0",
        "Segment0_Extent": " ".join(str(v) for v in extent),
        "Segment0_Tags": "Segmentation.Status:inprogress|Source:MuscleBench|",
        "Segmentation_MasterRepresentation": "Binary labelmap",
        "Segmentation_ContainedRepresentationNames": "Binary labelmap|",
        "Segmentation_ReferenceImageExtentOffset": "0 0 0",
        "Segmentation_ConversionParameters": "",
    }
    header.update(segment)
    return _write_nrrd(path, data, header)


def read_label_nrrd(path: str | Path) -> tuple[np.ndarray, np.ndarray, dict]:
    """Read a label NRRD or ``.seg.nrrd`` written here (or by 3D Slicer).

    Returns
    -------
    labels : (K, H, W) ndarray of uint8
    affine : (4, 4) ndarray
    header : dict
        Every header field, ``SegmentN_*`` keys included.
    """
    import nrrd

    path = Path(path)
    if not path.is_file():
        raise FormatError(path, None, "expected an NRRD file, got no such file")
    try:
        data, header = nrrd.read(str(path), index_order="F")
    except Exception as exc:  # pynrrd raises its own error types
        raise FormatError(path, None, f"expected an NRRD volume, got an unreadable file ({exc})") from exc
    if data.ndim != 3:
        raise FormatError(path, None, f"expected a 3D volume, got {data.ndim} dimensions")
    affine = np.eye(4)
    if "space directions" in header:
        affine[:3, :3] = np.asarray(header["space directions"], dtype=float).T
    if "space origin" in header:
        affine[:3, 3] = np.asarray(header["space origin"], dtype=float)
    return np.ascontiguousarray(data.transpose(2, 1, 0)).astype(np.uint8), affine, header

"""Where the slicer finds a muscle's mesh, and its worker job."""

from __future__ import annotations

from pathlib import Path

import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.slicing.auto import auto_slice

#: Mesh files tried for a muscle, best first (the thesis sliced the low set).
MESH_PREFERENCE = ("low", "high", "smoothed", "raw")


def find_muscle_meshes(study) -> dict[str, Path]:
    """The best mesh file of every muscle in ``study.meshes_dir`` (see :data:`MESH_PREFERENCE`)."""
    found: dict[str, Path] = {}
    folder = study.meshes_dir
    for kind in reversed(MESH_PREFERENCE):
        for path in sorted(folder.glob(f"*_{kind}.vtp")):
            found[path.name[: -len(f"_{kind}.vtp")]] = path
    return dict(sorted(found.items()))


def phantom_truth(study):
    if not study.synthetic:
        return None
    try:
        from pipeline.phantom.truth import load_truth

        return load_truth(study)
    except (ImportError, MuscleBenchError, OSError):
        return None


def auto_slice_task(mesh: pv.PolyData, n_planes: int, axis, *, progress, cancelled):
    """:func:`pipeline.slicing.auto.auto_slice` in the worker's calling convention."""
    progress("auto-slice", 0.0)
    return auto_slice(mesh, n_planes, axis=axis)

"""Closed surfaces to a label map on a study-like grid (square pixels, transverse slices).

Each mesh is voxelised inside its own bounding box (VTK's
``vtkPolyDataToImageStencil`` through pyvista: a voxel is inside when its
centre is), then placed on one grid shared by all: columns along +x, rows
along +y, slices down -z, as a study's. Meshes that overlap go to separate
layers.
"""

from __future__ import annotations

import numpy as np
import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.io.label_map import PALETTE, LabelMap, Segment


def voxelize_meshes(
    meshes: dict[str, pv.PolyData], *, pixel_mm: float, slice_mm: float, margin_voxels: int = 2
) -> LabelMap:
    """Voxelise closed ``meshes`` (name to surface, mm) into one label map.

    Parameters
    ----------
    meshes : dict of str to pyvista.PolyData
        Closed surfaces; each becomes a segment named after its key.
    pixel_mm, slice_mm : float
        In-plane voxel size and slice spacing.
    margin_voxels : int
        Empty voxels kept around the union of the meshes.
    """
    if not meshes:
        raise MuscleBenchError("no meshes to voxelise")
    for label, value in (("pixel size", pixel_mm), ("slice spacing", slice_mm)):
        if not np.isfinite(value) or value <= 0:
            raise MuscleBenchError(f"{label} must be a positive number of mm, got {value}")
    step = np.array([pixel_mm, pixel_mm, slice_mm], float)
    for name, mesh in meshes.items():
        if mesh.n_points == 0 or mesh.n_open_edges:
            raise MuscleBenchError(
                f"{name}: a closed surface is needed to voxelise, got {mesh.n_open_edges} open edges"
            )
    bounds = np.array([m.bounds for m in meshes.values()], float)
    lo = np.floor(bounds[:, ::2].min(axis=0) / step - margin_voxels) * step
    hi = np.ceil(bounds[:, 1::2].max(axis=0) / step + margin_voxels) * step
    n = np.round((hi - lo) / step).astype(int) + 1  # voxels along x, y, z
    shape = (int(n[2]), int(n[1]), int(n[0]))  # (K, H, W); slice 0 is the most superior
    layers: list[np.ndarray] = []
    segments = []
    for i, (name, mesh) in enumerate(meshes.items()):
        b = np.asarray(mesh.bounds, float)
        first = np.maximum(np.floor((b[::2] - lo) / step).astype(int) - 1, 0)
        last = np.minimum(np.ceil((b[1::2] - lo) / step).astype(int) + 1, n - 1)
        ref = pv.ImageData(dimensions=tuple(int(v) for v in last - first + 1), spacing=step, origin=lo + first * step)
        box = np.asarray(mesh.voxelize_binary_mask(reference_volume=ref)["mask"], bool)
        box = box.reshape(ref.dimensions[::-1])[::-1]  # (z, y, x), z descending
        ks = slice(int(n[2] - 1 - last[2]), int(n[2] - first[2]))
        where = (ks, slice(int(first[1]), int(last[1]) + 1), slice(int(first[0]), int(last[0]) + 1))
        layer = next((j for j, data in enumerate(layers) if not data[where][box].any()), len(layers))
        if layer == len(layers):
            layers.append(np.zeros(shape, np.uint8))
        layers[layer][where][box] = i + 1
        segments.append(Segment(name, i + 1, layer, PALETTE[i % len(PALETTE)]))
    affine = np.eye(4)
    affine[:3, :3] = np.diag([pixel_mm, pixel_mm, -slice_mm])
    affine[:3, 3] = [lo[0], lo[1], hi[2]]
    return LabelMap(np.stack(layers), affine, segments, "voxelised meshes")

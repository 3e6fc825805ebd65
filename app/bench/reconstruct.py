"""Benchmark: the default reconstruction chain against 3D Slicer's, and a large volume.

On the same phantom muscle (from its truth labels), in one run: the default
chain (flying edges, patch-fit smoothing on sampled patches, quadric
decimation within 0.25 mm), the thesis chain, and the chain 3D Slicer uses
for a closed surface from a label map (discrete flying edges, windowed sinc
with pass band 0.01 over 20 iterations, decimate-pro to the same triangle
count as the default low mesh). It prints each chain's time, the ratios to
Slicer's, and each final mesh's distances to the true surface. Then the
default chain on a synthetic 800 x 800 x 240 muscle volume: time and peak
memory (tracemalloc for numpy's allocations, getrusage for the process).
"""

from __future__ import annotations

import resource
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np


def _slicer_chain(mask, affine, target_triangles: int):
    from vtkmodules.vtkFiltersCore import vtkDecimatePro

    import pyvista as pv

    from pipeline.smoothing import windowed_sinc_smooth
    from pipeline.surface import SurfaceParams, extract_surface
    from pipeline.volume import crop_mask_stack

    t = time.perf_counter()
    volume = crop_mask_stack(mask, affine)
    raw = extract_surface(volume, params=SurfaceParams(method="discrete-flying-edges")).mesh
    smooth = windowed_sinc_smooth(raw, iterations=20, pass_band=0.01)
    alg = vtkDecimatePro()
    alg.SetInputData(smooth)
    alg.SetTargetReduction(1.0 - target_triangles / max(smooth.GetNumberOfCells(), 1))
    alg.PreserveTopologyOn()
    alg.SplittingOff()
    alg.BoundaryVertexDeletionOff()
    alg.SetFeatureAngle(60.0)
    alg.Update()
    out = pv.wrap(alg.GetOutput())
    return out, time.perf_counter() - t


def _big_volume(shape=(240, 800, 800)):
    """A spindle filling much of an 800 x 800 x 240 grid at 0.33 x 0.33 x 1 mm."""
    k, h, w = shape
    rows, cols = np.ogrid[0:h, 0:w]
    t = (np.arange(k) + 0.5) / k
    radius_px = 5.0 + 330.0 * np.sin(np.pi * t) ** 0.7
    mask = np.zeros(shape, bool)
    for i in range(k):
        mask[i] = ((rows - 400) / 1.0) ** 2 + ((cols - 400) / 0.8) ** 2 < radius_px[i] ** 2
    affine = np.array([[0.33, 0, 0, 0], [0, 0.33, 0, 0], [0, 0, -1.0, 0], [0, 0, 0, 1.0]])
    return mask, affine


def run(quick: bool = False) -> dict:
    """Time the default, thesis and 3D Slicer chains; the large-volume case."""
    from pipeline.phantom import load_truth, make_phantom_study
    from pipeline.reconstruct import ReconstructParams, evaluate_mesh, reconstruct
    from pipeline.surface import mesh_topology

    repeats = 1 if quick else 3
    with tempfile.TemporaryDirectory() as tmp:
        study = make_phantom_study(Path(tmp) / "phantom", seed=0)
        truth = load_truth(study)
    results: dict = {"muscles": {}}
    muscles = truth.muscles[:1] if quick else truth.muscles
    for m in muscles:
        mask = truth.labels == m.label
        true_surface = m.surface(resolution_mm=0.4)
        row = {}
        best = {}
        for name, params in (("default", ReconstructParams()), ("thesis", ReconstructParams.thesis())):
            times = []
            for _ in range(repeats):
                t = time.perf_counter()
                rec = reconstruct(mask, study.affine, params)
                times.append(time.perf_counter() - t)
            best[name] = rec
            ev = evaluate_mesh(rec.meshes["low"], true_surface, true_volume_mm3=m.volume_mm3, samples=20_000)
            topo = mesh_topology(rec.meshes["low"], thorough=True)
            row[name] = {
                "seconds": min(times),
                "stages_s": {s.name: round(s.seconds, 4) for s in rec.stages},
                "low_triangles": rec.meshes["low"].n_cells,
                "low_size_pct": rec.stages[-1].report["size_pct"],
                "closed": topo["closed"],
                "manifold": topo["manifold"],
                **ev,
            }
        target = best["default"].meshes["low"].n_cells
        times = []
        for _ in range(repeats):
            slicer_mesh, seconds = _slicer_chain(mask, study.affine, target)
            times.append(seconds)
        row["slicer"] = {
            "seconds": min(times),
            "low_triangles": slicer_mesh.n_cells,
            **evaluate_mesh(slicer_mesh, true_surface, true_volume_mm3=m.volume_mm3, samples=20_000),
        }
        row["time_ratio_default_to_slicer"] = row["default"]["seconds"] / row["slicer"]["seconds"]
        row["distance_ratio_default_to_slicer"] = (
            row["default"]["mean_distance_mm"] / row["slicer"]["mean_distance_mm"]
        )
        results["muscles"][m.name] = row
    if not quick:
        mask, affine = _big_volume()
        tracemalloc.start()
        t = time.perf_counter()
        rec = reconstruct(mask, affine)
        seconds = time.perf_counter() - t
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        results["large_volume"] = {
            "shape": list(mask.shape),
            "seconds": seconds,
            "stages_s": {s.name: round(s.seconds, 3) for s in rec.stages},
            "raw_vertices": rec.stages[1].vertices,
            "low_triangles": rec.stages[-1].triangles,
            "peak_traced_mb": peak / 2**20,
            "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        }
    return results

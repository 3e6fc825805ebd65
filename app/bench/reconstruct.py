"""Benchmark: the default reconstruction chain against 3D Slicer's, and a large volume.

On the same phantom muscle (from its truth labels), in one run: the default
chain (shape-based surface, windowed sinc, one quadric collapse sequence
replayed to the 0.1 and 0.25 mm sets), the thesis chain, and the chain 3D Slicer uses
for a closed surface from a label map (discrete flying edges, windowed sinc
with pass band 0.01 over 20 iterations, decimate-pro to the same triangle
count as the default low mesh). It prints each chain's time, the ratios to
Slicer's, and each final mesh's distances to the true surface. Then the
default chain on a synthetic 800 x 800 x 240 muscle volume, in a fresh
process: time and peak resident memory (getrusage). Last, an 801-slice muscle
outlined on a 1000-slice 2048 x 1216 study, reconstructed from the muscle's
box of the stack (the CLI's path) and, as the baseline, from the whole mask
stack, each in a fresh process (:func:`large_study_comparison`).
"""

from __future__ import annotations

import contextlib
import io
import resource
import tempfile
import time
from pathlib import Path

import numpy as np


def _slicer_chain(mask, affine, target_triangles: int):
    """3D Slicer's closed surface: discrete flying edges, windowed sinc, decimate-pro.

    Returns the mesh and the seconds of each stage.
    """
    import pyvista as pv
    from vtkmodules.vtkFiltersCore import vtkDecimatePro

    from pipeline.surface.extract import SurfaceParams, extract_surface
    from pipeline.surface.smoothing import windowed_sinc_smooth
    from pipeline.surface.volume import crop_mask_stack

    stages = {}
    t = time.perf_counter()
    volume = crop_mask_stack(mask, affine)
    raw = extract_surface(volume, params=SurfaceParams(method="discrete-flying-edges")).mesh
    stages["surface"] = time.perf_counter() - t
    t = time.perf_counter()
    smooth = windowed_sinc_smooth(raw, iterations=20, pass_band=0.01)
    stages["smoothing"] = time.perf_counter() - t
    t = time.perf_counter()
    alg = vtkDecimatePro()
    alg.SetInputData(smooth)
    alg.SetTargetReduction(1.0 - target_triangles / max(smooth.GetNumberOfCells(), 1))
    alg.PreserveTopologyOn()
    alg.SplittingOff()
    alg.BoundaryVertexDeletionOff()
    alg.SetFeatureAngle(60.0)
    alg.Update()
    out = pv.wrap(alg.GetOutput())
    stages["decimation"] = time.perf_counter() - t
    return out, stages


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


def large_volume_case() -> dict:
    """The default chain on the 800 x 800 x 240 spindle: seconds and peak memory.

    Run in a fresh process (see :func:`run`) so that the peak resident size
    is this case's alone.
    """
    from pipeline.surface.reconstruct import reconstruct

    mask, affine = _big_volume()
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t = time.perf_counter()
    rec = reconstruct(mask, affine)
    seconds = time.perf_counter() - t
    return {
        "shape": list(mask.shape),
        "seconds": seconds,
        "stages_s": {s.name: round(s.seconds, 3) for s in rec.stages},
        "raw_vertices": rec.stages[1].vertices,
        "low_triangles": rec.stages[-1].triangles,
        "low_size_pct": rec.stages[-1].report["size_pct"],
        "rss_before_mb": rss_before,
        "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def _comparison_row(muscle: str, row: dict) -> str:
    """One line of the default-against-Slicer table: time, distance and volume."""
    d, s = row["default"], row["slicer"]
    return (
        f"{muscle:<14} time {d['seconds']:.2f}/{s['seconds']:.2f} s (x{row['time_ratio_default_to_slicer']:.2f})  "
        f"mean distance {d['mean_distance_mm']:.3f}/{s['mean_distance_mm']:.3f} mm "
        f"(x{row['distance_ratio_default_to_slicer']:.2f})  "
        f"volume error {d['volume_error_pct']:+.2f}/{s['volume_error_pct']:+.2f} %"
    )


def run(quick: bool = False) -> dict:
    """The default, 3D Slicer's and (not quick) the thesis chain on each phantom
    muscle from its truth labels (quick: the first two), in one run; then
    (not quick) the large case. ``table`` holds one line per muscle:
    default/Slicer time, mean distance and volume error, and the ratios.

    Per muscle: each chain's best time of the repeats and its stages, the
    ratio of the default's time to Slicer's, the low meshes' mean distance
    to the exact surface and volume error, the low set's size as a
    percentage of the smoothed mesh and its Hausdorff distance to it.
    """
    import json
    import subprocess
    import sys

    from pipeline.phantom.generate import make_phantom_study
    from pipeline.phantom.truth import load_truth
    from pipeline.surface.mesh import mesh_topology
    from pipeline.surface.reconstruct import (
        ReconstructParams,
        evaluate_mesh,
        reconstruct,
    )

    repeats = 1 if quick else 3
    with tempfile.TemporaryDirectory() as tmp:
        study = make_phantom_study(Path(tmp) / "phantom", seed=0)
        truth = load_truth(study)
    results: dict = {"muscles": {}}
    muscles = truth.muscles[:2] if quick else truth.muscles
    chains = [("default", ReconstructParams())] + ([] if quick else [("thesis", ReconstructParams.thesis())])
    for m in muscles:
        mask = truth.labels == m.label
        true_surface = m.surface(resolution_mm=0.8 if quick else 0.4)
        row = {}
        best = {}
        for name, params in chains:
            times = []
            for _ in range(repeats if name == "default" else 1):
                t = time.perf_counter()
                rec = reconstruct(mask, study.affine, params)
                times.append(time.perf_counter() - t)
            best[name] = rec
            ev = evaluate_mesh(rec.meshes["low"], true_surface, true_volume_mm3=m.volume_mm3, samples=20_000)
            topo = mesh_topology(rec.meshes["low"], thorough=True)
            low = rec.stages[-1].report
            row[name] = {
                "seconds": min(times),
                "stages_s": {s.name: round(s.seconds, 4) for s in rec.stages},
                "low_triangles": rec.meshes["low"].n_cells,
                "low_size_pct": low["size_pct"],
                "low_hausdorff_to_smoothed_mm": low["hausdorff_mm"],
                "high_size_pct": rec.stages[-2].report["size_pct"],
                "closed": topo["closed"],
                "manifold": topo["manifold"],
                **ev,
            }
        target = best["default"].meshes["low"].n_cells
        runs = [_slicer_chain(mask, study.affine, target) for _ in range(repeats)]
        stage_best = {k: min(r[1][k] for r in runs) for k in runs[0][1]}
        row["slicer"] = {
            "seconds": min(sum(r[1].values()) for r in runs),
            "stages_s": {k: round(v, 4) for k, v in stage_best.items()},
            "low_triangles": runs[0][0].n_cells,
            **evaluate_mesh(runs[0][0], true_surface, true_volume_mm3=m.volume_mm3, samples=20_000),
        }
        row["time_ratio_default_to_slicer"] = row["default"]["seconds"] / row["slicer"]["seconds"]
        row["distance_ratio_default_to_slicer"] = row["default"]["mean_distance_mm"] / row["slicer"]["mean_distance_mm"]
        results["muscles"][m.name] = row
    results["table"] = [_comparison_row(name, row) for name, row in results["muscles"].items()]
    if not quick:
        code = (
            "import json; from app.bench.reconstruct import large_volume_case; print(json.dumps(large_volume_case()))"
        )
        done = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            check=True,
            cwd=Path(__file__).resolve().parents[2],
        )
        results["large_volume"] = json.loads(done.stdout.strip().splitlines()[-1])
        results["large_study"] = large_study_comparison()
    return results


def _large_study(root: Path, *, slices: int = 1000, shape=(1216, 2048), muscle_slices: int = 801) -> tuple[str, int]:
    """A study.json of ``slices`` 2048 x 1216 slices (no images: reconstruction
    reads only the outlines) and one muscle outlined on ``muscle_slices`` of
    them, a spindle up to 120 px in radius. Returns the muscle and its outlined
    voxel count."""
    from pipeline.io.outlines import MuscleOutlines, Region, SliceOutline, save_outlines
    from pipeline.io.study import Study

    study = Study(
        root=root,
        name="large",
        pixel_mm=0.33,
        slice_spacing_mm=1.0,
        image_files=[f"images/slice_{k:04d}.png" for k in range(slices)],
        shape=shape,
    )
    root.mkdir(parents=True, exist_ok=True)
    study.save()
    first = (slices - muscle_slices) // 2
    angles = np.linspace(0, 2 * np.pi, 180, endpoint=False)
    outlined = {}
    for i in range(muscle_slices):
        t = (i + 0.5) / muscle_slices
        radius = 6.0 + 114.0 * np.sin(np.pi * t) ** 0.7
        cx, cy = 900.0 + 40.0 * t, 600.0 - 30.0 * t
        ring = np.column_stack([cx + radius * np.cos(angles), cy + 0.8 * radius * np.sin(angles)])
        outlined[first + i] = SliceOutline([Region(ring)], status="edited", author="bench", time="")
    save_outlines(study, MuscleOutlines("spindle", outlined))
    return "spindle", muscle_slices


def large_study_case(*, whole_stack: bool = False) -> dict:
    """``reconstruct`` of an 801-slice muscle on a 1000-slice 2048 x 1216 study,
    from its outlines: seconds and peak resident memory (``VmHWM``).

    By default through the CLI's own code path (the muscle's box of the
    stack, :meth:`pipeline.outline.masks.MaskSource.muscle_box`); with
    ``whole_stack`` the baseline, the whole ``(1000, 1216, 2048)`` mask stack.
    Run in a fresh process (see :func:`run`) so the peak is this case's alone.
    """
    from app.cli import main

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "large"
        muscle, n = _large_study(root)
        rss_before = _hwm_mb()
        t = time.perf_counter()
        cpu = _cpu_seconds()
        if whole_stack:
            from pipeline.io.study import Study
            from pipeline.outline.masks import MaskSource
            from pipeline.surface.reconstruct import reconstruct, write_reconstruction

            study = Study.load(root)
            masks = MaskSource.outlines(study, muscle).muscle_masks()
            write_reconstruction(study, muscle, reconstruct(masks, study.affine))
            code = 0
        else:
            with contextlib.redirect_stdout(io.StringIO()):
                code = main(["reconstruct", str(root), muscle, "--json"])
        seconds = time.perf_counter() - t
        cpu = _cpu_seconds() - cpu
        import pyvista as pv

        volume = pv.read(root / "meshes" / f"{muscle}_low.vtp").volume
    return {
        "study": "1000 slices of 2048 x 1216",
        "muscle_slices": n,
        "route": "whole stack" if whole_stack else "muscle box",
        "exit": code,
        "seconds": seconds,
        "cpu_seconds": cpu,
        "low_volume_mm3": volume,
        "rss_before_mb": rss_before,
        "max_rss_mb": _hwm_mb(),
    }


def _cpu_seconds() -> float:
    """User and system CPU seconds of this process so far (all threads): the
    work done, whatever else loads the machine."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _hwm_mb() -> float:
    """Peak resident memory of this process (``VmHWM``, which starts afresh
    at exec, unlike ``ru_maxrss``)."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _fresh(code: str) -> dict:
    """The JSON a fresh Python process prints last for ``code``."""
    import json
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parents[2],
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def large_study_comparison() -> dict:
    """The large study by the muscle's box against the whole stack, each in a
    fresh process of this run: both figures and the ratios."""
    pre = "import json; from app.bench.reconstruct import large_study_case as c; "
    box = _fresh(pre + "print(json.dumps(c()))")
    whole = _fresh(pre + "print(json.dumps(c(whole_stack=True)))")
    return {
        "box": box,
        "whole_stack": whole,
        "time_ratio_box_to_whole": box["seconds"] / whole["seconds"],
        "cpu_ratio_box_to_whole": box["cpu_seconds"] / whole["cpu_seconds"],
        "memory_ratio_box_to_whole": box["max_rss_mb"] / whole["max_rss_mb"],
        "same_volume": abs(box["low_volume_mm3"] - whole["low_volume_mm3"]) <= 1e-6 * whole["low_volume_mm3"],
    }

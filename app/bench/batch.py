"""Benchmark of ``musclebench batch``: the speed-up of a Dask cluster over one process, and the real-mesh check.

Speed: every muscle of a phantom study (outlines from its truth labels)
through the reconstruct and slice steps, once one after another in this
process (:func:`pipeline.batch.run.run_serial`, the baseline) and once on a
local cluster of two worker processes (:func:`pipeline.batch.run.run_batch`,
cluster start-up included), in the same run; the ratio is serial time over
parallel time, with and without the cluster's start-up. The machine's load
average is printed too: the ratio only means something on an idle machine.

Real data: the six Visible Human Female muscle surfaces in
``../shared/data/real-meshes`` voxelised at the Visible Human Male's spacing
(0.33 mm pixels, 1 mm slices) into one ``.seg.nrrd``, a study made from it
(``study from-labels``), every muscle reconstructed by the batch, and each low
mesh measured against its source surface (mean symmetric distance,
Hausdorff distance, volume error). Skipped with a message where the data is
absent.

``python -m app.bench.batch [speed|real|all] [--quick] [--workers N] [--keep DIR] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.batch.run import run_batch, run_serial


def _real_meshes() -> Path:
    """``shared/data/real-meshes`` beside the repository (or beside a worktree's folder of worktrees)."""
    if os.environ.get("MUSCLEBENCH_REAL_MESHES"):
        return Path(os.environ["MUSCLEBENCH_REAL_MESHES"])
    root = Path(__file__).resolve().parents[2]
    candidates = [p / "shared" / "data" / "real-meshes" for p in (root.parent, root.parent.parent)]
    return next((c for c in candidates if c.is_dir()), candidates[0])


#: The six real muscle surfaces (the Visible Human Female's left leg); ``MUSCLEBENCH_REAL_MESHES`` overrides.
REAL_MESHES = _real_meshes()

#: The Visible Human Male's spacing: 0.33 mm pixels, 1 mm slices.
VHM_PIXEL_MM, VHM_SLICE_MM = 0.33, 1.0


def phantom_label_study(root: Path, *, slices: int, size: int):
    """A phantom study whose muscles' outlines are traced from its truth labels."""
    from pipeline.io.label_map import LabelMap, Segment
    from pipeline.outline.labels import plan_label_import, save_label_import
    from pipeline.phantom.generate import make_phantom_study
    from pipeline.phantom.truth import load_truth

    study = make_phantom_study(root, seed=0, slices=slices, size=size)
    truth = load_truth(study)
    segments = [Segment(m.name, int(m.label)) for m in truth.muscles]
    lm = LabelMap(truth.labels.astype(np.uint8), study.affine, segments, "phantom truth")
    save_label_import(study, plan_label_import(study, lm))
    return study


def speed(quick: bool = False, workers: int = 2) -> dict:
    """Serial against a ``workers``-process local cluster on the phantom's muscles."""
    with tempfile.TemporaryDirectory(prefix="musclebench-batch-") as tmp:
        study = phantom_label_study(Path(tmp) / "study", slices=16 if quick else 40, size=200 if quick else 400)
        steps = ("reconstruct", "slice")
        serial = run_serial(study.root, steps=steps)
        parallel = run_batch(study.root, steps=steps, workers=workers)
        failed = [r["muscle"] for r in serial.failed + parallel.failed]
    return {
        "muscles": len(serial.results),
        "steps": list(steps),
        "serial_seconds": serial.seconds,
        "parallel_seconds": parallel.seconds,
        "cluster_start_seconds": parallel.startup_seconds,
        "workers": parallel.workers,
        "speedup": serial.seconds / parallel.seconds,
        "speedup_after_start": serial.seconds / max(parallel.seconds - parallel.startup_seconds, 1e-9),
        "load_average_1min": os.getloadavg()[0],
        "per_muscle_serial_seconds": {r["muscle"]: r["seconds"] for r in serial.results},
        "failed": failed,
    }


def real(quick: bool = False, workers: int = 2, keep: str | Path | None = None) -> dict:
    """The real-mesh check; ``{"skipped": reason}`` without the data. ``quick`` takes the two smallest muscles."""
    import pyvista as pv

    from pipeline.io.label_write import write_labels
    from pipeline.io.labels import read_labels
    from pipeline.io.meshes import read_vtp
    from pipeline.outline.labels import study_from_labels
    from pipeline.surface.reconstruct import evaluate_mesh, mesh_paths
    from pipeline.surface.voxelize import voxelize_meshes

    folder = REAL_MESHES.resolve()
    files = sorted(folder.glob("*.stl")) if folder.is_dir() else []
    if not files:
        return {"skipped": f"no real meshes in {folder} (a user's clone)"}
    sources = {f.stem.replace("VHF_Left_Muscle_", "").replace("_smooth", ""): pv.read(f) for f in files}
    if quick:
        sources = dict(sorted(sources.items(), key=lambda kv: kv[1].volume)[:2])
    with tempfile.TemporaryDirectory(prefix="musclebench-real-") as tmp:
        root = Path(keep) if keep else Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        lm = voxelize_meshes(sources, pixel_mm=VHM_PIXEL_MM, slice_mm=VHM_SLICE_MM)
        seg = root / "real-muscles.seg.nrrd"
        write_labels(seg, lm)
        voxelised = time.perf_counter() - t0
        t0 = time.perf_counter()
        study, _ = study_from_labels(read_labels(seg), root / "study")
        made = time.perf_counter() - t0
        batch = run_batch(study.root, list(sources), steps=("reconstruct", "evaluate"), workers=workers)
        rows = []
        voxel_mm3 = VHM_PIXEL_MM**2 * VHM_SLICE_MM
        counts = {s.name: int(np.count_nonzero(lm.mask(s))) for s in lm.segments}
        for r in batch.results:
            name = r["muscle"]
            row = {"muscle": name, "ok": r["ok"], "seconds": r["seconds"]}
            if r["ok"]:
                low, _ = read_vtp(mesh_paths(study.meshes_dir, name)["low"])
                fit = evaluate_mesh(low, sources[name])
                row.update(
                    {
                        "source_volume_cm3": abs(sources[name].volume) / 1000.0,
                        "voxel_volume_cm3": counts[name] * voxel_mm3 / 1000.0,
                        "low_triangles": int(low.n_cells),
                        **fit,
                    }
                )
            else:
                row["error"] = r["error"]
            rows.append(row)
    ok = [r for r in rows if r["ok"]]
    return {
        "grid": list(lm.shape[::-1]),
        "layers": int(lm.layers.shape[0]),
        "voxelise_seconds": voxelised,
        "study_seconds": made,
        "batch_seconds": batch.seconds,
        "workers": batch.workers,
        "muscles": rows,
        "max_mean_distance_mm": max((r["mean_distance_mm"] for r in ok), default=None),
        "max_abs_volume_error_pct": max((abs(r["volume_error_pct"]) for r in ok), default=None),
        "target_met": bool(ok)
        and len(ok) == len(rows)
        and all(r["mean_distance_mm"] < 0.1 and abs(r["volume_error_pct"]) < 1.0 for r in ok),
    }


def run(quick: bool = False) -> dict:
    return {"speed": speed(quick), "real": real(quick)}


def table(result: dict) -> str:
    """The real-mesh figures as a Markdown table."""
    lines = [
        "| muscle | source cm^3 | voxels cm^3 | low triangles | mean distance mm | Hausdorff mm | volume error % |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in result["muscles"]:
        if not r["ok"]:
            lines.append(f"| {r['muscle']} | failed: {r['error']} ||||||")
            continue
        lines.append(
            f"| {r['muscle']} | {r['source_volume_cm3']:.1f} | {r['voxel_volume_cm3']:.1f} | {r['low_triangles']} "
            f"| {r['mean_distance_mm']:.3f} | {r['hausdorff_mm']:.2f} | {r['volume_error_pct']:+.2f} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.bench.batch", description=__doc__.split("\n")[0])
    parser.add_argument("part", nargs="?", default="all", choices=["speed", "real", "all"])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--keep", metavar="DIR", help="keep the real check's label map and study in DIR")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    out = {}
    if args.part in ("speed", "all"):
        out["speed"] = speed(args.quick, args.workers)
    if args.part in ("real", "all"):
        out["real"] = real(args.quick, args.workers, args.keep)
    if args.json:
        print(json.dumps(out))
        return 0
    if "speed" in out:
        s = out["speed"]
        print(
            f"speed: {s['muscles']} muscles, serial {s['serial_seconds']:.1f} s, {s['workers']} workers "
            f"{s['parallel_seconds']:.1f} s ({s['cluster_start_seconds']:.1f} s of it starting the cluster): "
            f"{s['speedup']:.2f}x, {s['speedup_after_start']:.2f}x once started; "
            f"load average {s['load_average_1min']:.1f}"
        )
    if "real" in out:
        r = out["real"]
        if "skipped" in r:
            print(f"real: skipped: {r['skipped']}")
        else:
            grid = " x ".join(map(str, r["grid"]))
            print(f"real: grid {grid} voxels, {r['layers']} layers; batch {r['batch_seconds']:.0f} s")
            print(table(r))
            print(f"target (mean < 0.1 mm, volume within 1%) met: {r['target_met']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

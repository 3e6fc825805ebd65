"""Benchmark of automatic slicing: 30 planes on a ~20,000-triangle
bent capsule, against pyvista's own ``mesh.slice`` over the same planes, and
its accuracy on the phantom's muscles.

The baseline only cuts (VTK's cutter, one call per plane, no loop ordering,
centroids or refinement), so the ratio says how many of those plain cut
sweeps one complete :func:`pipeline.slicing.auto.auto_slice` costs.

``python -m app.bench.slice phantom [--planes N] [--resolution MM] [--study DIR]
[--principal] [--json]`` prints the accuracy table of :func:`phantom_table`:
per phantom muscle, the slice areas against the true cross-sections, the posed
rest model's volume against the true volume (and against it with the holes
through the slices filled: the phantom's vessels tunnel through some muscles,
and a plane of a ``.points`` file holds one loop), the centroid-to-offset distances
and the refinements. The muscles are sliced with ``axis=(0, 0, 1)`` (they run
along the arm), or from their principal axis with ``--principal``. It takes
about two minutes: the exact surfaces have 90,000 to 410,000 triangles.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyvista as pv
from scipy.interpolate import CubicSpline
from scipy.spatial import ConvexHull

from pipeline.slicing.auto import auto_slice
from pipeline.slicing.planes import plane_frame, slice_mesh
from pipeline.surface.mesh import signed_volume


def bent_capsule(
    *,
    radius: float = 5.0,
    bend_radius: float = 40.0,
    angle_deg: float = 90.0,
    around: int = 100,
    along: int = 76,
    cap_rings: int = 12,
) -> tuple[pv.PolyData, np.ndarray]:
    """A closed tube of ``radius`` around a circular arc, with hemispherical ends.

    The arc lies in the x-z plane, centred on the origin: it starts at
    ``(bend_radius, 0, 0)``, its superior end, and turns by ``angle_deg``
    downwards, ``c(a) = bend_radius * (cos a, 0, -sin a)``. It has
    ``2 * around * (along + 2 * cap_rings - 3) + 2 * around`` triangles
    (19,600 with the defaults). Used by the benchmark and the slicing tests,
    whose analytic centreline it returns.

    Returns
    -------
    mesh : pyvista.PolyData
        The closed surface, outward oriented, in mm.
    centreline : (M, 3) ndarray
        The arc densely sampled, superior end first.
    """
    angle = np.radians(angle_deg)
    a = np.linspace(0.0, angle, along)
    centre = bend_radius * np.column_stack([np.cos(a), np.zeros_like(a), -np.sin(a)])
    tangent = np.column_stack([-np.sin(a), np.zeros_like(a), -np.cos(a)])
    radial = np.column_stack([np.cos(a), np.zeros_like(a), -np.sin(a)])
    binormal = np.cross(tangent, radial)
    phi = np.linspace(0.0, 2 * np.pi, around, endpoint=False)
    ring = np.cos(phi)[None, :, None] * radial[:, None, :] + np.sin(phi)[None, :, None] * binormal[:, None, :]

    polar = np.linspace(0.0, np.pi / 2, cap_rings + 1)[1:-1]  # angle from the pole: near the pole to near the equator
    start_rings = centre[0] + radius * (
        np.sin(polar)[:, None, None] * ring[0][None] - np.cos(polar)[:, None, None] * tangent[0]
    )
    end_rings = centre[-1] + radius * (
        np.sin(polar[::-1])[:, None, None] * ring[-1][None] + np.cos(polar[::-1])[:, None, None] * tangent[-1]
    )
    body = centre[:, None, :] + radius * ring
    rings = np.concatenate([start_rings, body, end_rings])  # (R, around, 3), first tip to last tip
    poles = np.stack([centre[0] - radius * tangent[0], centre[-1] + radius * tangent[-1]])
    n_rings = len(rings)
    points = np.vstack([rings.reshape(-1, 3), poles])
    idx = np.arange(n_rings * around).reshape(n_rings, around)
    nxt = np.roll(idx, -1, axis=1)
    q0, q1, q2, q3 = idx[:-1], nxt[:-1], nxt[1:], idx[1:]
    quads = np.concatenate([np.stack([q0, q1, q2], -1).reshape(-1, 3), np.stack([q0, q2, q3], -1).reshape(-1, 3)])
    pole0, pole1 = len(points) - 2, len(points) - 1
    cap0 = np.column_stack([np.full(around, pole0), nxt[0], idx[0]])
    cap1 = np.column_stack([np.full(around, pole1), idx[-1], nxt[-1]])
    faces = np.concatenate([quads, cap0, cap1])
    mesh = pv.PolyData.from_regular_faces(points, faces)
    if mesh.volume < 0 or signed_volume(points, faces) < 0:
        mesh = pv.PolyData.from_regular_faces(points, faces[:, ::-1])
    dense = np.linspace(0.0, angle, 2001)
    return mesh, bend_radius * np.column_stack([np.cos(dense), np.zeros_like(dense), -np.sin(dense)])


def run(quick: bool = False) -> dict:
    """Time ``auto_slice`` (30 planes) and the pyvista baseline; return the
    figures (milliseconds, best of several runs) and their ratio."""
    mesh, _ = bent_capsule()
    repeats = 2 if quick else 5
    best = float("inf")
    result = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = auto_slice(mesh, 30)
        best = min(best, time.perf_counter() - t0)
    planes = [(s.origin, s.normal) for s in result.slices]
    base = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for o, n in planes:
            mesh.slice(normal=n, origin=o)
        base = min(base, time.perf_counter() - t0)
    return {
        "triangles": int(mesh.n_cells),
        "auto_slice_30_ms": round(best * 1e3, 2),
        "iterations": result.iterations,
        "per_iteration_ms": round(best * 1e3 / result.iterations, 2),
        "baseline_pyvista_slice_30_ms": round(base * 1e3, 2),
        "ratio_auto_slice_to_one_pyvista_sweep": round(best / base, 2),
        "ratio_per_iteration_to_one_pyvista_sweep": round(best / result.iterations / base, 2),
        "target_ms": 1000,
    }


def true_cross_sections(surface: pv.PolyData, centreline: np.ndarray, centroids: np.ndarray) -> np.ndarray:
    """Areas (mm^2) of the true cross-sections at the given centroids.

    Each is the cut of the true ``surface`` by the plane through the centroid
    perpendicular to the true ``centreline``'s tangent at its point closest
    to the centroid (the centreline is interpolated by a cubic spline in arc
    length), keeping the loop around the centroid.
    """
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(centreline, axis=0), axis=1))]
    spline = CubicSpline(arc, centreline)
    dense = np.linspace(0.0, arc[-1], 4000)
    points, tangents = spline(dense), spline(dense, 1)
    nearest = np.argmin(np.linalg.norm(points[None, :, :] - centroids[:, None, :], axis=2), axis=1)
    return np.array([slice_mesh(surface, c, tangents[i], line_point=c).area_mm2 for c, i in zip(centroids, nearest)])


def is_convex(points: np.ndarray, normal: np.ndarray, area_mm2: float, *, tol: float = 0.01) -> bool:
    """Whether a slice's polygon equals its convex hull: the hull's area is
    within ``tol`` (relative) of the polygon's."""
    frame = plane_frame(normal)[:2, :3]
    flat = (points - points.mean(axis=0)) @ frame.T
    return bool(ConvexHull(flat).volume <= (1.0 + tol) * area_mm2)


def boundary_mean(points: np.ndarray) -> np.ndarray:
    """The mean of a closed polygon's boundary weighted by length (the mean of
    its edges' midpoints weighted by their lengths): unlike the plain mean of
    the points, it does not depend on how unevenly the points are spaced."""
    nxt = np.roll(points, -1, axis=0)
    length = np.linalg.norm(nxt - points, axis=1)
    return (0.5 * (points + nxt) * length[:, None]).sum(axis=0) / length.sum()


def hole_area_mm2(loop_areas_mm2) -> float:
    """Area of the loops a plane cuts that run against its largest loop:
    holes through the section (a vessel's tunnel through a muscle), which a
    slice of one loop (what a ``.points`` plane holds) fills."""
    areas = np.asarray(loop_areas_mm2, float)
    if len(areas) < 2:
        return 0.0
    outer = np.sign(areas[np.argmax(np.abs(areas))])
    return float(np.abs(areas[np.sign(areas) == -outer]).sum())


def slicing_accuracy(
    surface: pv.PolyData,
    centreline: np.ndarray,
    volume_mm3: float,
    *,
    name: str = "muscle",
    n_planes: int = 12,
    lat: int = 40,
    long: int = 40,
    convex_tol: float = 0.01,
    axis=(0.0, 0.0, 1.0),
) -> dict:
    """Auto-slice one true muscle surface and measure the result against its truth.

    ``axis`` is passed to :func:`pipeline.slicing.auto.auto_slice` (default z: the
    phantom's muscles run along the arm; ``None``: the principal axis).

    Returns
    -------
    dict
        ``area_errors_pct`` (each slice against :func:`true_cross_sections`),
        ``max_area_error_pct`` (largest magnitude), ``volume_error_pct`` (the
        closed surface of the rest pose of the wireframe built from the
        slices, ``lat`` x ``long``, against ``volume_mm3``),
        ``mesh_volume_error_pct`` (the surface itself against it),
        ``hole_volume_mm3`` (the holes through the slices,
        :func:`hole_area_mm2`, by trapezoids between the slice centroids:
        what the filled slices add) and ``filled_volume_error_pct`` (the rest
        model against ``volume_mm3`` plus it), the centroid-to-offset distances (mm) of the convex slices and of all,
        ``iterations``, ``converged``, ``seconds`` (auto-slicing only).
    """
    from pipeline.model.measures import measure
    from pipeline.model.pose import pose
    from pipeline.model.wireframe import build_wireframe

    t0 = time.perf_counter()
    result = auto_slice(surface, n_planes, axis=axis)
    seconds = time.perf_counter() - t0
    centroids = np.array([s.centroid for s in result.slices])
    truth = true_cross_sections(surface, centreline, centroids)
    areas = np.array([s.area_mm2 for s in result.slices])
    errors = 100.0 * (areas / truth - 1.0)
    offsets = np.array([np.linalg.norm(s.centroid - s.offset) for s in result.slices])
    boundary = np.array([np.linalg.norm(s.centroid - boundary_mean(s.points)) for s in result.slices])
    convex = np.array([is_convex(s.points, s.normal, s.area_mm2, tol=convex_tol) for s in result.slices])
    wireframe = build_wireframe(result.to_muscle(name), lat=lat, long=long)
    model_volume = measure(pose(wireframe, wireframe.origin, wireframe.insertion)).volume_mm3
    holes = np.array([hole_area_mm2(s.loop_areas_mm2) for s in result.slices])
    gaps = np.linalg.norm(np.diff(centroids, axis=0), axis=1)
    hole_mm3 = float(np.sum(0.5 * (holes[1:] + holes[:-1]) * gaps))
    return {
        "muscle": name,
        "triangles": int(surface.n_cells),
        "planes": len(result.slices),
        "area_errors_pct": [round(float(e), 2) for e in errors],
        "max_area_error_pct": round(float(np.abs(errors).max()), 2),
        "volume_error_pct": round(100.0 * (model_volume / volume_mm3 - 1.0), 2),
        "hole_volume_mm3": round(hole_mm3, 1),
        "filled_volume_error_pct": round(100.0 * (model_volume / (volume_mm3 + hole_mm3) - 1.0), 2),
        "mesh_volume_error_pct": round(
            100.0 * (float(pv.PolyData(surface.points, faces=surface.faces).volume) / volume_mm3 - 1.0), 2
        ),
        "convex_slices": int(convex.sum()),
        "max_offset_convex_mm": round(float(offsets[convex].max()), 3) if convex.any() else None,
        "max_offset_mm": round(float(offsets.max()), 3),
        "max_boundary_offset_convex_mm": round(float(boundary[convex].max()), 3) if convex.any() else None,
        "iterations": result.iterations,
        "converged": result.converged,
        "seconds": round(seconds, 2),
    }


def phantom_table(
    *, seed: int = 0, n_planes: int = 12, resolution_mm: float = 0.4, study_root=None, axis=(0.0, 0.0, 1.0)
) -> list[dict]:
    """:func:`slicing_accuracy` for every muscle of the phantom (generated in
    a temporary folder unless ``study_root`` holds one), on its exact surface
    sampled at ``resolution_mm``."""
    from pipeline.io.study import Study
    from pipeline.phantom.generate import make_phantom_study
    from pipeline.phantom.truth import load_truth

    with tempfile.TemporaryDirectory() as tmp:
        study = Study.load(study_root) if study_root else make_phantom_study(Path(tmp) / "phantom", seed=seed)
        truth = load_truth(study)
        return [
            slicing_accuracy(
                m.surface(resolution_mm=resolution_mm),
                m.centreline,
                m.volume_mm3,
                name=m.name,
                n_planes=n_planes,
                axis=axis,
            )
            for m in truth.muscles
        ]


def _print_table(rows: list[dict]) -> None:
    print(
        f"{'muscle':18s} {'tris':>7s} {'area err max %':>14s} {'volume err %':>12s} {'filled err %':>12s} "
        f"{'convex':>6s} {'offset convex mm':>16s} {'boundary convex mm':>18s} {'offset all mm':>13s} "
        f"{'iter':>4s} {'conv':>5s} {'s':>6s}"
    )
    for r in rows:
        convex = "-" if r["max_offset_convex_mm"] is None else f"{r['max_offset_convex_mm']:.3f}"
        boundary = "-" if r["max_boundary_offset_convex_mm"] is None else f"{r['max_boundary_offset_convex_mm']:.3f}"
        print(
            f"{r['muscle']:18s} {r['triangles']:7d} {r['max_area_error_pct']:14.2f} {r['volume_error_pct']:12.2f} "
            f"{r['filled_volume_error_pct']:12.2f} "
            f"{r['convex_slices']:6d} {convex:>16s} {boundary:>18s} {r['max_offset_mm']:13.3f} {r['iterations']:4d} "
            f"{str(r['converged']):>5s} {r['seconds']:6.2f}"
        )
        print(f"{'':18s} area errors %: {' '.join(f'{e:+.1f}' for e in r['area_errors_pct'])}")


def main(argv=None) -> int:
    """``python -m app.bench.slice [phantom] [--json] ...``: the speed figures,
    or the phantom accuracy table."""
    parser = argparse.ArgumentParser(prog="python -m app.bench.slice")
    parser.add_argument("what", nargs="?", choices=["speed", "phantom"], default="speed")
    parser.add_argument("--planes", type=int, default=12)
    parser.add_argument("--resolution", type=float, default=0.4, metavar="MM")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--study", default=None, help="an existing phantom study (else one is generated)")
    parser.add_argument("--principal", action="store_true", help="start from the principal axis, not z")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.what == "speed":
        print(json.dumps(run(), indent=2))
        return 0
    rows = phantom_table(
        seed=args.seed,
        n_planes=args.planes,
        resolution_mm=args.resolution,
        study_root=args.study,
        axis=None if args.principal else (0.0, 0.0, 1.0),
    )
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        _print_table(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())

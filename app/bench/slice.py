"""Benchmark of automatic slicing (issue 6): 30 planes on a ~20,000-triangle
bent capsule, against pyvista's own ``mesh.slice`` over the same planes.

The baseline only cuts (VTK's cutter, one call per plane, no loop ordering,
centroids or refinement), so the ratio says how many of those plain cut
sweeps one complete :func:`pipeline.slicing.auto_slice` costs.
"""

from __future__ import annotations

import time

import numpy as np
import pyvista as pv

from pipeline.slicing import auto_slice


def bent_capsule(
    *, radius: float = 5.0, bend_radius: float = 40.0, angle_deg: float = 90.0, around: int = 100, along: int = 76, cap_rings: int = 12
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
    start_rings = centre[0] + radius * (np.sin(polar)[:, None, None] * ring[0][None] - np.cos(polar)[:, None, None] * tangent[0])
    end_rings = centre[-1] + radius * (np.sin(polar[::-1])[:, None, None] * ring[-1][None] + np.cos(polar[::-1])[:, None, None] * tangent[-1])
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
    if mesh.volume < 0 or _signed_volume(points, faces) < 0:
        mesh = pv.PolyData.from_regular_faces(points, faces[:, ::-1])
    dense = np.linspace(0.0, angle, 2001)
    return mesh, bend_radius * np.column_stack([np.cos(dense), np.zeros_like(dense), -np.sin(dense)])


def _signed_volume(points: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = (points[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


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

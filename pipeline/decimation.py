"""Reducing a smoothed muscle surface to few triangles (thesis section 3.2).

The thesis used Schroeder's vertex decimation (Schroeder, Zarge and Lorensen
1992): a vertex is removed when its distance to the area-weighted average
plane of its triangles is below a tolerance, and the hole is re-triangulated;
three passes; a high-resolution set at 0.1 mm and a low-resolution set at
0.25 mm. VTK's decimate-pro with an absolute error, no splitting and
topology preserved is that algorithm (:func:`decimate_schroeder`).

Quadric edge collapse (Garland and Heckbert 1997, by fast-simplification) is
the alternative (:func:`decimate_quadric`). It has no distance tolerance of
its own, so the tolerance is made one: the fewest triangles for which no
vertex of the smoothed mesh lies farther than the tolerance from the reduced
surface, and no vertex of the reduced mesh farther from the smoothed one,
found by a bracketing search on the triangle count.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pyvista as pv

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.surface import SurfaceDistance, mesh_topology, mesh_volume, polydata, triangles_of

#: The decimation methods, by their CLI names.
DECIMATION_METHODS = ("schroeder", "quadric")


@dataclass(frozen=True)
class DecimationParams:
    """Options of :func:`decimate_mesh`.

    Attributes
    ----------
    method : str
        ``"schroeder"`` (thesis, VTK decimate-pro) or ``"quadric"``.
    tolerance_mm : float
        Schroeder: the largest distance of a removed vertex to its average
        plane, per pass. Quadric: the largest vertex distance between the
        reduced and the input surfaces.
    passes : int
        Schroeder passes (the thesis: 3).
    feature_angle : float
        Schroeder: dihedral angle in degrees above which an edge is a feature
        (vertices on features are measured against the feature line).
    search_steps : int
        Quadric: most trials of the search on the triangle count.
    """

    method: str = "schroeder"
    tolerance_mm: float = 0.25
    passes: int = 3
    feature_angle: float = 45.0
    search_steps: int = 5

    def __post_init__(self) -> None:
        if self.method not in DECIMATION_METHODS:
            raise MuscleBenchError(
                f"decimation method must be one of {', '.join(DECIMATION_METHODS)}, got {self.method!r}"
            )
        if not np.isfinite(self.tolerance_mm) or self.tolerance_mm <= 0:
            raise MuscleBenchError(f"decimation tolerance must be a positive number of mm, got {self.tolerance_mm}")
        if self.passes < 1:
            raise MuscleBenchError(f"decimation passes must be >= 1, got {self.passes}")
        if not 0 < self.feature_angle <= 180:
            raise MuscleBenchError(f"feature angle must lie in (0, 180] degrees, got {self.feature_angle}")
        if self.search_steps < 1:
            raise MuscleBenchError(f"quadric search steps must be >= 1, got {self.search_steps}")


@dataclass(frozen=True)
class DecimationResult:
    """A reduced mesh and how far it is from its input.

    Attributes
    ----------
    mesh : pyvista.PolyData
    report : dict
        ``size_pct`` (triangles as a percentage of the input's),
        ``hausdorff_mm`` (largest vertex distance, both ways, between the
        input and the reduced surfaces), ``volume_change_pct``, and
        ``passes`` (Schroeder) or ``search`` (quadric: count tried and its
        distance).
    """

    mesh: pv.PolyData
    report: dict


def decimate_schroeder(
    mesh: pv.PolyData,
    *,
    tolerance_mm: float,
    passes: int = 3,
    feature_angle: float = 45.0,
    cancelled: Callable[[], bool] | None = None,
) -> tuple[pv.PolyData, list[int]]:
    """Schroeder vertex decimation with an absolute tolerance.

    Parameters
    ----------
    mesh : pyvista.PolyData
        Closed triangle mesh in mm.
    tolerance_mm : float
        A vertex is removed when it is closer than this to the average plane
        of its triangles (decimate-pro's absolute error, not accumulated).
    passes : int
        Times the decimation runs over the result of the previous pass.
    feature_angle : float
        Feature-edge angle in degrees.
    cancelled : callable, optional
        Checked between passes.

    Returns
    -------
    mesh : pyvista.PolyData
    triangles_per_pass : list of int
    """
    from vtkmodules.vtkFiltersCore import vtkDecimatePro

    current = mesh
    counts = []
    for _ in range(passes):
        if cancelled is not None and cancelled():
            raise CancelledError("decimation cancelled")
        alg = vtkDecimatePro()
        alg.SetInputData(current)
        alg.SetTargetReduction(0.999)
        alg.PreserveTopologyOn()
        alg.SplittingOff()
        alg.BoundaryVertexDeletionOff()
        alg.AccumulateErrorOff()
        alg.SetErrorIsAbsolute(1)
        alg.SetAbsoluteError(tolerance_mm)
        alg.SetFeatureAngle(feature_angle)
        alg.Update()
        out = pv.wrap(alg.GetOutput())
        current = polydata(out.points, triangles_of(out)).clean(tolerance=0.0)
        counts.append(int(current.n_cells))
    return current, counts


def _quadric(points: np.ndarray, faces: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    import fast_simplification

    p, f = fast_simplification.simplify(points, faces.astype(np.int32), target_count=int(count))
    return np.asarray(p, dtype=float), np.asarray(f, dtype=np.int64)


def vertex_hausdorff(a: pv.PolyData, b: pv.PolyData, *, distance_to_a: SurfaceDistance | None = None) -> float:
    """Largest distance from a vertex of either mesh to the other surface."""
    to_a = distance_to_a if distance_to_a is not None else SurfaceDistance(a)
    return float(max(np.max(to_a(b.points)), np.max(SurfaceDistance(b)(a.points))))


def decimate_quadric(
    mesh: pv.PolyData,
    *,
    tolerance_mm: float,
    search_steps: int = 5,
    cancelled: Callable[[], bool] | None = None,
) -> tuple[pv.PolyData, list[dict]]:
    """Quadric edge collapse to about the fewest triangles within a tolerance.

    A count is accepted when :func:`vertex_hausdorff` between the reduced and
    the input meshes is at most ``tolerance_mm`` and the reduction keeps the
    input's topology (closed, manifold, same Euler characteristic: quadric
    collapse does not guarantee it). The search starts at 10% of
    the input and steps in log-count space along the line through the
    last two trials (the distance falls about as the inverse of the count),
    bracketing the tolerance; it stops after ``search_steps`` trials or when
    the bracket is within 15%.

    Returns
    -------
    mesh : pyvista.PolyData
        The smallest accepted reduction (the input itself if none is).
    search : list of dict
        Every count tried, with its distance and whether it was accepted.
    """
    points = np.asarray(mesh.points, dtype=float)
    faces = triangles_of(mesh)
    n = faces.shape[0]
    to_input = SurfaceDistance(mesh)
    topo_in = mesh_topology(mesh)
    floor = max(8, int(0.002 * n))
    best = (points, faces, n)
    rejected = floor
    search: list[dict] = []
    count = max(floor, int(0.1 * n))
    for _ in range(search_steps):
        if cancelled is not None and cancelled():
            raise CancelledError("decimation cancelled")
        p, f = _quadric(points, faces, count)
        candidate = polydata(p, f)
        topo = mesh_topology(candidate)
        same_topology = topo["closed"] == topo_in["closed"] and topo["manifold"] and topo["euler"] == topo_in["euler"]
        distance = vertex_hausdorff(mesh, candidate, distance_to_a=to_input)
        ok = distance <= tolerance_mm and same_topology
        search.append(
            {"triangles": int(f.shape[0]), "hausdorff_mm": distance, "topology_kept": bool(same_topology), "accepted": bool(ok)}
        )
        if ok and count < best[2]:
            best = (p, f, count)
        elif not ok:
            rejected = max(rejected, count)
        if best[2] <= 1.15 * rejected:
            break
        # distance ~ 1 / count: aim a little inside the tolerance, within the bracket
        guess = count * (distance / (0.9 * tolerance_mm)) if distance > 0 else rejected
        count = int(np.clip(guess, rejected * 1.05, best[2] / 1.05))
        if count >= best[2] or count <= rejected:
            count = int(np.sqrt(rejected * best[2]))
    return polydata(best[0], best[1]), search


def decimate_mesh(
    mesh: pv.PolyData,
    *,
    params: DecimationParams = DecimationParams(),
    cancelled: Callable[[], bool] | None = None,
) -> DecimationResult:
    """Reduce a closed triangle mesh by the chosen method and measure the loss.

    Parameters
    ----------
    mesh : pyvista.PolyData
        The smoothed mesh, in mm.
    params : DecimationParams
        Method, tolerance and passes.
    cancelled : callable, optional
        Checked between passes and bisection steps.

    Returns
    -------
    DecimationResult
        The reduced mesh; its size as a percentage of the input's triangles,
        its vertex Hausdorff distance to the input, and its volume change.
    """
    n_in = triangles_of(mesh).shape[0]
    if n_in == 0:
        raise MuscleBenchError("cannot decimate a mesh with no triangles")
    if params.method == "schroeder":
        out, counts = decimate_schroeder(
            mesh,
            tolerance_mm=params.tolerance_mm,
            passes=params.passes,
            feature_angle=params.feature_angle,
            cancelled=cancelled,
        )
        extra = {"triangles_per_pass": counts}
    else:
        out, search = decimate_quadric(
            mesh, tolerance_mm=params.tolerance_mm, search_steps=params.search_steps, cancelled=cancelled
        )
        extra = {"search": search}
    accepted = [t["hausdorff_mm"] for t in extra.get("search", []) if t["accepted"] and t["triangles"] == out.n_cells]
    v_in, v_out = mesh_volume(mesh), mesh_volume(out)
    report = {
        "size_pct": 100.0 * out.n_cells / n_in,
        "hausdorff_mm": accepted[0] if accepted else vertex_hausdorff(mesh, out),
        "volume_change_pct": 100.0 * (v_out - v_in) / v_in if v_in else 0.0,
        **extra,
    }
    return DecimationResult(mesh=out, report=report)

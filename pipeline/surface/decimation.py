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
vertex of the reduced mesh lies farther than the tolerance from the smoothed
surface, and no vertex of the smoothed mesh (or all but a chosen fraction)
farther from the reduced one, found by a bracketing search on the triangle
count. The collapses are computed once
(:class:`~pipeline.surface.quadric.QuadricSequence`) and each
trial replays a prefix of them, so a search costs about one decimation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pyvista as pv

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.surface.mesh import (
    SurfaceDistance,
    mesh_volume,
    polydata,
    triangles_of,
)
from pipeline.surface.quadric import (
    QuadricSequence,
    next_count,
    same_topology,
    vertex_hausdorff,
)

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
    coverage : float
        Quadric: fraction of the input's vertices that must lie within the
        tolerance of the reduced surface (1.0: all of them, the Hausdorff
        distance; below 1 a few outlying vertices, at folds and tunnels, no
        longer force the whole mesh to stay fine).
    settle : float
        Quadric: an accepted trial whose distance is at least this fraction
        of the tolerance ends the search (the distance is a step function of
        the count, so closing the bracket further mostly buys trials, each a
        replay and two measures, for few fewer triangles); 1.0:
        only the bracket or ``search_steps`` end it.
    """

    method: str = "schroeder"
    tolerance_mm: float = 0.25
    passes: int = 3
    feature_angle: float = 45.0
    search_steps: int = 5
    coverage: float = 1.0
    settle: float = 1.0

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
        if not 0.5 <= self.coverage <= 1.0:
            raise MuscleBenchError(f"quadric coverage must lie in [0.5, 1], got {self.coverage}")
        if not 0.5 <= self.settle <= 1.0:
            raise MuscleBenchError(f"quadric settle fraction must lie in [0.5, 1], got {self.settle}")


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


def decimate_quadric(
    mesh: pv.PolyData,
    *,
    tolerance_mm: float,
    coverage: float = 1.0,
    search_steps: int = 5,
    settle: float = 1.0,
    sequence: QuadricSequence | None = None,
    start_triangles: int | None = None,
    prior: list[dict] | None = None,
    cancelled: Callable[[], bool] | None = None,
) -> tuple[pv.PolyData, list[dict]]:
    """Quadric edge collapse to about the fewest triangles within a tolerance.

    A count is accepted when the reduction keeps the input's topology
    (closed, manifold, same Euler characteristic) and its distance is at most
    ``tolerance_mm``: the distance is the ``coverage`` quantile of the
    distances from the input's vertices to the reduced surface (1.0: the
    largest), or the largest from the reduced vertices to the input, which
    ever is larger. The input's vertices are measured on a fixed subsample
    of at most :data:`MEASURED_VERTICES`. The distance falls about as a power
    of the count, so each trial aims at the tolerance along the line through
    the last two trials in log-log space, within the bracket found so far;
    the search stops after ``search_steps`` trials, when the bracket is
    within 15%, or when an accepted trial's distance is at least ``settle``
    times the tolerance. Trials of another search on the same mesh
    (``prior``: the low set's, for the high set) are points of the same
    curve: the second trial's line runs through the nearest of them, so a
    rejected first trial is followed by one aimed on the measured slope
    instead of an assumed one, and those farther than the tolerance bound
    the bracket from below.

    Parameters
    ----------
    mesh : pyvista.PolyData
        Closed triangle mesh in mm.
    tolerance_mm : float
    coverage : float
        Fraction of the input's vertices that must lie within the tolerance.
    search_steps : int
        Most trials.
    settle : float
        Fraction of the tolerance at which an accepted trial ends the search.
    sequence : QuadricSequence, optional
        The mesh's collapse sequence, when already computed (shared by the
        high and low sets).
    start_triangles : int, optional
        First count tried (default: 5% of the input).
    prior : list of dict, optional
        The ``search`` of another tolerance's search on the same mesh and
        sequence (its ``triangles`` and ``distance_mm`` are used).
    cancelled : callable, optional
        Checked between trials.

    Returns
    -------
    mesh : pyvista.PolyData
        The smallest accepted reduction (the input itself if none is).
    search : list of dict
        Every count tried: ``triangles``, ``distance_mm``, ``hausdorff_mm``,
        ``topology_kept``, ``accepted``.
    """
    n = triangles_of(mesh).shape[0]
    floor = max(8, int(0.002 * n))
    seq = sequence if sequence is not None else QuadricSequence(mesh, floor=floor)
    topo_in, measured, to_input = seq.input_measures()  # one locator serves every trial
    best: tuple[pv.PolyData, int] = (mesh, n)
    known = [t for t in (prior or ()) if t["triangles"] > 0 and t["distance_mm"] > 0]
    rejected = max([floor] + [t["triangles"] for t in known if t["distance_mm"] > tolerance_mm])
    search: list[dict] = []
    count = int(np.clip(start_triangles if start_triangles else 0.05 * n, floor, seq.faces.shape[0]))
    for _ in range(search_steps):
        if cancelled is not None and cancelled():
            raise CancelledError("decimation cancelled")
        candidate = polydata(*seq.reduce(count))
        kept = same_topology(candidate, topo_in)
        to_reduced = SurfaceDistance(candidate)(measured)
        back = float(np.max(to_input(candidate.points)))
        distance = max(float(np.quantile(to_reduced, coverage)), back)
        ok = kept and distance <= tolerance_mm
        search.append(
            {
                "triangles": int(candidate.n_cells),
                "distance_mm": distance,
                "hausdorff_mm": max(float(to_reduced.max()), back),
                "topology_kept": bool(kept),
                "accepted": bool(ok),
            }
        )
        if ok and count < best[1]:
            best = (candidate, count)
        elif not ok:
            rejected = max(rejected, count)
        if best[1] <= 1.15 * rejected or (ok and distance >= settle * tolerance_mm):
            break
        count = next_count(search, tolerance_mm, rejected, best[1], prior=known)
    return best[0], search


def decimate_mesh(
    mesh: pv.PolyData,
    *,
    params: DecimationParams = DecimationParams(),
    sequence: QuadricSequence | None = None,
    start_triangles: int | None = None,
    prior: list[dict] | None = None,
    cancelled: Callable[[], bool] | None = None,
    input_volume_mm3: float | None = None,
) -> DecimationResult:
    """Reduce a closed triangle mesh by the chosen method and measure the loss.

    Parameters
    ----------
    mesh : pyvista.PolyData
        The smoothed mesh, in mm.
    params : DecimationParams
        Method, tolerance and passes.
    sequence : QuadricSequence, optional
        Quadric: the mesh's collapse sequence, when already computed.
    start_triangles : int, optional
        Quadric: the first count tried (e.g. predicted from another set).
    prior : list of dict, optional
        Quadric: another set's ``search`` on the same mesh (see
        :func:`decimate_quadric`).
    cancelled : callable, optional
        Checked between passes and search steps.
    input_volume_mm3 : float, optional
        The volume ``mesh`` encloses, when already known (not summed again).

    Returns
    -------
    DecimationResult
        The reduced mesh; its size as a percentage of the input's triangles,
        its vertex Hausdorff distance to the input, and its volume change.
        Schroeder measures every vertex of both meshes; quadric every vertex
        of the reduced mesh and :data:`MEASURED_VERTICES` of the input, and
        also reports ``distance_mm``, the ``coverage`` quantile it accepted.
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
        extra = {"hausdorff_mm": vertex_hausdorff(mesh, out), "triangles_per_pass": counts}
    else:
        out, search = decimate_quadric(
            mesh,
            tolerance_mm=params.tolerance_mm,
            coverage=params.coverage,
            search_steps=params.search_steps,
            settle=params.settle,
            sequence=sequence,
            start_triangles=start_triangles,
            prior=prior,
            cancelled=cancelled,
        )
        chosen = [t for t in search if t["accepted"] and t["triangles"] == out.n_cells]
        if chosen:
            extra = {"hausdorff_mm": chosen[0]["hausdorff_mm"], "distance_mm": chosen[0]["distance_mm"]}
        else:
            extra = {"hausdorff_mm": 0.0, "distance_mm": 0.0}
        extra["search"] = search
    v_in = mesh_volume(mesh) if input_volume_mm3 is None else float(input_volume_mm3)
    v_out = mesh_volume(out)
    report = {
        "size_pct": 100.0 * out.n_cells / n_in,
        "volume_change_pct": 100.0 * (v_out - v_in) / v_in if v_in else 0.0,
        **extra,
    }
    return DecimationResult(mesh=out, report=report)

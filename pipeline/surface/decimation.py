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
count. The collapses are computed once (:class:`QuadricSequence`) and each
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
    mesh_topology,
    mesh_volume,
    polydata,
    triangles_of,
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
        replay and two measures, for a few percent fewer triangles); 1.0:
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


class QuadricSequence:
    """The whole quadric edge-collapse sequence of a mesh, replayed to any size.

    fast-simplification (Garland and Heckbert's quadrics) is run once down to
    ``floor`` triangles and records its collapses; the reduction to any
    larger count is the replay of a prefix of them, the same mesh a direct
    run to that count gives, at a third of the cost. The high- and the
    low-resolution sets are then two prefixes of one sequence.

    Parameters
    ----------
    mesh : pyvista.PolyData
        Closed triangle mesh in mm.
    floor : int
        Fewest triangles the sequence reaches.
    replay : bool
        Record and replay the sequence; when False every :meth:`reduce` runs
        the collapses afresh. Replays of a pre-reduced mesh
        (:func:`prereduce`) put vertices at meaningless places (hundreds of
        mm outside the input), so those meshes are reduced afresh.
    """

    def __init__(self, mesh: pv.PolyData, *, floor: int, replay: bool = True):
        import fast_simplification

        self.mesh = mesh
        self.points = np.asarray(mesh.points, dtype=float)
        self.faces = triangles_of(mesh).astype(np.int32)
        self.collapses = None
        self._measures: tuple[dict, np.ndarray, SurfaceDistance] | None = None
        if replay:
            _, _, self.collapses = fast_simplification.simplify(
                self.points, self.faces, target_count=int(min(floor, self.faces.shape[0])), return_collapses=True
            )

    def input_measures(self) -> tuple[dict, np.ndarray, SurfaceDistance]:
        """The input's topology, its measured vertices and its distance function.

        Computed on first use and kept, so that the high- and low-resolution
        searches on one sequence build the input's cell locator once.
        """
        if self._measures is None:
            self._measures = (mesh_topology(self.mesh), _measured_vertices(self.mesh), SurfaceDistance(self.mesh))
        return self._measures

    def reduce(self, triangles: int) -> tuple[np.ndarray, np.ndarray]:
        """About ``triangles`` triangles (each collapse removes two), flaps removed.

        Returns
        -------
        points : (N, 3) ndarray
        faces : (M, 3) ndarray
        """
        import fast_simplification

        if self.collapses is None:
            if triangles >= self.faces.shape[0]:
                return self.points.copy(), self.faces.astype(np.int64)
            p, f = fast_simplification.simplify(self.points, self.faces, target_count=int(max(triangles, 4)))
            return remove_flaps(np.asarray(p, dtype=float), np.asarray(f, dtype=np.int64))
        steps = int(np.clip((self.faces.shape[0] - triangles) // 2, 0, self.collapses.shape[0]))
        if steps == 0:
            return self.points.copy(), self.faces.astype(np.int64)
        p, f, _ = fast_simplification.replay_simplification(self.points, self.faces, self.collapses[:steps])
        p = np.asarray(p, dtype=float)
        lo, hi = self.points.min(axis=0) - 1.0, self.points.max(axis=0) + 1.0
        if not np.all((p >= lo) & (p <= hi)):
            # A replay that strays outside the input (seen on pre-reduced meshes): collapse afresh.
            p, f = fast_simplification.simplify(self.points, self.faces, target_count=int(max(triangles, 4)))
            p = np.asarray(p, dtype=float)
        return remove_flaps(p, np.asarray(f, dtype=np.int64))


#: The size of the one-run reduction of a large mesh.
PREREDUCED_TRIANGLES = 150_000

#: Most trials of each set's search on a pre-reduced mesh: every trial there
#: is a fresh collapse run (no replay), and after three the counts differ by
#: a few percent.
PREREDUCED_SEARCH_STEPS = 3


def prereduce(mesh: pv.PolyData, *, triangles: int = PREREDUCED_TRIANGLES) -> tuple[pv.PolyData, float]:
    """One quadric run of a large mesh down to ``triangles``, and its distance.

    On a million-vertex surface (a 0.33 mm grid over a whole muscle) the
    recorded collapse sequence, its replays and every trial's measures cost
    minutes; one plain run to a few hundred thousand triangles costs a few
    seconds and moves the surface by a few hundredths of a millimetre. The
    high and low sets are then searched on the reduced mesh, within their
    tolerances less this distance, so that by the triangle inequality they
    stay within their tolerances of the input.

    Parameters
    ----------
    mesh : pyvista.PolyData
        Closed triangle mesh in mm.
    triangles : int
        Triangles of the reduction.

    Returns
    -------
    mesh : pyvista.PolyData
        The reduction, flaps removed (the input itself when it is no larger).
    distance_mm : float
        Largest distance, both ways, between :data:`MEASURED_VERTICES`
        vertices of each mesh and the other surface (from the reduced
        vertices to the input an upper bound, :func:`local_distance_bound`).
    """
    import fast_simplification

    faces = triangles_of(mesh)
    if faces.shape[0] <= triangles:
        return mesh, 0.0
    points = np.asarray(mesh.points, dtype=float)
    p, f = fast_simplification.simplify(points, faces.astype(np.int32), target_count=int(triangles))
    reduced = polydata(*remove_flaps(np.asarray(p, dtype=float), np.asarray(f, dtype=np.int64)))
    to_reduced = float(SurfaceDistance(reduced)(_measured_vertices(mesh)).max())
    back = local_distance_bound(mesh, _measured_vertices(reduced), reach_mm=max(1.0, 4.0 * to_reduced))
    return reduced, float(max(to_reduced, back.max()))


def local_distance_bound(mesh: pv.PolyData, points: np.ndarray, *, reach_mm: float) -> np.ndarray:
    """Distances from ``points`` to the triangles of ``mesh`` near them: upper bounds.

    Only the triangles with a vertex in a cell of ``reach_mm`` next to (or
    holding) one of the points are measured, so the cell locator is built on
    a few per cent of a large mesh instead of all of it (on a two-million
    triangle surface that is most of the pre-reduction's measuring time). A
    distance to a subset of the triangles is never smaller than the distance
    to all of them, and it is the same whenever the nearest triangle has a
    vertex within ``reach_mm`` of the point, which holds whenever the point
    is closer to the surface than ``reach_mm`` minus the mesh's longest edge.

    Parameters
    ----------
    mesh : pyvista.PolyData
        Triangle mesh in mm.
    points : (N, 3) array_like
    reach_mm : float
        Cell size of the neighbourhood, mm.

    Returns
    -------
    (N,) ndarray
        At least the exact distance of each point to ``mesh``.
    """
    if not np.isfinite(reach_mm) or reach_mm <= 0:
        raise MuscleBenchError(f"reach must be a positive number of mm, got {reach_mm}")
    q = np.asarray(points, dtype=float).reshape(-1, 3)
    vertices = np.asarray(mesh.points, dtype=float)
    origin = vertices.min(axis=0)
    size = np.floor((vertices.max(axis=0) - origin) / reach_mm).astype(np.int64) + 3

    def cell_keys(cells: np.ndarray) -> np.ndarray:
        return (cells[:, 0] * size[1] + cells[:, 1]) * size[2] + cells[:, 2]

    near = np.floor((q - origin) / reach_mm).astype(np.int64) + 1
    steps = np.stack(np.meshgrid(*([np.arange(-1, 2)] * 3), indexing="ij"), axis=-1).reshape(-1, 3)
    wanted = np.unique(cell_keys((near[:, None, :] + steps[None]).reshape(-1, 3)))
    vertex_cells = cell_keys(np.floor((vertices - origin) / reach_mm).astype(np.int64) + 1)
    faces = triangles_of(mesh)
    selected = np.isin(vertex_cells, wanted)[faces].any(axis=1)
    if not selected.any():
        return SurfaceDistance(mesh)(q)
    return SurfaceDistance(polydata(vertices, faces[selected]))(q)


def remove_flaps(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop the triangles that occur twice, and the vertices left unused.

    Quadric collapse does not check the link condition: now and then it folds
    a triangle onto a neighbour, leaving a two-sided flap hanging from one
    edge (that edge then has four triangles). Removing both copies restores
    the closed, manifold surface, and moves no vertex.
    """
    key = np.sort(faces, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    keep = counts[inverse.ravel()] == 1
    if keep.all():
        return points, faces
    faces = faces[keep]
    used = np.unique(faces)
    remap = np.full(points.shape[0], -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    return points[used], remap[faces]


def vertex_hausdorff(a: pv.PolyData, b: pv.PolyData, *, distance_to_a: SurfaceDistance | None = None) -> float:
    """Largest distance from a vertex of either mesh to the other surface."""
    to_a = distance_to_a if distance_to_a is not None else SurfaceDistance(a)
    return float(max(np.max(to_a(b.points)), np.max(SurfaceDistance(b)(a.points))))


def _same_topology(candidate: pv.PolyData, reference: dict) -> bool:
    topo = mesh_topology(candidate)
    return topo["closed"] == reference["closed"] and topo["manifold"] and topo["euler"] == reference["euler"]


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
        kept = _same_topology(candidate, topo_in)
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
        count = _next_count(search, tolerance_mm, rejected, best[1], prior=known)
    return best[0], search


def _next_count(
    search: list[dict], tolerance_mm: float, rejected: int, accepted: int, *, prior: list[dict] = ()
) -> int:
    """The count whose distance the last two trials predict is 0.9 of the tolerance.

    After the first trial, the other point is the ``prior`` trial nearest to
    it in count, when there is one.
    """
    last = search[-1]
    slope = 1.0
    others = [t for t in prior if t["triangles"] != last["triangles"]]
    prev = None
    if len(search) >= 2:
        prev = search[-2]
    elif others:
        prev = min(others, key=lambda t: abs(np.log(t["triangles"] / last["triangles"])))
    if prev is not None:
        dn = np.log(last["triangles"] / prev["triangles"])
        dd = np.log(max(last["distance_mm"], 1e-12) / max(prev["distance_mm"], 1e-12))
        if dn != 0 and dd < 0:
            slope = float(np.clip(-dd / dn, 0.5, 2.0))
    ratio = max(last["distance_mm"], 1e-12) / (0.9 * tolerance_mm)
    guess = last["triangles"] * ratio ** (1.0 / slope)
    lo, hi = rejected * 1.05, accepted / 1.05
    if not lo < hi:
        return int(np.sqrt(rejected * accepted))
    return int(np.clip(guess, lo, hi))


#: Most input vertices whose distance to a trial reduction is measured.
MEASURED_VERTICES = 2000


def _measured_vertices(mesh: pv.PolyData) -> np.ndarray:
    """A fixed, evenly spread subsample of the mesh's vertices."""
    points = np.asarray(mesh.points, dtype=float)
    if points.shape[0] <= MEASURED_VERTICES:
        return points
    pick = np.random.default_rng(0).choice(points.shape[0], size=MEASURED_VERTICES, replace=False)
    return points[np.sort(pick)]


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

"""Schroeder and quadric decimation: tolerances, topology, size."""

import numpy as np
import pytest
import pyvista as pv

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.surface.decimation import DecimationParams, decimate_mesh, decimate_quadric
from pipeline.surface.mesh import (
    SurfaceDistance,
    mesh_topology,
    mesh_volume,
)
from pipeline.surface.quadric import QuadricSequence, prereduce


@pytest.fixture(scope="module")
def torus():
    return (
        pv.ParametricTorus(ringradius=20.0, crosssectionradius=6.0, u_res=120, v_res=60, w_res=1).triangulate().clean()
    )


@pytest.mark.parametrize("tolerance", [0.1, 0.25])
def test_schroeder_keeps_vertices_and_stays_near_the_input(ellipsoid, tolerance):
    result = decimate_mesh(ellipsoid, params=DecimationParams(method="schroeder", tolerance_mm=tolerance))
    low = result.mesh
    # vertex decimation removes vertices, never moves them
    assert SurfaceDistance(ellipsoid)(low.points).max() < 1e-9
    # the tolerance is per removal, against the current mesh, so it does not
    # bound the distance to the input: the report measures that distance
    back = SurfaceDistance(low)(ellipsoid.points).max()
    assert result.report["hausdorff_mm"] == pytest.approx(back, rel=1e-9)
    assert back > tolerance
    assert result.report["size_pct"] < 40
    topo = mesh_topology(low, thorough=True)
    assert topo["closed"] and topo["manifold"] and topo["genus"] == 0
    assert len(result.report["triangles_per_pass"]) == 3


@pytest.mark.parametrize("tolerance", [0.1, 0.25])
def test_quadric_meets_its_tolerance(ellipsoid, tolerance):
    result = decimate_mesh(ellipsoid, params=DecimationParams(method="quadric", tolerance_mm=tolerance))
    low = result.mesh
    # measured on every reduced vertex and a subsample of the input's
    assert result.report["hausdorff_mm"] <= tolerance
    assert SurfaceDistance(ellipsoid)(low.points).max() <= tolerance + 1e-9
    assert SurfaceDistance(low)(ellipsoid.points).max() <= 1.1 * tolerance
    assert result.report["size_pct"] < 30
    assert abs(result.report["volume_change_pct"]) < 1.0
    assert mesh_topology(low, thorough=True)["closed"]


@pytest.mark.slow
def test_looser_tolerance_gives_fewer_triangles(ellipsoid):
    sizes = [
        decimate_mesh(ellipsoid, params=DecimationParams(method=m, tolerance_mm=t)).report["size_pct"]
        for m in ("schroeder", "quadric")
        for t in (0.1, 0.25)
    ]
    assert sizes[1] < sizes[0] and sizes[3] < sizes[2]


@pytest.mark.parametrize("method", ["schroeder", "quadric"])
def test_topology_of_a_torus_is_preserved(torus, method):
    low = decimate_mesh(torus, params=DecimationParams(method=method, tolerance_mm=0.25)).mesh
    topo = mesh_topology(low, thorough=True)
    assert topo["closed"] and topo["manifold"] and topo["genus"] == 1
    if method == "quadric":
        assert mesh_volume(low) == pytest.approx(mesh_volume(torus), rel=0.02)


def test_coverage_lets_a_few_vertices_exceed_the_tolerance(ellipsoid):
    full = decimate_mesh(ellipsoid, params=DecimationParams(method="quadric", tolerance_mm=0.1))
    most = decimate_mesh(ellipsoid, params=DecimationParams(method="quadric", tolerance_mm=0.1, coverage=0.9))
    assert most.mesh.n_cells < full.mesh.n_cells
    d = SurfaceDistance(most.mesh)(ellipsoid.points)
    assert np.mean(d <= 0.1) >= 0.88
    assert most.report["distance_mm"] <= 0.1 < most.report["hausdorff_mm"] + 0.05


def test_cancel_and_bad_params(ellipsoid):
    with pytest.raises(CancelledError):
        decimate_mesh(ellipsoid, params=DecimationParams(method="quadric"), cancelled=lambda: True)
    with pytest.raises(MuscleBenchError, match="tolerance"):
        DecimationParams(tolerance_mm=0)
    with pytest.raises(MuscleBenchError, match="decimation method"):
        DecimationParams(method="clustering")
    with pytest.raises(MuscleBenchError, match="coverage"):
        DecimationParams(coverage=0.2)


def test_prereduce_reports_a_distance_that_bounds_every_vertex_and_keeps_the_surface_closed(ellipsoid):
    reduced, distance = prereduce(ellipsoid, triangles=5000)
    assert abs(reduced.n_cells - 5000) <= 10
    # the report measures subsamples of both meshes' vertices: at most the
    # distance over all of them, and close to it
    measured = max(SurfaceDistance(ellipsoid)(reduced.points).max(), SurfaceDistance(reduced)(ellipsoid.points).max())
    assert 0.0 < distance <= measured + 1e-9
    assert measured < 2.0 * distance
    topo = mesh_topology(reduced)
    assert topo["closed"] and topo["manifold"] and topo["euler"] == 2
    assert prereduce(ellipsoid, triangles=ellipsoid.n_cells)[1] == 0.0


def test_fresh_runs_without_replay_stay_on_the_surface(ellipsoid):
    sequence = QuadricSequence(ellipsoid, floor=100, replay=False)
    assert sequence.collapses is None
    points, faces = sequence.reduce(2000)
    assert abs(faces.shape[0] - 2000) <= 10
    lo, hi = ellipsoid.points.min(axis=0), ellipsoid.points.max(axis=0)
    assert np.all(points >= lo - 0.5) and np.all(points <= hi + 0.5)
    assert SurfaceDistance(ellipsoid)(points).max() < 0.5


def test_settle_ends_the_search_at_a_close_accepted_count_and_keeps_the_tolerance(ellipsoid):
    exact = decimate_mesh(ellipsoid, params=DecimationParams(method="quadric", tolerance_mm=0.25))
    settled = decimate_mesh(ellipsoid, params=DecimationParams(method="quadric", tolerance_mm=0.25, settle=0.6))
    trials_exact, trials_settled = exact.report["search"], settled.report["search"]
    assert len(trials_settled) <= len(trials_exact)
    last = trials_settled[-1]
    # either the bracket closed, or the last trial was accepted within [0.6, 1] of the tolerance
    accepted = [t["triangles"] for t in trials_settled if t["accepted"]]
    rejected = [t["triangles"] for t in trials_settled if not t["accepted"]]
    closed = bool(rejected) and min(accepted) <= 1.15 * max(rejected)
    assert closed or (last["accepted"] and 0.6 * 0.25 <= last["distance_mm"] <= 0.25)
    assert settled.report["distance_mm"] <= 0.25
    assert SurfaceDistance(ellipsoid)(settled.mesh.points).max() <= 0.25 + 1e-9
    with pytest.raises(MuscleBenchError, match="settle"):
        DecimationParams(settle=0.3)


def test_a_sequence_measures_its_input_once_for_both_sets(ellipsoid):
    seq = QuadricSequence(ellipsoid, floor=100)
    topology, measured, distance = seq.input_measures()
    assert seq.input_measures()[2] is distance
    assert topology["closed"] and topology["euler"] == 2
    assert measured.shape[1] == 3 and measured.shape[0] <= ellipsoid.n_points
    assert distance(measured).max() < 1e-9
    low = decimate_mesh(ellipsoid, params=DecimationParams(method="quadric", tolerance_mm=0.25), sequence=seq)
    high = decimate_mesh(ellipsoid, params=DecimationParams(method="quadric", tolerance_mm=0.1), sequence=seq)
    assert seq.input_measures()[2] is distance
    assert high.mesh.n_cells > low.mesh.n_cells


def test_prior_trials_farther_than_the_tolerance_bound_the_search_from_below():
    mesh = pv.Sphere(radius=10.0, theta_resolution=90, phi_resolution=90).triangulate().clean()
    seq = QuadricSequence(mesh, floor=40)
    n = mesh.n_cells
    # a prior trial at a third of the mesh, too far for this tolerance: no count below it is tried
    prior = [{"triangles": n // 3, "distance_mm": 1.0}]
    _, search = decimate_quadric(mesh, tolerance_mm=0.01, sequence=seq, start_triangles=n // 10, prior=prior)
    assert all(t["triangles"] > n // 3 for t in search[1:])
    _, alone = decimate_quadric(mesh, tolerance_mm=0.01, sequence=seq, start_triangles=n // 10)
    assert any(t["triangles"] < n // 3 for t in alone[1:])

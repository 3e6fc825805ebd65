"""Default mode bends instead of folding: oblique planes, curved lines of
action, given centrelines, crossing slices, the rest surface through the input."""

import json

import numpy as np
import pytest
import pyvista as pv
from scipy.spatial.transform import Rotation

from app.cli import main
from pipeline.errors import MuscleBenchError
from pipeline.io.points import Plane, PointsMuscle, crossing_planes, write_points
from pipeline.model.measures import measure, pose_mesh, self_intersecting_faces
from pipeline.model.pose import pose, pose_stack, stack_wireframes
from pipeline.model.synthetic_library import make_oblique_muscle, make_synthetic_library
from pipeline.model.wireframe import TIP_FRACTION, TIP_SHAPE, build_wireframe


def _tilted_cylinder(tilts_deg, *, radius=6.0, length=60.0, points=90):
    """A cylinder along -z cut by planes through its axis, tilted about x."""
    planes = []
    theta = 2 * np.pi * np.arange(points) / points
    for k, tilt in enumerate(np.radians(tilts_deg)):
        centre = np.array([0.0, 0.0, -k * length / (len(tilts_deg) - 1)])
        normal = np.array([0.0, np.sin(tilt), -np.cos(tilt)])
        e1 = np.array([1.0, 0.0, 0.0])
        e2 = np.cross(normal, e1)
        # the plane meets the cylinder x^2 + y^2 = r^2 on an ellipse
        ring = centre + radius * np.cos(theta)[:, None] * e1 + (radius / np.cos(tilt)) * np.sin(theta)[:, None] * e2
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = e1, e2, normal
        planes.append(Plane(points=ring, offset=ring.mean(0), matrix=m, centroid=centre, tendon=0.0))
    return PointsMuscle("tilted cylinder", planes)


def _flex(wf, degrees, *, near="insertion"):
    line = wf.insertion - wf.origin
    axis = np.cross(line, np.eye(3)[np.argmin(np.abs(line))])
    axis /= np.linalg.norm(axis)
    pivot = wf.insertion - 0.1 * line if near == "insertion" else wf.origin + 0.1 * line
    r = Rotation.from_rotvec(np.radians(degrees) * axis).as_matrix()
    return wf.origin, pivot + r @ (wf.insertion - pivot), r


def test_rest_surface_passes_through_the_input_loops():
    muscle = make_oblique_muscle()
    tilts = [np.degrees(np.arccos(abs(p.normal[2]))) for p in muscle.planes]
    assert min(tilts) == pytest.approx(5.0) and max(tilts) == pytest.approx(60.0)
    wf = build_wireframe(muscle, lat=40, long=40)
    mesh = pose_mesh(pose(wf, wf.origin, wf.insertion))
    points = pv.PolyData(np.vstack([p.points for p in muscle.planes]))
    distance = np.abs(points.compute_implicit_distance(mesh)["implicit_distance"])
    assert distance.mean() < 0.05 and distance.max() < 0.3


@pytest.mark.parametrize("tilts", [(0.0,) * 7, (30.0,) * 7, (0, 10, 20, 30, 40, 50, 60)])
def test_volume_is_the_solid_for_oblique_and_non_parallel_planes(tilts):
    muscle = _tilted_cylinder(tilts)
    wf = build_wireframe(muscle, lat=48, long=31)
    m = measure(pose(wf, wf.origin, wf.insertion))
    end_areas = [np.pi * 36 / np.cos(np.radians(t)) for t in (tilts[0], tilts[-1])]
    caps = sum(TIP_SHAPE * a * TIP_FRACTION * 60.0 for a in end_areas)
    # a cylinder between two cuts through its axis holds pi r^2 times their distance
    assert m.volume_mm3 - caps == pytest.approx(np.pi * 36 * 60, rel=0.005)


def test_muscle_along_a_quarter_circle_keeps_volume_and_perpendicular_slices():
    muscle = _tilted_cylinder((0.0,) * 9, length=80.0)
    wf = build_wireframe(muscle, lat=32, long=33)
    rest = measure(pose(wf, wf.origin, wf.insertion)).volume_mm3
    radius = 1.1 * 80.0 * 2 / np.pi  # an arc 10% longer than the muscle
    angles = np.linspace(0.0, np.pi / 2, 50)
    centre = wf.origin + np.array([radius, 0.0, 0.0])
    path = centre + radius * np.stack([-np.cos(angles), np.zeros_like(angles), -np.sin(angles)], axis=1)
    p = pose(wf, path[0], path[-1], path=path)
    assert abs(pose_mesh(p).volume) == pytest.approx(rest, rel=1e-6)
    assert measure(p).volume_mm3 == pytest.approx(rest, rel=1e-6)
    assert p.length_mm == pytest.approx(radius * np.pi / 2, rel=1e-3)
    # centres on the arc, slice normals along its tangent
    assert np.abs(np.linalg.norm(p.centres - centre, axis=1) - radius).max() < 0.01
    phi = np.arctan2(-(p.centres - centre)[:, 2], -(p.centres - centre)[:, 0])
    tangent = np.stack([np.sin(phi), np.zeros_like(phi), -np.cos(phi)], axis=1)
    cosines = np.sum(p.slice_normals * tangent, axis=1)
    assert np.degrees(np.arccos(np.clip(cosines, -1, 1))).max() < 1.0
    assert not p.warnings and self_intersecting_faces(pose_mesh(p)) == 0


def test_paths_are_checked():
    wf = build_wireframe(make_synthetic_library(1)[0], lat=12, long=12)
    stack = stack_wireframes([wf])
    with pytest.raises(MuscleBenchError, match="1 paths"):
        pose_stack(stack, wf.origin[None], wf.insertion[None], paths=[None, None])
    with pytest.raises(MuscleBenchError, match="origin to the insertion"):
        pose_stack(stack, wf.origin[None], wf.insertion[None], paths=[np.stack([wf.origin, wf.origin + 1.0])])
    with pytest.raises(MuscleBenchError, match="thesis"):
        pose_stack(
            stack, wf.origin[None], wf.insertion[None], paths=[np.stack([wf.origin, wf.insertion])], mode="thesis"
        )


@pytest.mark.parametrize("near", ["origin", "insertion"])
def test_flexion_bends_without_folding(near):
    for muscle in [*make_synthetic_library(4, seed=3), make_oblique_muscle()]:
        wf = build_wireframe(muscle, lat=24, long=24)
        rest = abs(pose_mesh(pose(wf, wf.origin, wf.insertion)).volume)
        for degrees in (60, 120):
            o, i, r = _flex(wf, degrees, near=near)
            p = pose(wf, o, i, insertion_rotation=r)
            mesh = pose_mesh(p)
            assert abs(mesh.volume) == pytest.approx(rest, rel=1e-6), muscle.name
            assert self_intersecting_faces(mesh) == 0 and not p.warnings, (muscle.name, degrees, p.warnings)
            # the end planes are held as the bones hold them; the line bends between
            np.testing.assert_allclose(p.slice_normals[0], wf.frames[0, 2], atol=1e-9)
            np.testing.assert_allclose(p.slice_normals[-1], r @ wf.frames[-1, 2], atol=1e-9)
            assert p.length_mm > p.chord_mm


def test_a_bend_too_tight_for_the_width_warns():
    muscle = _tilted_cylinder((0.0,) * 5, radius=20.0, length=30.0)
    wf = build_wireframe(muscle, lat=24, long=20)
    o, i, r = _flex(wf, 170, near="origin")
    p = pose(wf, o, i, insertion_rotation=r)
    assert any("cross inside the muscle" in w and "tilted cylinder" in w for w in p.warnings)


def test_crossing_input_planes_are_reported():
    muscle = make_oblique_muscle(tilts_deg=(5.0, 80.0))
    pairs = crossing_planes(muscle)
    assert pairs and all(j == i + 1 for i, j in pairs)
    assert crossing_planes(make_oblique_muscle()) == []


def test_points_info_reports_crossing_planes(tmp_path, capsys):
    path = write_points(tmp_path / "steep.points", make_oblique_muscle("steep", tilts_deg=(5.0, 80.0)))
    assert main(["points", "info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "cross inside the muscle" in out
    assert main(["points", "info", str(path), "--json"]) == 0
    pairs = json.loads(capsys.readouterr().out)["files"][0]["crossing_planes"]
    assert pairs == [list(p) for p in crossing_planes(make_oblique_muscle("steep", tilts_deg=(5.0, 80.0)))]


def _wandering_muscle(*, half_width=45.0, half_depth=12.0, length=200.0, planes=20, shift=8.0, points=60):
    """A wide flat muscle cut by parallel planes whose centres zigzag sideways,
    as a wide real muscle's centroids do from slice to slice."""
    out = []
    theta = 2 * np.pi * np.arange(points) / points
    for k in range(planes):
        u = k / (planes - 1)
        size = 0.3 + 0.7 * np.sin(np.pi * u) ** 0.5
        centre = np.array([shift * (-1) ** k * np.sin(np.pi * u), 0.0, -length * u])
        ring = centre + np.c_[half_width * size * np.cos(theta), half_depth * size * np.sin(theta), np.zeros(points)]
        m = np.eye(4)
        m[1, :3], m[2, :3] = (0.0, -1.0, 0.0), (0.0, 0.0, -1.0)
        out.append(Plane(points=ring, offset=ring.mean(0), matrix=m, centroid=centre, tendon=0.0))
    return PointsMuscle("wandering", out)


@pytest.mark.parametrize("near", ["origin", "insertion"])
def test_slices_whose_centres_wander_sideways_bend_without_folding(near):
    wf = build_wireframe(_wandering_muscle(), lat=24, long=24)
    rest = abs(pose_mesh(pose(wf, wf.origin, wf.insertion)).volume)
    line = wf.insertion - wf.origin
    pivot = wf.insertion - 0.1 * line if near == "insertion" else wf.origin + 0.1 * line
    for degrees in (90, 120):
        # bent across its width, the way its slices wander
        r = Rotation.from_rotvec(np.radians(degrees) * np.array([0.0, 1.0, 0.0])).as_matrix()
        p = pose(wf, wf.origin, pivot + r @ (wf.insertion - pivot), insertion_rotation=r)
        mesh = pose_mesh(p)
        assert abs(mesh.volume) == pytest.approx(rest, rel=1e-6)
        assert self_intersecting_faces(mesh) == 0 and not p.warnings, (degrees, p.warnings)


@pytest.mark.slow
def test_a_wide_real_muscle_bends_120_degrees_without_folding():
    from app.bench.model import find_real_meshes
    from pipeline.slicing.auto import auto_slice

    name = "VHF_Left_Muscle_GluteusMaximus_smooth.stl"
    folder = find_real_meshes()
    if folder is None or not (folder / name).is_file():
        pytest.skip(f"no {name} in shared/data/real-meshes beside or above the checkout")
    source = pv.read(folder / name).triangulate().clean()
    wf = build_wireframe(auto_slice(source, 20, axis=(0.0, 0.0, 1.0)).to_muscle("gluteus maximus"), lat=40, long=40)
    rest = abs(pose_mesh(pose(wf, wf.origin, wf.insertion)).volume)
    for near in ("origin", "insertion"):
        for degrees in (110, 120):
            o, i, r = _flex(wf, degrees, near=near)
            p = pose(wf, o, i, insertion_rotation=r)
            mesh = pose_mesh(p)
            assert abs(mesh.volume) == pytest.approx(rest, rel=1e-6)
            assert self_intersecting_faces(mesh) == 0 and not p.warnings, (near, degrees, p.warnings)

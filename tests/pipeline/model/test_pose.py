"""Posing: rest pose, volume, tendon, rotations, normals, materials, errors, .points round trip."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.errors import MuscleBenchError
from pipeline.io.points import read_points, write_points
from pipeline.model.materials import mix_materials
from pipeline.model.measures import measure, measure_stack, pose_mesh
from pipeline.model.pose import (
    pose,
    pose_stack,
    pose_to_points,
    stack_wireframes,
)
from pipeline.model.synthetic_library import (
    make_synthetic_library,
    write_synthetic_library,
)
from pipeline.model.wireframe import build_wireframe


@pytest.fixture(scope="module")
def wireframes():
    return [build_wireframe(m, lat=40, long=40) for m in make_synthetic_library(8, seed=5)]


def rz(deg):
    """The rotation by ``deg`` degrees about z."""
    return Rotation.from_euler("z", deg, degrees=True).as_matrix()


def _stretched(wf, f):
    return wf.origin, wf.origin + f * (wf.insertion - wf.origin)


@pytest.mark.parametrize("mode", ["default", "thesis"])
def test_rest_pose_reproduces_rest_wireframe(wireframes, mode):
    for wf in wireframes:
        p = pose(wf, wf.origin, wf.insertion, origin_rotation=np.eye(3), insertion_rotation=np.eye(3), mode=mode)
        assert np.abs(p.vertices - wf.vertices).max() < 1e-9
        q = pose(wf, wf.origin, wf.insertion, mode=mode)
        assert np.abs(q.vertices - wf.vertices).max() < 1e-9


def test_thesis_mode_keeps_its_discrete_volume_over_stretches(wireframes):
    """Thesis 4.5: sum(area * depth) is what the thesis' bulge keeps."""
    stack = stack_wireframes(wireframes)

    def discrete(insertions):
        poses = pose_stack(stack, stack.origin, insertions, mode="thesis")
        return np.array([np.sum(m.areas * m.depths) for m in measure_stack(poses)])

    rest = discrete([w.insertion for w in wireframes])
    for f in (0.5, 0.8, 1.2, 1.5):
        vols = discrete(np.array([_stretched(w, f)[1] for w in wireframes]))
        assert np.abs(vols / rest - 1).max() < 1e-9


def _flexed(wf, degrees, *, near="insertion"):
    """Origin, insertion and insertion rotation of a flex by ``degrees`` about
    an axis across the line through a pivot a tenth of the length from an end."""
    line = wf.insertion - wf.origin
    axis = np.cross(line, np.eye(3)[np.argmin(np.abs(line))])
    axis /= np.linalg.norm(axis)
    pivot = wf.insertion - 0.1 * line if near == "insertion" else wf.origin + 0.1 * line
    r = Rotation.from_rotvec(np.radians(degrees) * axis).as_matrix()
    return wf.origin, pivot + r @ (wf.insertion - pivot), r


def _mesh_volume(p):
    return abs(pose_mesh(p).volume)


def test_default_mode_keeps_the_solid_volume_in_every_pose(wireframes):
    """The written surface's own volume (pyvista), total and muscle-only."""
    for wf in wireframes[:4]:
        rest = pose(wf, wf.origin, wf.insertion)
        v0, m0 = _mesh_volume(rest), measure(rest).muscle_volume_mm3
        poses = [pose(wf, *_stretched(wf, f)) for f in (0.6, 1.4)]
        for near in ("origin", "insertion"):
            for deg in (60, 120):
                o, i, r = _flexed(wf, deg, near=near)
                poses.append(pose(wf, o, i, insertion_rotation=r))
        poses.append(pose(wf, wf.origin, wf.insertion, origin_rotation=rz(60), insertion_rotation=rz(-60)))
        for p in poses:
            assert _mesh_volume(p) == pytest.approx(v0, rel=1e-6), (wf.name, p.warnings)
            assert measure(p).muscle_volume_mm3 == pytest.approx(m0, rel=1e-6)


def test_thesis_mode_loses_volume_in_flexion(wireframes):
    wf = wireframes[0]
    o, i, r = _flexed(wf, 90)
    thesis = _mesh_volume(pose(wf, o, i, insertion_rotation=r, mode="thesis"))
    rest = _mesh_volume(pose(wf, wf.origin, wf.insertion, mode="thesis"))
    assert thesis < 0.97 * rest


def test_surface_volume_matches_pyvista_and_mass(wireframes):
    wf = wireframes[0]
    p = pose(wf, *_stretched(wf, 1.2))
    m = measure(p, density_g_cm3=1.0)
    mesh = pose_mesh(p)
    assert mesh.n_open_edges == 0
    assert m.volume_mm3 == pytest.approx(mesh.volume, rel=1e-9)
    assert m.volume_mm3 == pytest.approx(m.slab_volumes.sum(), rel=1e-12)
    assert m.mass_g == pytest.approx(m.volume_mm3 * 1e-3, rel=1e-12)
    weights = m.slab_volumes / m.slab_volumes.sum()
    mids = 0.5 * (m.line_of_action[1:] + m.line_of_action[:-1])
    assert np.linalg.norm(m.centre_of_mass - weights @ mids) < 0.01 * p.length_mm
    assert np.all(np.linalg.eigvalsh(m.inertia_g_mm2) > 0)


def test_length_is_the_arc_of_the_line_of_action(wireframes):
    wf = wireframes[0]
    o, i, r = _flexed(wf, 90)
    p = pose(wf, o, i, insertion_rotation=r)
    arc = np.linalg.norm(np.diff(p.centres, axis=0), axis=1).sum()
    assert p.length_mm == pytest.approx(arc, rel=2e-3)
    assert p.chord_mm == pytest.approx(np.linalg.norm(i - o))
    assert p.length_mm > p.chord_mm * 1.02  # the bent line is longer than its chord


def test_pure_tendon_keeps_geometry_and_spacing_in_default_mode(wireframes):
    wf = next(w for w in wireframes if w.tendon[0] == 1.0 and w.tendon[1] > 0)
    p = pose(wf, *_stretched(wf, 1.4))
    rest_local = wf.vertices[0] - wf.centres[0]
    assert np.abs((p.vertices[0] - p.centres[0]) - rest_local).max() < 1e-12
    assert p.scales[0] == 1.0
    # the belly takes the change of length: tendon slices stay nearer their rest places
    belly = slice(wf.tendon_runs[0] + 1, wf.long - 1 - wf.tendon_runs[1])
    stretch_tendon = p.positions[1] / wf.rest_positions[1]
    stretch_belly = np.diff(p.positions[belly]).sum() / np.diff(wf.rest_positions[belly]).sum()
    assert stretch_tendon < stretch_belly
    thesis = pose(wf, *_stretched(wf, 1.4), mode="thesis")
    assert thesis.scales[0] < 1.0


def test_tendons_longer_than_the_muscle_warn_and_scale(wireframes):
    wf = next(w for w in wireframes if w.tendon_runs[0] > 0 and w.tendon_runs[1] > 0)
    p = pose(wf, *_stretched(wf, 0.05))
    assert p.warnings and "do not fit" in p.warnings[0]
    assert np.all(np.diff(p.positions) > 0)
    assert p.positions[-1] == pytest.approx(p.length_mm)
    assert p.chord_mm == pytest.approx(0.05 * wf.rest_length_mm)


def _z_muscle():
    library = make_synthetic_library(1, seed=2)
    m = library[0]
    return build_wireframe(m, lat=16, long=11)


def test_ends_keep_their_orientation_unless_rotated():
    wf = _z_muscle()
    o, i, r = _flexed(wf, 60)
    p = pose(wf, o, i, insertion_rotation=r)
    np.testing.assert_allclose(p.rotations[0], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(p.rotations[-1], r, atol=1e-12)
    q = pose(wf, *_stretched(wf, 1.3))
    np.testing.assert_allclose(q.rotations[[0, -1]], np.stack([np.eye(3)] * 2), atol=1e-12)
    ro, ri = rz(10), rz(60)
    t = pose(wf, wf.origin, wf.insertion, origin_rotation=ro, insertion_rotation=ri)
    np.testing.assert_allclose(t.rotations[0], ro, atol=1e-12)
    np.testing.assert_allclose(t.rotations[-1], ri, atol=1e-12)


def test_slerp_takes_the_short_way_across_180_degrees_where_euler_jumps():
    wf = _z_muscle()
    ro, ri = rz(170), rz(-170)
    euler = pose(wf, wf.origin, wf.insertion, origin_rotation=ro, insertion_rotation=ri, mode="thesis")
    twist = [Rotation.from_rotvec(np.radians(d) * wf.rest_direction).as_matrix() for d in (170, -170)]
    slerp = pose(wf, wf.origin, wf.insertion, origin_rotation=twist[0], insertion_rotation=twist[1])
    f = euler.positions / euler.chord_mm
    mid = int(np.argmin(np.abs(f - 0.5)))
    angle_euler = Rotation.from_matrix(euler.rotations[mid]).as_euler("xyz", degrees=True)[2]
    # Euler: 170 -> 0 -> -170 (340 degrees); the default takes 20 degrees in all
    assert abs(angle_euler - (170 - 340 * f[mid])) < 1e-6

    def steps(rotations):
        return np.degrees(
            [np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1)) for a, b in zip(rotations[:-1], rotations[1:])]
        )

    assert steps(slerp.rotations).sum() < 30.0
    assert steps(euler.rotations).sum() > 300.0


def test_normals_point_outward_everywhere(wireframes):
    for wf in wireframes:
        p = pose(wf, *_stretched(wf, 0.8), insertion_rotation=Rotation.from_euler("y", 20, degrees=True))
        radial = p.vertices - p.centres[:, None]
        assert np.all(np.einsum("sli,sli->sl", p.normals, radial) > 0)
        assert np.allclose(np.linalg.norm(p.normals, axis=-1), 1.0)


def test_materials_follow_table_4_1(wireframes):
    wf = next(w for w in wireframes if np.any(w.tendon == 0))
    p = pose(wf, wf.origin, wf.insertion)
    muscle = np.flatnonzero(p.tendon == 0)[0]
    assert np.allclose(p.vertex_material("diffuse")[muscle], [0.80, 0.05, 0.04])
    assert np.allclose(p.vertex_material("specular")[muscle], [0.85, 0.15, 0.10])
    assert np.all(p.vertex_material("shininess")[muscle] == 50)
    half = mix_materials(np.array(0.5))
    assert np.allclose(half["ambient"], [0.775, 0.40, 0.445])
    assert np.allclose(half["diffuse"], [0.725, 0.35, 0.395])
    assert half["shininess"] == pytest.approx(30.0)
    assert p.rgb.dtype == np.uint8 and tuple(p.rgb[muscle, 0]) == (204, 13, 10)


def test_bad_poses_are_rejected(wireframes):
    wf = wireframes[0]
    with pytest.raises(MuscleBenchError, match="origin and insertion apart"):
        pose(wf, wf.origin, wf.origin)
    with pytest.raises(MuscleBenchError, match="finite origin and insertion"):
        pose(wf, wf.origin, [np.nan, 0, 0])
    with pytest.raises(MuscleBenchError, match="mode one of"):
        pose(wf, wf.origin, wf.insertion, mode="gimbal")
    with pytest.raises(MuscleBenchError, match="rotation"):
        pose(wf, wf.origin, wf.insertion, origin_rotation=2 * np.eye(3))


def test_points_file_loads_poses_and_writes_back(tmp_path):
    path = write_synthetic_library(tmp_path / "lib", 2, seed=4)[1]
    muscle = read_points(path)
    assert muscle.name == "synthetic spindle 02"
    wf = build_wireframe(muscle, lat=12, long=10)
    p = pose(wf, *_stretched(wf, 1.1))
    out = write_points(tmp_path / "posed.points", pose_to_points(p))
    text = out.read_text()
    assert text.startswith("numplanes 10\ntendon ")
    assert "\noffset\n" in text and "\nmatrix\n" in text and "\ncentroid\n" in text and "\npoints 13\n" in text
    back = read_points(out)
    assert len(back.planes) == 10
    assert np.abs(back.planes[3].points[:-1] - p.vertices[3]).max() < 1e-6
    assert np.allclose(back.planes[-1].points[-1], back.planes[-1].points[0])
    again = build_wireframe(back, lat=12, long=10)
    assert again.rest_length_mm == pytest.approx(p.length_mm, rel=1e-6)


def test_out_reuses_the_grids_with_identical_results(wireframes):
    from pipeline.model.pose import pose_stack, stack_wireframes

    stack = stack_wireframes(wireframes)
    origins = np.stack([w.origin for w in wireframes])
    ends = {f: np.stack([w.origin + f * (w.insertion - w.origin) for w in wireframes]) for f in (0.8, 1.2)}
    fresh = pose_stack(stack, origins, ends[1.2])
    previous = pose_stack(stack, origins, ends[0.8])
    reused = pose_stack(stack, origins, ends[1.2], out=previous)
    assert reused.grid is previous.grid and reused.normal_grid is previous.normal_grid
    for key in ("grid", "normal_grid", "relative"):
        np.testing.assert_array_equal(getattr(reused, key), getattr(fresh, key))

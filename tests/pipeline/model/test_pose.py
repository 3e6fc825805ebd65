"""Posing: rest pose, volume, tendon, rotations, normals, materials, errors, .points round trip."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.errors import MuscleBenchError
from pipeline.io.points import read_points, write_points
from pipeline.model.measures import measure, measure_stack, pose_mesh
from pipeline.model.pose import (
    mix_materials,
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


def test_discrete_volume_kept_over_stretches_thesis_mode(wireframes):
    stack = stack_wireframes(wireframes)
    rest = np.array(
        [
            m.volume_mm3
            for m in measure_stack(pose_stack(stack, stack.origin, [w.insertion for w in wireframes], mode="thesis"))
        ]
    )
    for f in (0.5, 0.8, 1.2, 1.5):
        ins = np.array([_stretched(w, f)[1] for w in wireframes])
        vols = np.array([m.volume_mm3 for m in measure_stack(pose_stack(stack, stack.origin, ins, mode="thesis"))])
        assert np.abs(vols / rest - 1).max() < 1e-9


def test_closed_surface_volume_within_one_percent(wireframes):
    for wf in wireframes:
        rest = measure(pose(wf, wf.origin, wf.insertion, mode="thesis")).surface_volume_mm3
        for f in (0.7, 1.3):
            vol = measure(pose(wf, *_stretched(wf, f), mode="thesis")).surface_volume_mm3
            assert abs(vol / rest - 1) < 0.01


def test_surface_volume_matches_pyvista_and_mass(wireframes):
    wf = wireframes[0]
    p = pose(wf, *_stretched(wf, 1.2))
    m = measure(p, density_g_cm3=1.0)
    mesh = pose_mesh(p)
    assert mesh.n_open_edges == 0
    assert m.surface_volume_mm3 == pytest.approx(mesh.volume, rel=1e-9)
    assert m.mass_g == pytest.approx(m.surface_volume_mm3 * 1e-3, rel=1e-12)
    weights = m.slice_volumes / m.slice_volumes.sum()
    assert np.linalg.norm(m.centre_of_mass - weights @ m.line_of_action) < 0.01 * p.length_mm
    assert np.all(np.linalg.eigvalsh(m.inertia_g_mm2) > 0)


@pytest.mark.parametrize("mode", ["default", "thesis"])
def test_muscle_only_volume_kept(wireframes, mode):
    for wf in wireframes:
        rest = measure(pose(wf, wf.origin, wf.insertion, mode=mode)).muscle_volume_mm3
        for f in (0.5, 0.7, 1.3, 1.5):
            vol = measure(pose(wf, *_stretched(wf, f), mode=mode)).muscle_volume_mm3
            assert vol == pytest.approx(rest, rel=1e-9)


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
    assert p.positions[-1] == pytest.approx(0.05 * wf.rest_length_mm)


def _z_muscle():
    library = make_synthetic_library(1, seed=2)
    m = library[0]
    return build_wireframe(m, lat=16, long=11)


def test_euler_and_slerp_agree_for_twist_about_the_line():
    wf = _z_muscle()
    axis = wf.rest_direction
    ro = Rotation.from_rotvec(axis * np.radians(10)).as_matrix()
    ri = Rotation.from_rotvec(axis * np.radians(60)).as_matrix()
    a = pose(wf, wf.origin, wf.insertion, origin_rotation=ro, insertion_rotation=ri, mode="thesis")
    b = pose(wf, wf.origin, wf.insertion, origin_rotation=ro, insertion_rotation=ri, mode="default")
    # Euler angles of a twist about a general axis are not linear in the
    # angle, so the two agree only at the ends and near the line's axis;
    # about a world axis they agree everywhere:
    assert np.abs(a.vertices[[0, -1]] - b.vertices[[0, -1]]).max() < 1e-9
    a = pose(wf, wf.origin, wf.insertion, origin_rotation=rz(10), insertion_rotation=rz(60), mode="thesis")
    b = pose(wf, wf.origin, wf.insertion, origin_rotation=rz(10), insertion_rotation=rz(60), mode="default")
    assert np.abs(a.rotations - b.rotations).max() < 1e-12


def test_slerp_takes_the_short_way_across_180_degrees_where_euler_jumps():
    wf = _z_muscle()
    ro, ri = rz(170), rz(-170)
    slerp = pose(wf, wf.origin, wf.insertion, origin_rotation=ro, insertion_rotation=ri)
    euler = pose(wf, wf.origin, wf.insertion, origin_rotation=ro, insertion_rotation=ri, mode="thesis")
    f = slerp.positions / slerp.length_mm
    mid = int(np.argmin(np.abs(f - 0.5)))
    angle_slerp = Rotation.from_matrix(slerp.rotations[mid]).as_euler("xyz", degrees=True)[2]
    angle_euler = Rotation.from_matrix(euler.rotations[mid]).as_euler("xyz", degrees=True)[2]
    # slerp: 170 -> 180 -> -170 (20 degrees in all); Euler: 170 -> 0 -> -170 (340)
    assert abs((angle_slerp - (170 + 20 * f[mid]) + 180) % 360 - 180) < 1e-6
    assert abs(angle_euler - (170 - 340 * f[mid])) < 1e-6
    steps = np.degrees(
        [
            np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1))
            for a, b in zip(slerp.rotations[:-1], slerp.rotations[1:])
        ]
    )
    assert steps.max() < 5.0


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

"""Posing along a model's paths: the smoothed curve, lengths, the true volume, wrap depth."""

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.model.measures import pose_mesh, self_intersecting_faces
from pipeline.model.rotations import rotation_between
from pipeline.model.synthetic_library import make_synthetic_library
from pipeline.skeleton.attach import attach_library
from pipeline.skeleton.posing import path_curve, push_out_of_wraps
from pipeline.skeleton.wrap import WrapObject


def test_curve_of_a_straight_path_is_the_segment():
    curve = path_curve([[0, 0, 0], [0, 0, 10], [0, 0, 30]])
    assert curve.length_mm == pytest.approx(30.0)
    np.testing.assert_allclose(curve.points, [[0, 0, 0], [0, 0, 10], [0, 0, 30]], atol=1e-12)
    np.testing.assert_allclose(curve.arc, [0, 10, 30], atol=1e-12)
    np.testing.assert_allclose(curve.tangents, [[0, 0, 1]] * 3, atol=1e-12)


def test_a_corner_is_rounded_c1_and_barely_shorter():
    curve = path_curve([[0, 0, 0], [100, 0, 0], [100, 100, 0]])
    assert 200.0 * (1 - 1e-3) - 1e-9 <= curve.length_mm < 200.0
    turn = np.einsum("ij,ij->i", curve.tangents[1:], curve.tangents[:-1])
    assert turn.min() > np.cos(np.radians(6))  # no jump in the tangent (samples every 5 degrees of arc)
    np.testing.assert_allclose(curve.points[:, 2], 0, atol=1e-12)  # the arc stays in the corner's plane
    np.testing.assert_allclose(curve.points[-1], [100, 100, 0])


def test_zero_length_and_nan_paths_are_refused():
    with pytest.raises(MuscleBenchError, match="zero-length"):
        path_curve([[1, 2, 3], [1, 2, 3]])
    with pytest.raises(MuscleBenchError, match="finite"):
        path_curve([[0, 0, 0], [np.nan, 0, 0]])


def test_the_push_out_of_a_sphere():
    sphere = WrapObject("s", "sphere", "b", np.eye(4), {"radius": 5.0})
    moved, deepest = push_out_of_wraps([[0, 0, 3.0], [0, 0, 9.0]], [(sphere, np.eye(4))])
    assert deepest == pytest.approx(2.0)
    np.testing.assert_allclose(moved, [[0, 0, 5.0], [0, 0, 9.0]])


@pytest.mark.slow
def test_arm26_flexion_keeps_lengths_true_volume_and_stays_out_of_the_bones(arm26):
    from pipeline.skeleton.posing import SkeletonRig

    lib = make_synthetic_library(6, planes=8, points_per_plane=16)
    rig = SkeletonRig(
        arm26, attach_library(lib, arm26, dict(zip([m.name for m in lib], arm26.muscles))), lat=12, long=14
    )
    rest, ends = None, {}
    for angle in (0.0, 130.0):
        frame = rig.frame({"r_elbow_flex": angle})
        for k, (p, a) in enumerate(zip(frame.poses.poses, rig.attachments)):
            path = frame.skeleton.paths[a.muscle]
            for end, key in ((0, path.origin_frame), (-1, path.insertion_frame)):
                # the end plane's tangent and normal in its body's frame
                body = frame.skeleton.frames[key][:3, :3]
                rest_tangent = rig.stack.rest_tangents[k, end]
                rest_normal = np.cross(rest_tangent, np.eye(3)[np.argmin(np.abs(rest_tangent))])
                rest_normal /= np.linalg.norm(rest_normal)
                tangent, normal = body.T @ p.rotations[end] @ rest_tangent, body.T @ p.rotations[end] @ rest_normal
                if angle == 0.0:
                    ends[k, end] = tangent, normal
                else:
                    # the end rides its body: its frame there is the rest one swung onto the new tangent, no twist
                    t0, n0 = ends[k, end]
                    swung = rotation_between(t0[None], tangent[None])[0] @ n0
                    assert swung @ normal == pytest.approx(1.0, abs=1e-6)
        np.testing.assert_allclose(frame.length_mm, frame.opensim_length_mm, rtol=5e-3)
        volumes = np.array([pose_mesh(p).volume for p in frame.poses.poses])
        np.testing.assert_allclose(volumes, rig.rest_volume_mm3, rtol=1e-3)
        rest = volumes if rest is None else rest
        assert frame.wrap_depth_mm.max() <= 1.0
        # pressed on the bones, the surfaces flatten without folding
        assert [self_intersecting_faces(pose_mesh(p)) for p in frame.poses.poses] == [0] * len(rig.attachments)
        for p, a in zip(frame.poses.poses, rig.attachments):
            path = frame.skeleton.paths[a.muscle]
            np.testing.assert_allclose(p.centres[0], path.points[0], atol=1e-6)
            np.testing.assert_allclose(p.centres[-1], path.points[-1], atol=1e-6)
    assert frame.as_dict()["coordinates"] == {"r_shoulder_elev": 0.0, "r_elbow_flex": 130.0}


def test_a_slice_whose_path_runs_inside_the_wrap_is_left_in_place():
    sphere = WrapObject("s", "sphere", "b", np.eye(4), {"radius": 5.0})
    vertices = [[0, 0, 3.0], [0, 0, 4.5]]
    moved, _ = push_out_of_wraps(vertices, [(sphere, np.eye(4))], np.array([[0, 0, 1.0], [0, 0, 5.5]]))
    # the first vertex's path point is 4 mm inside: it stays; the second's is outside: pushed out towards it
    np.testing.assert_allclose(moved, [[0, 0, 3.0], [0, 0, 5.0]], atol=1e-9)


def test_a_slice_pressed_on_a_bone_flattens_against_it_in_its_plane_and_order():
    sphere = WrapObject("s", "sphere", "b", np.eye(4), {"radius": 5.0})
    centre = np.array([0.0, 0.0, 5.5])
    theta = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    ring = centre + 3.0 * np.c_[np.cos(theta), np.zeros_like(theta), np.sin(theta)]
    moved, deepest = push_out_of_wraps(ring, [(sphere, np.eye(4))], np.repeat(centre[None], len(ring), axis=0))
    assert deepest > 1.0
    assert np.linalg.norm(moved, axis=1).min() > 5.0 - 1e-3
    np.testing.assert_allclose(moved[:, 1], 0.0, atol=1e-12)
    # every vertex moved towards the centre along its own spoke: the ring keeps its order
    angles = np.unwrap(np.arctan2(moved[:, 2] - centre[2], moved[:, 0]))
    np.testing.assert_allclose(angles, np.unwrap(theta), atol=1e-9)


@pytest.mark.slow
def test_a_thick_real_muscle_over_the_humeral_head_keeps_its_volume_and_stays_out(arm26, shared_data):
    import pyvista as pv

    from pipeline.skeleton.posing import SkeletonRig
    from pipeline.slicing.auto import auto_slice

    mesh = pv.read(shared_data / "real-meshes" / "VHF_Left_Muscle_RectusFemoris_smooth.stl")
    muscle = auto_slice(mesh, 14, axis=(0, 0, 1), tol_mm=0.5).to_muscle("RectusFemoris")
    rig = SkeletonRig(arm26, attach_library([muscle], arm26, {"RectusFemoris": "BIClong"}), lat=16, long=16)
    for angle in (0.0, 60.0, 130.0):
        frame = rig.frame({"r_elbow_flex": angle})
        assert np.all(np.isfinite(frame.poses.vertices))
        assert pose_mesh(frame.poses.poses[0]).volume == pytest.approx(rig.rest_volume_mm3[0], rel=1e-3)
        assert frame.wrap_depth_mm[0] <= 1.0
        assert frame.length_mm[0] == pytest.approx(frame.opensim_length_mm[0], rel=5e-3)


@pytest.mark.slow
def test_the_fit_lifts_the_triceps_off_the_elbow_and_restores_the_volume_in_the_muscle_part(arm26):
    from pipeline.skeleton.posing import SkeletonRig

    lib = make_synthetic_library(6, planes=8, points_per_plane=16)
    attachments = attach_library(lib, arm26, dict(zip([m.name for m in lib], arm26.muscles)))
    fitted = SkeletonRig(arm26, attachments, lat=12, long=14).frame({"r_elbow_flex": 130.0})
    plain = SkeletonRig(arm26, attachments, lat=12, long=14, fit=False).frame({"r_elbow_flex": 130.0})
    tri = [k for k, a in enumerate(attachments) if a.muscle in ("TRIlong", "TRIlat")]
    # the model's pose cuts into the elbow's wrap cylinder; the fit leaves at most 1 mm
    assert plain.wrap_depth_mm[tri].min() > 2.0
    assert any("mm into a wrap object of TRIlat" in w for w in plain.warnings)
    assert fitted.wrap_depth_mm.max() <= 1.0 and not fitted.warnings
    # same line of action; the solid's volume is the rest one again
    np.testing.assert_allclose(fitted.poses.centres, plain.poses.centres)
    volumes = np.array([pose_mesh(p).volume for p in fitted.poses.poses])
    np.testing.assert_allclose(volumes, fitted.volume_mm3, rtol=1e-9)
    np.testing.assert_allclose(fitted.volume_mm3, plain.volume_mm3, rtol=1e-6)
    # the volume pressed out at the bone went back into the muscle part of the rings, the tendon kept its size
    grown = fitted.poses.scales[tri] / plain.poses.scales[tri]
    tendon = fitted.poses.stack.tendon[tri]
    np.testing.assert_allclose(grown[tendon == 1.0], 1.0)
    assert np.all(grown[tendon == 0.0] > 1.0 + 1e-4)


def test_thesis_mode_is_refused_its_line_of_action_is_straight(arm26):
    from pipeline.skeleton.posing import SkeletonRig

    lib = make_synthetic_library(1, planes=6, points_per_plane=12)
    attachments = attach_library(lib, arm26, {lib[0].name: "BRA"})
    with pytest.raises(MuscleBenchError, match="straight line of action"):
        SkeletonRig(arm26, attachments, lat=8, long=8, mode="thesis")

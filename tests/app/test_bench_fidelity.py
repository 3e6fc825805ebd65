"""The fidelity benchmark: its trajectories, its measures of a written
surface, one muscle played through it, and its summary against the targets."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from app.bench.fidelity import (
    PATCH_DEGREES,
    TRAJECTORIES,
    fidelity_targets,
    fidelity_trajectories,
    mesh_slab_volumes,
    muscle_fidelity,
    tendon_rigid_mm,
)
from pipeline.model.measures import measure, pose_mesh
from pipeline.model.pose import pose
from pipeline.model.synthetic_library import make_synthetic_library
from pipeline.model.wireframe import build_wireframe

ORIGIN = np.array([10.0, -5.0, 0.0])
INSERTION = np.array([10.0, -5.0, -100.0])


def _angle_deg(rotation) -> float:
    return float(np.degrees(Rotation.from_matrix(rotation).magnitude()))


def test_patch_trajectories_turn_one_patch_with_the_ends_fixed():
    trajectories = fidelity_trajectories(ORIGIN, INSERTION)
    assert list(trajectories) == list(TRAJECTORIES)
    line = (INSERTION - ORIGIN) / 100.0
    for key, turned in (("insertion_patch", 3), ("origin_patch", 2)):
        o, i, r_o, r_i = trajectories[key].at(1.0)
        assert np.allclose(o, ORIGIN) and np.allclose(i, INSERTION)
        rotation = (r_o, r_i)[turned - 2]
        still = (r_o, r_i)[3 - turned]
        assert _angle_deg(rotation) == pytest.approx(PATCH_DEGREES)
        assert _angle_deg(still) == pytest.approx(0.0, abs=1e-9)
        # about an axis across the line; half way, half the angle
        assert abs(Rotation.from_matrix(rotation).as_rotvec() @ line) < 1e-9
        assert _angle_deg(trajectories[key].at(0.5)[turned]) == pytest.approx(PATCH_DEGREES / 2)


def test_twist_turns_the_patches_about_the_line_in_opposite_senses():
    _, _, r_o, r_i = fidelity_trajectories(ORIGIN, INSERTION)["twist"].at(1.0)
    line = (INSERTION - ORIGIN) / 100.0
    assert Rotation.from_matrix(r_o).as_rotvec() == pytest.approx(-np.radians(PATCH_DEGREES) * line)
    assert Rotation.from_matrix(r_i).as_rotvec() == pytest.approx(np.radians(PATCH_DEGREES) * line)


def test_keyframe_path_passes_a_flex_and_comes_back_to_rest():
    path = fidelity_trajectories(ORIGIN, INSERTION)["keyframes"]
    o, i, r_o, r_i = path.at(0.5)
    assert np.allclose(o, ORIGIN)
    # 60 degrees about a joint 10 mm from the insertion: the insertion moves 10 mm
    assert np.linalg.norm(i - (INSERTION + [0, 0, 10])) == pytest.approx(10.0)
    assert _angle_deg(r_i) == pytest.approx(60.0) and _angle_deg(r_o) == pytest.approx(20.0)
    assert np.allclose(path.at(0.25)[1], ORIGIN + 0.8 * (INSERTION - ORIGIN))
    o, i, r_o, r_i = path.at(1.0)
    assert np.allclose(i, INSERTION) and _angle_deg(r_o) < 1e-6 and _angle_deg(r_i) < 1e-6


def test_slabs_of_a_written_surface_sum_to_its_volume_and_match_the_model():
    wf = build_wireframe(make_synthetic_library(4)[3], lat=16, long=12)
    p = pose(wf, wf.origin, wf.insertion)
    mesh = pose_mesh(p)
    slabs = mesh_slab_volumes(mesh, 16, 12)
    assert slabs.shape == (11,)
    assert slabs.sum() == pytest.approx(abs(mesh.volume), rel=1e-9)
    assert slabs == pytest.approx(measure(p).slab_volumes, rel=1e-3)


def test_tendon_rigidity_is_the_distance_left_after_the_best_rigid_fit():
    rng = np.random.default_rng(3)
    rest = rng.normal(size=(30, 3)) * 5.0
    moved = Rotation.from_rotvec([0.3, -0.5, 0.9]).apply(rest) + [4.0, 1.0, -2.0]
    ends = [np.arange(10), np.arange(20, 30)]
    assert tendon_rigid_mm(rest, moved, ends) < 1e-12
    stretched = moved.copy()
    stretched[:10] = moved[:10] + 0.01 * (moved[:10] - moved[:10].mean(axis=0))
    assert tendon_rigid_mm(rest, stretched, ends) == pytest.approx(
        0.01 * np.linalg.norm(rest[:10] - rest[:10].mean(axis=0), axis=1).max(), rel=0.05
    )
    assert tendon_rigid_mm(rest, stretched, ends[1:]) < 1e-12


@pytest.mark.slow
def test_one_tendon_muscle_keeps_its_volumes_in_default_mode_and_loses_them_in_thesis_mode():
    muscle = make_synthetic_library(4)[3]  # tendon at both ends
    result = muscle_fidelity(
        muscle, source="synthetic", frames=3, trajectories=("flex_near_insertion", "twist"), resolution=16
    )
    row = result["muscle"]
    wf = build_wireframe(muscle, lat=16, long=16)
    rest = measure(pose(wf, wf.origin, wf.insertion))
    assert row["rest_volume_mm3"] == pytest.approx(rest.volume_mm3, rel=1e-9)
    assert row["tendon_volume_mm3"] == pytest.approx(rest.volume_mm3 - rest.muscle_volume_mm3, rel=1e-3)
    assert row["loops_mean_mm"] < row["loops_max_mm"] < 1.0
    # as many points around as the loops have follow them closer than 16
    assert row["fine_lat"] == max(200, max(len(p.points) for p in muscle.planes))
    assert row["loops_max_mm_fine"] < 0.5 * row["loops_max_mm"]
    default = {r["trajectory"]: r for r in result["poses"]["default"]}
    thesis = {r["trajectory"]: r for r in result["poses"]["thesis"]}
    assert set(default) == set(thesis) == {"flex_near_insertion", "twist"}
    for r in default.values():
        assert r["volume_change_pct"] < 0.1 and r["muscle_only_change_pct"] < 0.1
        assert r["model_muscle_only_change_pct"] < 0.1
        assert r["tendon_rigid_mm"] < 1e-6 and r["self_intersecting_faces"] == 0
    # thesis mode's straight line loses the solid in a 120 degree flex
    flex = thesis["flex_near_insertion"]
    assert flex["volume_change_pct"] > 10.0 and flex["at_frame"] == 3 and flex["frames_over_0.1pct"] == [2, 3]
    assert row["thesis_max_volume_change_pct"] == flex["volume_change_pct"]
    # and its tendon is not rigid there, which the rigid fit sees
    assert flex["tendon_rigid_mm"] > 1e-3


def test_targets_give_the_worst_of_each_figure_and_list_every_miss():
    muscles = [
        {"name": "a", "source": "synthetic", "rest_vs_source_pct": -0.7, "loops_mean_mm": 0.01, "loops_max_mm": 0.1},
        {"name": "b", "source": "synthetic", "rest_vs_source_pct": 0.2, "loops_mean_mm": 0.06, "loops_max_mm": 0.2},
        {"name": "c", "source": "synthetic", "loops_mean_mm": 0.02, "loops_max_mm": 0.25},
        # a real mesh's loops are held to the bar only at many points around
        {"name": "d", "source": "real mesh", "loops_mean_mm": 0.2, "loops_max_mm": 2.0, "loops_max_mm_fine": 0.1},
    ]
    poses = [
        {"muscle": "a", "trajectory": "stretch", "volume_change_pct": 0.05, "at_frame": 3, "frames_over_0.1pct": []}
        | {"self_intersecting_faces": 0, "faces_at_frame": None, "frames_with_faces": []},
        {"muscle": "b", "trajectory": "twist", "volume_change_pct": 0.3, "at_frame": 7, "frames_over_0.1pct": [6, 7]}
        | {"self_intersecting_faces": 12, "faces_at_frame": 9, "frames_with_faces": [8, 9]},
    ]
    targets, misses = fidelity_targets(muscles, poses)
    assert "muscle_only_change_pct" not in targets
    volume = targets["volume_change_pct"]
    assert (volume["worst"], volume["muscle"], volume["trajectory"], volume["frame"], volume["met"]) == (
        0.3,
        "b",
        "twist",
        7,
        False,
    )
    assert targets["rest_vs_source_pct"]["worst"] == -0.7 and not targets["rest_vs_source_pct"]["met"]
    assert targets["loops_max_mm"]["met"] and not targets["loops_mean_mm"]["met"]
    assert targets["loops_max_mm_fine"]["met"]
    assert targets["self_intersecting_faces"]["frame"] == 9
    found = {(m["figure"], m["muscle"]): m for m in misses}
    assert set(found) == {
        ("volume_change_pct", "b"),
        ("self_intersecting_faces", "b"),
        ("rest_vs_source_pct", "a"),
        ("loops_mean_mm", "b"),
    }
    assert found[("self_intersecting_faces", "b")]["frames"] == [8, 9]
    assert found[("volume_change_pct", "b")]["worst_frame"] == 7

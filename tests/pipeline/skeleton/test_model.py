"""OpenSim models read through opensim: listing, posing, paths, errors."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.skeleton.model import load_model

pytestmark = pytest.mark.slow  # loading OpenSim and a model takes a second or two


def test_arm26_lists_its_coordinates_muscles_and_wraps(arm26):
    elbow = arm26.coordinate("r_elbow_flex")
    assert elbow.motion == "rotational" and elbow.unit == "deg"
    assert (elbow.minimum, round(elbow.maximum, 4)) == (0.0, 130.0)
    assert arm26.muscles == ("TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA")
    tri = arm26.wrap_object("TRI")
    assert (tri.kind, tri.body, tri.dimensions["radius"], tri.dimensions["length"]) == (
        "cylinder",
        "r_humerus",
        16.0,
        50.0,
    )
    np.testing.assert_allclose(tri.transform[:3, 3], [2.8, -291.9, -6.9])
    assert arm26.muscle_wraps("TRIlong") == ("TRI", "TRIlonghh", "TRIlongglen")
    assert all(b.file is not None and b.file.suffix == ".vtp" for b in arm26.bone_meshes)


def test_arm26_paths_follow_the_wrap_and_match_opensims_length(arm26):
    for angle in (0.0, 65.0, 130.0):
        pose = arm26.pose({"r_elbow_flex": angle})
        for path in pose.paths.values():
            assert path.polyline_length_mm == pytest.approx(path.length_mm, rel=1e-4)
    # at full flexion the triceps runs over the elbow cylinder: OpenSim's surface points are in the path
    assert len(arm26.pose({"r_elbow_flex": 130}).paths["TRIlong"].points) > 5
    assert len(arm26.pose({"r_elbow_flex": 0}).paths["TRIlong"].points) == 5


def test_arm26_elbow_turns_the_forearm_by_the_angle(arm26):
    straight, bent = arm26.pose({"r_elbow_flex": 0}), arm26.pose({"r_elbow_flex": 90})
    key_h, key_u = "/bodyset/r_humerus", "/bodyset/r_ulna_radius_hand"
    relative = [p.frames[key_h][:3, :3].T @ p.frames[key_u][:3, :3] for p in (straight, bent)]
    turn = Rotation.from_matrix(relative[1] @ relative[0].T).magnitude()
    assert np.degrees(turn) == pytest.approx(90.0, abs=1e-6)
    np.testing.assert_allclose(straight.frames[key_h], bent.frames[key_h])
    assert bent.paths["BRA"].length_mm < straight.paths["BRA"].length_mm - 20


def test_bad_values_are_named(arm26):
    with pytest.raises(MuscleBenchError, match=r"r_elbow_flex.*\[0, 130\] deg, got 150"):
        arm26.pose({"r_elbow_flex": 150})
    with pytest.raises(MuscleBenchError, match="r_knee"):
        arm26.pose({"r_knee": 10})
    with pytest.raises(MuscleBenchError, match="finite"):
        arm26.pose({"r_elbow_flex": float("nan")})


def test_missing_and_broken_models_are_format_errors(tmp_path):
    with pytest.raises(FormatError, match="no such file"):
        load_model(tmp_path / "none.osim")
    broken = tmp_path / "broken.osim"
    broken.write_text("<OpenSimDocument Version='40000'><Model name='x'><BodySet><objects><Body name='a'>")
    with pytest.raises(FormatError, match="OpenSim cannot load") as info:
        load_model(broken)
    assert info.value.path == str(broken)


def test_another_model_with_a_slider_a_sphere_and_a_torus(tiny_osim):
    model = load_model(tiny_osim)
    assert [c.name for c in model.coordinates] == ["base_tx", "hip_flex", "knee_flex"]
    slide = model.coordinate("base_tx")
    assert (slide.motion, slide.unit, slide.minimum, slide.maximum) == ("translational", "mm", -50.0, 50.0)
    kinds = {w.name: (w.kind, w.dimensions) for w in model.wrap_objects}
    assert kinds == {
        "knee_ball": ("sphere", {"radius": 30.0}),
        "ring": ("torus", {"inner_radius": 10.0, "outer_radius": 50.0}),
    }
    pose = model.pose({"base_tx": 20.0})
    np.testing.assert_allclose(pose.frames["/bodyset/base"][:3, 3], [20, 0, 0], atol=1e-9)
    path = pose.paths["front"]
    # straight the knee, the path wraps over the sphere, longer than the 600 mm chord
    assert path.length_mm > 600.0 and len(path.points) > 2
    assert path.polyline_length_mm == pytest.approx(path.length_mm, rel=1e-4)
    bent = model.pose({"knee_flex": -90.0}).paths["front"]
    assert bent.length_mm < path.length_mm - 50

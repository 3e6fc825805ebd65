"""Trajectories: the registry, stretch, flex, joint, the keyframe CSVs and their errors."""

import numpy as np
import pytest

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.model.trajectory import (
    REGISTRY,
    Keyframe,
    build_trajectory,
    parse_trajectory,
    read_coordinate_csv,
    read_keyframes_csv,
    spec_help,
    type_of,
    write_keyframes_csv,
)

O = np.array([0.0, 0.0, 0.0])
I = np.array([0.0, 0.0, -100.0])


def test_stretch_goes_from_a_to_b():
    tr = parse_trajectory("stretch:0.8:1.2", rest_origin=O, rest_insertion=I)
    ends = [state[1][2] for _, state in tr.frames(6)]
    np.testing.assert_allclose(ends, [-80, -88, -96, -104, -112, -120])
    assert tr.spec == "stretch:0.8:1.2"


def test_stretch_loop_goes_there_and_back():
    tr = parse_trajectory("stretch:0.8:1.2:loop", rest_origin=O, rest_insertion=I)
    assert np.allclose(tr.at(0.0)[1], [0, 0, -80])
    assert np.allclose(tr.at(0.25)[1], [0, 0, -100])
    assert np.allclose(tr.at(0.5)[1], [0, 0, -120])
    assert np.allclose(tr.at(1.0)[1], [0, 0, -80])
    assert np.allclose(tr.at(0.5)[0], O) and tr.at(0.5)[2] is None
    assert [t for t, _ in tr.frames(5)] == [0.0, 0.25, 0.5, 0.75, 1.0]


def test_flex_rotates_insertion_about_pivot():
    assert np.allclose(
        parse_trajectory("flex:0,0,-50:1,0,0:90", rest_origin=O, rest_insertion=I).at(1.0)[1], [0, 50, -50]
    )
    tr = parse_trajectory("flex:0,0,-50:1,0,0:90:loop", rest_origin=O, rest_insertion=I)
    o, i, ro, ri = tr.at(0.5)
    # (0, 0, -50) from the pivot rotated 90 degrees about +x -> (0, 50, 0)
    assert np.allclose(i, [0, 50, -50])
    assert ro is None and np.allclose(ri @ [0, 0, -1], [0, 1, 0])
    assert np.allclose(tr.at(0.25)[1], [0, 50 * np.sin(np.pi / 4), -50 - 50 * np.cos(np.pi / 4)])
    assert np.allclose(tr.at(1.0)[1], I)


def test_keyframes_round_trip_and_interpolate(tmp_path):
    frames = [
        Keyframe(10.0, (0, 0, 0), (0, 0, -100), (0, 0, 0), (0, 0, 0)),
        Keyframe(20.0, (0, 0, 0), (0, 0, -120), (0, 0, 0), (0, 0, 90)),
        Keyframe(30.0, (2, 0, 0), (0, 0, -110), (0, 0, 0), (0, 0, 170)),
    ]
    path = write_keyframes_csv(tmp_path / "k.csv", frames)
    back = read_keyframes_csv(path)
    assert back == frames
    tr = parse_trajectory(str(path), rest_origin=O, rest_insertion=I)
    o, i, ro, ri = tr.at(0.25)
    assert np.allclose(i, [0, 0, -110]) and np.allclose(o, 0)
    assert np.allclose(
        ri, [[np.cos(np.pi / 4), -np.sin(np.pi / 4), 0], [np.sin(np.pi / 4), np.cos(np.pi / 4), 0], [0, 0, 1]]
    )
    assert np.allclose(tr.at(0.75)[0], [1, 0, 0])


@pytest.mark.parametrize(
    "text, line, message",
    [
        ("time,ox,oy,oz,ix,iy\n0,0,0,0,0,0\n", 1, "missing iz"),
        ("time,ox,oy,oz,ix,iy,iz\n0,0,0,0,0,0,1\n1,0,x,0,0,0,1\n", 3, "column 'oy', got 'x'"),
        ("time,ox,oy,oz,ix,iy,iz\n0,0,0,0,0,0,1\n0,0,0,0,0,0,2\n", 3, "time after 0, got 0"),
        ("time,ox,oy,oz,ix,iy,iz\n0,0,0,0,0,0,1\n", 2, "at least 2 keyframe rows, got 1"),
        ("time,ox,oy,oz,ix,iy,iz\n0,0,0,0,0,0,1\n1,0,0,0,0,0\n", 3, "expected 7 values, got 6"),
        ("time,ox,oy,oz,ix,iy,iz,orx\n0,0,0,0,0,0,1,0\n", 1, "all rotation columns"),
        ("time,ox,oy,oz,ix,iy,iz\n0,0,0,0,0,0,1\n1,0,0,nan,0,0,1\n", 3, "finite number in column 'oz'"),
    ],
)
def test_csv_errors_name_file_and_line(tmp_path, text, line, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(FormatError, match=message) as info:
        read_keyframes_csv(path)
    assert info.value.line == line and info.value.path == str(path)


@pytest.mark.parametrize(
    "spec",
    [
        "stretch:1",
        "stretch:a:1",
        "stretch:0:1",
        "stretch:1:2:3",
        "flex:0,0:1,0,0:30",
        "flex:0,0,0:0,0,0:30",
        "wobble",
        "joint:r_elbow_flex:0",
        "joint:r_elbow_flex:0:nan",
        "joint::0:90",
    ],
)
def test_bad_specs_are_rejected(spec):
    with pytest.raises(MuscleBenchError, match="trajectory"):
        parse_trajectory(spec, rest_origin=O, rest_insertion=I, drives=None)


def test_time_outside_unit_interval_is_rejected():
    tr = parse_trajectory("stretch:1:2", rest_origin=O, rest_insertion=I)
    with pytest.raises(MuscleBenchError, match=r"time in \[0, 1\], got 1.5"):
        tr.at(1.5)


def test_joint_goes_from_and_to_in_degrees():
    tr = parse_trajectory("joint:r_elbow_flex:0:130", drives="coordinates")
    assert tr.drives == "coordinates" and tr.kind == "joint"
    assert [v["r_elbow_flex"] for _, v in tr.frames(3)] == [0.0, 65.0, 130.0]
    loop = parse_trajectory("joint:r_elbow_flex:10:30:loop", drives="coordinates")
    assert [v["r_elbow_flex"] for _, v in loop.frames(5)] == [10.0, 20.0, 30.0, 20.0, 10.0]


def test_a_coordinate_trajectory_asked_for_ends_names_what_it_needs():
    with pytest.raises(MuscleBenchError, match="needs a skeleton model"):
        parse_trajectory("joint:r_elbow_flex:0:90", rest_origin=O, rest_insertion=I)
    with pytest.raises(MuscleBenchError, match="drives ends"):
        parse_trajectory("stretch:1:2", drives="coordinates")


def test_coordinate_csv_interpolates_and_is_told_from_the_ends_csv(tmp_path):
    path = tmp_path / "c.csv"
    path.write_text("time,r_shoulder_elev,r_elbow_flex\n0,0,0\n2,20,100\n4,20,130\n")
    assert type_of(str(path)).name == "coordinates"
    tr = parse_trajectory(str(path), drives="coordinates")
    assert tr.at(0.25) == {"r_shoulder_elev": 10.0, "r_elbow_flex": 50.0}
    assert tr.at(0.75) == {"r_shoulder_elev": 20.0, "r_elbow_flex": 115.0}
    ends = write_keyframes_csv(
        tmp_path / "k.csv", [Keyframe(0, (0, 0, 0), (0, 0, -1)), Keyframe(1, (0, 0, 0), (0, 0, -2))]
    )
    assert type_of(str(ends)).name == "keyframes"


@pytest.mark.parametrize(
    "text, line, message",
    [
        ("r_elbow_flex\n0\n", 1, "header time,COORD1"),
        ("time,a,a\n0,1,2\n1,1,2\n", 1, "a more than once"),
        ("time,a\n0,1\n1,x\n", 3, "number in column 'a', got 'x'"),
        ("time,a\n0,1\n0,2\n", 3, "time after 0"),
        ("time,a\n0,1\n", 2, "at least 2 keyframe rows"),
        ("time,a\n0,1\n1,inf\n", 3, "finite number"),
    ],
)
def test_coordinate_csv_errors_name_file_and_line(tmp_path, text, line, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(FormatError, match=message) as info:
        read_coordinate_csv(path)
    assert info.value.line == line


def test_every_registered_type_builds_from_its_form_defaults_and_is_in_the_help():
    help_text = spec_help()
    for kind in REGISTRY.values():
        assert kind.syntax in help_text
        if any(f.kind in ("file", "coordinate") for f in kind.fields):
            continue
        tr = build_trajectory(kind.name, rest_origin=O, rest_insertion=I)
        assert tr.kind == kind.name and tr.drives == kind.drives
    tr = build_trajectory("stretch", {"start": 1.0, "stop": 2.0}, rest_origin=O, rest_insertion=I)
    assert np.allclose(tr.at(1.0)[1], [0, 0, -200])
    tr = build_trajectory("joint", {"coordinate": "knee", "start": 5, "stop": 15})
    assert tr.at(0.5) == {"knee": 10.0}
    with pytest.raises(MuscleBenchError, match="wobble"):
        build_trajectory("stretch", {"wobble": 1}, rest_origin=O, rest_insertion=I)

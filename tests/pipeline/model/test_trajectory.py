"""Trajectories: stretch, flex, keyframe CSV and its errors."""

import numpy as np
import pytest

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.model.trajectory import (
    Keyframe,
    parse_trajectory,
    read_keyframes_csv,
    write_keyframes_csv,
)

O = np.array([0.0, 0.0, 0.0])
I = np.array([0.0, 0.0, -100.0])


def test_stretch_goes_there_and_back():
    tr = parse_trajectory("stretch:0.8:1.2", rest_origin=O, rest_insertion=I)
    assert np.allclose(tr.at(0.0)[1], [0, 0, -80])
    assert np.allclose(tr.at(0.25)[1], [0, 0, -100])
    assert np.allclose(tr.at(0.5)[1], [0, 0, -120])
    assert np.allclose(tr.at(1.0)[1], [0, 0, -80])
    assert np.allclose(tr.at(0.5)[0], O) and tr.at(0.5)[2] is None
    assert [t for t, _ in tr.frames(5)] == [0.0, 0.25, 0.5, 0.75, 1.0]


def test_flex_rotates_insertion_about_pivot():
    tr = parse_trajectory("flex:0,0,-50:1,0,0:90", rest_origin=O, rest_insertion=I)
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
    "spec", ["stretch:1", "stretch:a:1", "stretch:0:1", "flex:0,0:1,0,0:30", "flex:0,0,0:0,0,0:30", "wobble"]
)
def test_bad_specs_are_rejected(spec):
    with pytest.raises(MuscleBenchError, match="trajectory"):
        parse_trajectory(spec, rest_origin=O, rest_insertion=I)


def test_time_outside_unit_interval_is_rejected():
    tr = parse_trajectory("stretch:1:2", rest_origin=O, rest_insertion=I)
    with pytest.raises(MuscleBenchError, match=r"time in \[0, 1\], got 1.5"):
        tr.at(1.5)

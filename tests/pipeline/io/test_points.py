"""The ``.points`` reader and writer."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.points import (
    Plane,
    PointsMuscle,
    format_points,
    parse_points,
    polygon_area_mm2,
    read_library,
    read_points,
    write_library,
    write_points,
)

#: A valid two-plane file; each line is numbered in the comments of the
#: malformed cases below.
VALID = """\
numplanes 2
tendon 0.25
offset
   12.500000    40.250000   -310.000000
matrix
    2.000000     0.000000    0.000000    0.000000
    0.000000     2.000000    0.000000    0.000000
    0.000000     0.000000    2.000000    0.000000
    0.000000     0.000000    0.000000    1.000000
centroid
   12.500000    40.250000   -310.000000
points 3
   10.000000    38.000000   -310.000000
   15.000000    38.500000   -310.000000
   12.500000    44.250000   -310.000000
offset
   1 2 3
matrix
   1 0 0 0
   0 1 0 0
   0 0 1 0
   0 0 0 1
centroid
   1 2 3
points 4
   0 0 3
   2 0 3
   2 4 3
   0 4 3
"""


def _lines() -> list[str]:
    return VALID.splitlines()


def _replace(lineno: int, text: str) -> str:
    lines = _lines()
    lines[lineno - 1] = text
    return "\n".join(lines) + "\n"


def _muscle(rng: np.random.Generator, name: str = "teres minor", planes: int = 3) -> PointsMuscle:
    out = []
    for k in range(planes):
        n = int(rng.integers(3, 30))
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        pts = np.column_stack([np.cos(ang) * 5, np.sin(ang) * 3, np.full(n, -10.0 * k)]) + rng.normal(0, 1e-3, (n, 3))
        matrix = np.eye(4)
        matrix[:3, :3] = rng.normal(0, 2, (3, 3))
        out.append(
            Plane(
                points=pts * 37.123456789,
                offset=pts.mean(axis=0),
                matrix=matrix,
                centroid=rng.normal(0, 100, 3),
                tendon=float(rng.uniform(0, 1)),
            )
        )
    return PointsMuscle(name=name, planes=out)


def test_round_trip_to_1e6(tmp_path):
    rng = np.random.default_rng(4)
    muscle = _muscle(rng)
    path = write_points(tmp_path / "teres minor.points", muscle)
    back = read_points(path)
    assert back.name == "teres minor"
    assert len(back.planes) == 3
    for a, b in zip(muscle.planes, back.planes):
        for attr in ("points", "offset", "matrix", "centroid"):
            np.testing.assert_allclose(getattr(b, attr), getattr(a, attr), atol=5.1e-7, rtol=0)
        assert abs(a.tendon - b.tendon) <= 5.1e-7
    assert back.length_mm == pytest.approx(muscle.length_mm, abs=1e-5)
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


def test_reads_spec_example_values():
    muscle = parse_points(VALID, name="x")
    first, second = muscle.planes
    assert first.tendon == 0.25 and second.tendon == 0.0
    np.testing.assert_array_equal(first.offset, [12.5, 40.25, -310.0])
    np.testing.assert_array_equal(first.matrix, np.diag([2.0, 2.0, 2.0, 1.0]))
    np.testing.assert_array_equal(second.points[2], [2, 4, 3])
    np.testing.assert_array_equal(first.normal, [0, 0, 1])
    assert polygon_area_mm2(second.points) == pytest.approx(8.0)
    assert muscle.length_mm == pytest.approx(np.linalg.norm([11.5, 38.25, -313.0]))


def test_writer_layout_is_exact():
    text = format_points(parse_points(VALID))
    lines = text.splitlines()
    assert lines[:5] == ["numplanes 2", "tendon 0.250000", "offset", "   12.500000    40.250000  -310.000000", "matrix"]
    assert lines[5] == "    2.000000     0.000000     0.000000     0.000000"
    assert lines[11] == "points 3"
    assert lines[15] == "tendon 0.000000"  # always written
    assert text.endswith("    0.000000     4.000000     3.000000\n")


def test_writer_never_writes_negative_zero():
    muscle = parse_points(VALID)
    muscle.planes[0].offset = np.array([-0.0, -1e-9, 1.0])
    assert "-0.000000" not in format_points(muscle)


def test_crlf_and_numbers_on_keyword_line():
    compact = (
        "numplanes 1\r\ntendon\r\n0.5 offset 1 2 3\r\nmatrix 1 0 0 0 0 1 0 0\r\n 0 0 1 0 0 0 0 1 centroid 1\t2\t3\r\n"
        "points 4 0 0 0 1 0 0\r\n1 1 0\r\n0 0 0\r\n"
    )
    muscle = parse_points(compact)
    (plane,) = muscle.planes
    assert plane.tendon == 0.5
    np.testing.assert_array_equal(plane.centroid, [1, 2, 3])
    assert plane.points.shape == (4, 3)  # the closing repeat of the first point is kept
    assert polygon_area_mm2(plane.points) == pytest.approx(0.5)


def test_numplanes_is_optional_and_tendon_absent_means_zero():
    text = "\n".join(_lines()[2:]) + "\n"
    muscle = parse_points(text)
    assert len(muscle.planes) == 2 and muscle.planes[0].tendon == 0.0


MALFORMED = {
    "numplanes too many": (_replace(1, "numplanes 3"), 1, "expected 3 planes"),
    "numplanes not a count": (_replace(1, "numplanes two"), 1, "whole number after 'numplanes'"),
    "points fewer rows": (_replace(12, "points 4"), 16, "12 numbers"),
    "points more rows": (_replace(12, "points 2"), 15, "2 rows of x y z"),
    "non-number": (_replace(14, "15.0 abc -310"), 14, "got 'abc'"),
    "nan": (_replace(7, "0 nan 0 0"), 7, "finite number"),
    "infinity": (_replace(13, "inf 0 0"), 13, "finite number"),
    "overflow to infinity": (_replace(4, "1e999 0 0"), 4, "finite number"),
    "python float syntax": (_replace(4, "1_000 0 0"), 4, "got '1_000'"),
    "fewer than 3 points": (
        _replace(25, "points 2").replace("   0 4 3\n", "").replace("   2 4 3\n", ""),
        25,
        "at least 3",
    ),
    "closing repeat leaves 2": (
        VALID.replace("points 4\n   0 0 3\n   2 0 3\n   2 4 3\n   0 4 3\n", "points 3\n 0 0 3\n 2 0 3\n 0 0 3\n"),
        25,
        "at least 3 distinct",
    ),
    "missing matrix": (
        "\n".join(_lines()[:4] + _lines()[9:]) + "\n",
        5,
        "expected 'matrix', got 'centroid'",
    ),
    "missing offset": (_replace(16, "matrix"), 16, "expected 'tendon' or 'offset' or end of file, got 'matrix'"),
    "offset line replaced by numbers": (_replace(16, "   1 2 3"), 16, "3 rows of x y z as 'points 3' (line 12) says"),
    "unknown keyword": (_replace(10, "centre"), 10, "expected 'centroid', got 'centre'"),
    "unknown first keyword": ("plane 1\n", 1, "'numplanes', 'tendon' or 'offset'"),
    "empty file": ("", 1, "got end of file"),
    "truncated in matrix": ("\n".join(_lines()[:7]) + "\n", 7, "got end of file"),
    "truncated in points": ("\n".join(_lines()[:27]) + "\n", 27, "got end of file"),
    "tendon above 1": (_replace(2, "tendon 1.5"), 2, "between 0 and 1"),
    "tendon negative": (_replace(2, "tendon -0.1"), 2, "between 0 and 1"),
    "zero normal": (_replace(8, "0 0 0 0"), 5, "plane normal"),
    "numplanes zero": ("numplanes 0\n", 1, "at least 1 plane"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_is_rejected_with_line(case, tmp_path):
    text, line, fragment = MALFORMED[case]
    path = tmp_path / "bad.points"
    path.write_text(text)
    with pytest.raises(FormatError) as info:
        read_points(path)
    assert info.value.line == line, str(info.value)
    assert fragment in str(info.value)
    assert str(info.value).startswith(f"{path}:{line}: expected ")


def test_unreadable_and_non_utf8(tmp_path):
    with pytest.raises(FormatError, match="readable"):
        read_points(tmp_path / "missing.points")
    path = tmp_path / "latin.points"
    path.write_bytes(b"numplanes 1\noffset \xff\n")
    with pytest.raises(FormatError) as info:
        read_points(path)
    assert info.value.line == 2 and "UTF-8" in str(info.value)


def test_library_loads_good_files_and_reports_bad(tmp_path):
    rng = np.random.default_rng(1)
    written = write_library(tmp_path, [_muscle(rng, "deltoid"), _muscle(rng, "teres minor", planes=5)])
    assert sorted(p.name for p in written) == ["deltoid.points", "teres minor.points"]
    (tmp_path / "broken.points").write_text(_replace(7, "0 x 0 0"))
    (tmp_path / "notes.txt").write_text("not a muscle")
    muscles, errors = read_library(tmp_path)
    assert [m.name for m in muscles] == ["deltoid", "teres minor"]
    assert [len(m.planes) for m in muscles] == [3, 5]
    assert len(errors) == 1 and errors[0].line == 7 and errors[0].path.endswith("broken.points")
    single, none = read_library(tmp_path / "deltoid.points")
    assert [m.name for m in single] == ["deltoid"] and none == []
    with pytest.raises(MuscleBenchError, match="no such path"):
        read_library(tmp_path / "nowhere")


def test_writer_rejects_bad_muscles_and_writes_nothing(tmp_path):
    rng = np.random.default_rng(2)
    good = _muscle(rng, "a")
    bad = _muscle(rng, "b")
    bad.planes[1].centroid = np.array([0.0, np.nan, 0.0])
    with pytest.raises(MuscleBenchError, match="plane 1: expected finite centroid"):
        write_library(tmp_path / "lib", [good, bad])
    assert not (tmp_path / "lib").exists()
    with pytest.raises(MuscleBenchError, match="file name"):
        write_library(tmp_path, [_muscle(rng, "a/b")])
    with pytest.raises(MuscleBenchError, match="twice"):
        write_library(tmp_path, [_muscle(rng, "a"), _muscle(rng, "A")])
    with pytest.raises(MuscleBenchError, match="tendon"):
        good.planes[0].tendon = 2.0
        write_points(tmp_path / "a.points", good)
    with pytest.raises(MuscleBenchError, match="at least 1 plane"):
        write_points(tmp_path / "e.points", PointsMuscle("e", []))
    assert not (tmp_path / "a.points").exists()


def test_write_replaces_existing_file_atomically(tmp_path):
    path = tmp_path / "m.points"
    path.write_text("old content")
    write_points(path, parse_points(VALID))
    assert read_points(path).planes[0].tendon == 0.25
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.points"]


def _parse_or_format_error(text: str) -> None:
    try:
        muscle = parse_points(text)
    except FormatError as exc:
        assert exc.line is not None and exc.line >= 1
        return
    for plane in muscle.planes:
        assert plane.points.shape[1] == 3 and len(plane.points) >= 3
        assert np.all(np.isfinite(plane.points)) and 0.0 <= plane.tendon <= 1.0


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=400))
def test_fuzz_random_bytes_only_format_error(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("fuzz") / "f.points"
    path.write_bytes(data)
    try:
        read_points(path)
    except FormatError:
        pass


_TOKENS = VALID.split()
_JUNK = st.sampled_from(
    [
        "nan",
        "inf",
        "-1",
        "1e999",
        "x",
        "points",
        "offset",
        "tendon",
        "numplanes",
        "0",
        "3",
        "",
        "\r\n",
        "١",
        "1_0",
        "+5",
        ".5",
        "5.",
        "9" * 30,
    ]
)


@settings(max_examples=400, deadline=None)
@given(
    st.lists(
        st.tuples(st.sampled_from(["drop", "insert", "replace", "newline"]), st.integers(0, len(_TOKENS) - 1), _JUNK),
        min_size=1,
        max_size=5,
    )
)
@pytest.mark.slow
def test_fuzz_mutated_valid_file_only_format_error(edits):
    tokens = list(_TOKENS)
    for action, index, junk in edits:
        index = min(index, len(tokens) - 1) if tokens else 0
        if action == "drop" and tokens:
            del tokens[index]
        elif action == "insert":
            tokens.insert(index, junk)
        elif action == "replace" and tokens:
            tokens[index] = junk
        elif tokens:
            tokens[index] += "\n"
    _parse_or_format_error(" ".join(tokens))


def test_study_points_are_saved_under_the_lock_and_refused_read_only(small_phantom_copy):
    import dataclasses

    from pipeline.io.lock import lock_holder
    from pipeline.io.points import read_points, save_study_points
    from pipeline.model.synthetic_library import make_synthetic_library

    muscle = make_synthetic_library(1, seed=3)[0]
    path = save_study_points(small_phantom_copy, muscle)
    assert path == small_phantom_copy.points_dir / f"{muscle.name}.points"
    assert len(read_points(path).planes) == len(muscle.planes)
    assert lock_holder(small_phantom_copy.root) is None
    frozen = dataclasses.replace(small_phantom_copy, read_only="another window edits it")
    path.unlink()
    with pytest.raises(MuscleBenchError, match="read-only"):
        save_study_points(frozen, muscle)
    assert not path.exists()

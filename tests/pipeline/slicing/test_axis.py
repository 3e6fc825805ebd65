from pathlib import Path

import numpy as np
import pytest
import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.slicing.axis import principal_axis

REAL_MESHES = Path(__file__).resolve().parents[3] / ".." / "shared" / "data" / "real-meshes"


def _triangles(mesh: pv.PolyData) -> tuple[np.ndarray, np.ndarray]:
    mesh = mesh.triangulate()
    return np.asarray(mesh.points, float), np.asarray(mesh.regular_faces)


def _split_where(points, faces, keep) -> tuple[np.ndarray, np.ndarray]:
    """Split the triangles ``keep`` selects into three at their centroids: the surface stays, its meshing is denser."""
    chosen = faces[keep]
    mids = points[chosen].mean(axis=1)
    ids = len(points) + np.arange(len(chosen))
    a, b, c = chosen.T
    new = np.concatenate([np.c_[a, b, ids], np.c_[b, c, ids], np.c_[c, a, ids]])
    return np.vstack([points, mids]), np.vstack([faces[~keep], new])


def _rotation(deg_z: float, deg_y: float) -> np.ndarray:
    z, y = np.radians(deg_z), np.radians(deg_y)
    rz = np.array([[np.cos(z), -np.sin(z), 0], [np.sin(z), np.cos(z), 0], [0, 0, 1]])
    ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
    return ry @ rz


def test_a_turned_box_has_its_long_side_as_axis():
    points, faces = _triangles(pv.Box((-20, 20, -2, 2, -1, 1), level=3))
    turn = _rotation(30.0, 20.0)
    shift = np.array([5.0, -3.0, 12.0])
    axis = principal_axis(points @ turn.T + shift, faces)
    assert abs(axis.direction @ (turn @ [1.0, 0.0, 0.0])) == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(axis.centre, shift, atol=1e-9)
    assert axis.extent == pytest.approx(40.0)


def test_denser_meshing_on_one_end_moves_neither_centre_nor_axis():
    points, faces = _triangles(pv.Cylinder(direction=(1, 1, 0), radius=3.0, height=50.0, resolution=24, capping=True))
    before = principal_axis(points, faces)
    dense_points, dense_faces = points, faces
    for _ in range(3):
        dense_points, dense_faces = _split_where(
            dense_points, dense_faces, dense_points[dense_faces].mean(axis=1) @ [1, 1, 0] > 0
        )
    after = principal_axis(dense_points, dense_faces)
    np.testing.assert_allclose(after.centre, before.centre, atol=1e-9)
    assert abs(after.direction @ before.direction) > np.cos(np.radians(0.1))
    # the vertices' own mean is pulled towards the densely meshed end
    assert np.linalg.norm(dense_points.mean(axis=0) - before.centre) > 5.0


def test_toward_chooses_the_sign():
    points, faces = _triangles(pv.Box((-1, 1, -1, 1, -10, 10)))
    assert principal_axis(points, faces, toward=(0, 0, -1)).direction[2] == pytest.approx(-1.0)
    assert principal_axis(points, faces, toward=(0, 0, 1)).direction[2] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "points, faces, match",
    [
        ([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]], [[0, 1, 2]], "finite"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.zeros((0, 3), int), "triangles"),
        ([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], "area"),
    ],
)
def test_bad_meshes_are_bad_input(points, faces, match):
    with pytest.raises(MuscleBenchError, match=match):
        principal_axis(points, faces)


def test_real_muscle_axis_ignores_uneven_meshing():
    path = REAL_MESHES / "VHF_Left_Muscle_Sartorius_smooth.stl"
    if not path.is_file():
        pytest.skip(f"the real muscle meshes are not in {REAL_MESHES.resolve()} (a user's clone)")
    points, faces = _triangles(pv.read(path))
    axis = principal_axis(points, faces, toward=(0, 0, -1))
    # the sartorius runs down the thigh: its long axis is mostly vertical and spans most of the mesh's height
    assert axis.direction[2] < -0.8
    assert axis.extent > 0.9 * np.ptp(points[:, 2])
    upper = points[faces].mean(axis=1)[:, 2] > axis.centre[2]
    dense = principal_axis(*_split_where(points, faces, upper), toward=(0, 0, -1))
    np.testing.assert_allclose(dense.centre, axis.centre, atol=1e-6)
    assert dense.direction @ axis.direction > np.cos(np.radians(0.5))

"""The model on real muscles (six Visible Human Female meshes, in
``shared/data/real-meshes`` beside the checkout): the rest solid holds each
source mesh's volume; on the rectus femoris, stretch and flexion keep it and
do not fold."""

import numpy as np
import pytest
import pyvista as pv
from scipy.spatial.transform import Rotation

from app.bench.model import find_real_meshes
from pipeline.model.measures import pose_mesh, self_intersecting_faces
from pipeline.model.pose import pose
from pipeline.model.wireframe import build_wireframe
from pipeline.slicing.auto import auto_slice

MESH = "VHF_Left_Muscle_RectusFemoris_smooth.stl"
MESHES = [
    f"VHF_Left_Muscle_{name}_smooth.stl"
    for name in (
        "BicepsFemorisLong",
        "GastrocnemiusMedial",
        "GluteusMaximus",
        "RectusFemoris",
        "Sartorius",
        "Semitendinosus",
    )
]


def _folder(names):
    folder = find_real_meshes()
    missing = [n for n in names if folder is None or not (folder / n).is_file()]
    if missing:
        pytest.skip(f"no {', '.join(missing)} in shared/data/real-meshes beside or above the checkout")
    return folder


def _sliced(path):
    """The mesh and its model, sliced as ``musclebench slice MESH OUT --planes 20 --axis z`` does."""
    source = pv.read(path).triangulate().clean()
    muscle = auto_slice(source, 20, axis=(0.0, 0.0, 1.0)).to_muscle(path.stem)
    return source, build_wireframe(muscle, lat=40, long=40)


@pytest.fixture(scope="module")
def real():
    source, wf = _sliced(_folder([MESH]) / MESH)
    return abs(source.volume), wf


@pytest.mark.slow
def test_rest_models_hold_their_source_meshes_volume():
    """Sliced with 20 planes, at 40 x 40, the rest surface (the end caps
    included) holds each of the six meshes' volume within 0.5%."""
    folder = _folder(MESHES)
    errors = {}
    for name in MESHES:
        source, wf = _sliced(folder / name)
        rest = abs(pose_mesh(pose(wf, wf.origin, wf.insertion)).volume)
        errors[name] = 100.0 * (rest / abs(source.volume) - 1.0)
    assert max(abs(e) for e in errors.values()) < 0.5, errors


@pytest.mark.slow
def test_real_muscle_keeps_its_volume_and_does_not_fold(real):
    source_volume, wf = real
    rest = abs(pose_mesh(pose(wf, wf.origin, wf.insertion)).volume)
    line = wf.insertion - wf.origin
    axis = np.cross(line, [1.0, 0.0, 0.0])
    axis /= np.linalg.norm(axis)
    poses = [pose(wf, wf.origin, wf.origin + f * line) for f in (0.6, 1.4)]
    for pivot in (wf.origin + 0.1 * line, wf.insertion - 0.1 * line):
        r = Rotation.from_rotvec(np.radians(120) * axis).as_matrix()
        poses.append(pose(wf, wf.origin, pivot + r @ (wf.insertion - pivot), insertion_rotation=r))
    for p in poses:
        mesh = pose_mesh(p)
        assert abs(mesh.volume) == pytest.approx(rest, rel=1e-3)
        assert self_intersecting_faces(mesh) == 0 and not p.warnings

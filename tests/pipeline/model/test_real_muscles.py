"""The model on a real muscle (Visible Human Female rectus femoris, in
``shared/data/real-meshes`` beside the checkout): the rest solid holds the
source mesh's volume, stretch and flexion keep it and do not fold."""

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


@pytest.fixture(scope="module")
def real():
    folder = find_real_meshes()
    if folder is None or not (folder / MESH).is_file():
        pytest.skip(f"no {MESH} in shared/data/real-meshes beside or above the checkout")
    source = pv.read(folder / MESH).triangulate().clean()
    muscle = auto_slice(source, 20, axis=(0.0, 0.0, 1.0)).to_muscle("rectus femoris")
    return abs(source.volume), build_wireframe(muscle, lat=40, long=40)


@pytest.mark.slow
def test_real_muscle_keeps_its_volume_and_does_not_fold(real):
    source_volume, wf = real
    rest = abs(pose_mesh(pose(wf, wf.origin, wf.insertion)).volume)
    assert rest == pytest.approx(source_volume, rel=0.005)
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

"""Default mode's exact bulge solve (per-slab cubics) and its slices on wide,
tilted muscles: they bulge in their own planes, and turn less rather than cross."""

import numpy as np
import pytest
import pyvista as pv
from scipy.spatial.transform import Rotation

from app.bench.model import find_real_meshes
from pipeline.model.bulge import slab_polynomials, slab_values, solve_bulge
from pipeline.model.measures import measure, pose_mesh, self_intersecting_faces
from pipeline.model.pose import pose, stack_wireframes
from pipeline.model.slabs import slab_volumes
from pipeline.model.synthetic_library import make_oblique_muscle, make_synthetic_library
from pipeline.model.wireframe import build_wireframe
from pipeline.slicing.auto import auto_slice


@pytest.fixture(scope="module")
def stack():
    muscles = [*make_synthetic_library(3, seed=7), make_oblique_muscle()]
    return stack_wireframes([build_wireframe(m, lat=18, long=15) for m in muscles])


def _random_pose(stack, seed):
    """Slices turned, moved and scaled at random, as ``c + F diag(1, f, f) p``."""
    rng = np.random.default_rng(seed)
    m, s = stack.tendon.shape
    turns = Rotation.from_rotvec(rng.normal(scale=0.3, size=(m * s, 3))).as_matrix().reshape(m, s, 3, 3)
    frames = turns @ stack.rest_frames
    centres = np.stack([w.centres for w in stack.wireframes]) - stack.origin[:, None]
    centres = centres + rng.normal(scale=0.5, size=centres.shape)
    factors = rng.uniform(0.6, 1.5, size=(m, s))
    placed = frames.copy()
    placed[..., 1:] *= factors[..., None, None]
    grid = np.swapaxes(placed @ stack.local, 1, 2) + np.swapaxes(centres, 1, 2)[..., None]
    normals = np.einsum("msij,msj->msi", turns, stack.rest_normals)
    return frames, centres, factors, np.ascontiguousarray(grid), normals


@pytest.mark.parametrize("seed", [0, 1])
def test_slab_polynomials_are_the_closed_surface_slabs(stack, seed):
    frames, centres, factors, grid, normals = _random_pose(stack, seed)
    direct = slab_volumes(grid, centres, normals, stack.cap_heights)
    from_rest_sums = slab_values(slab_polynomials(frames, centres, stack), factors)
    np.testing.assert_allclose(from_rest_sums, direct, rtol=0, atol=1e-10 * np.abs(direct).max())


def test_solve_bulge_finds_the_factor_that_keeps_the_volume(stack):
    frames, centres, factors, _, _ = _random_pose(stack, 2)
    coefficients = slab_polynomials(frames, centres, stack)
    shape = factors * (1.0 - stack.tendon)
    target = stack.rest_slab_volumes.sum(axis=1)
    x, error = solve_bulge(coefficients, factors, shape, target)
    kept = slab_values(coefficients, factors + x[:, None] * shape).sum(axis=1)
    np.testing.assert_allclose(kept, target, rtol=1e-12)
    assert np.all(error < 1e-12)
    assert np.all(np.abs(x) > 1e-3)  # the random pose did need a correction


def test_default_mode_keeps_the_volume_to_rounding():
    wf = build_wireframe(make_oblique_muscle(), lat=30, long=30)
    rest = measure(pose(wf, wf.origin, wf.insertion)).volume_mm3
    for f in (0.6, 0.85, 1.4):
        p = pose(wf, wf.origin, wf.origin + f * (wf.insertion - wf.origin))
        assert measure(p).volume_mm3 == pytest.approx(rest, rel=1e-11)
        assert abs(pose_mesh(p).volume) == pytest.approx(rest, rel=1e-9)


def test_tilted_slices_bulge_in_their_own_planes():
    """Slices 5 to 60 degrees off the line stay as flat as at rest when the
    muscle shortens and bulges."""
    wf = build_wireframe(make_oblique_muscle(), lat=30, long=30)
    p = pose(wf, wf.origin, wf.origin + 0.6 * (wf.insertion - wf.origin))
    assert p.scales[1:-1].min() > 1.2
    off = np.einsum("sli,si->sl", p.vertices - p.centres[:, None], p.slice_normals)
    np.testing.assert_allclose(off, wf.heights, atol=1e-9)
    in_plane = np.linalg.norm(p.vertices - p.centres[:, None] - off[..., None] * p.slice_normals[:, None], axis=2)
    np.testing.assert_allclose(in_plane, p.scales[:, None] * wf.radii, rtol=1e-9)


GLUTEUS = "VHF_Left_Muscle_GluteusMaximus_smooth.stl"


@pytest.mark.slow
def test_the_wide_gluteus_maximus_does_not_fold_when_stretched_and_warns_when_it_must():
    folder = find_real_meshes()
    if folder is None or not (folder / GLUTEUS).is_file():
        pytest.skip(f"no {GLUTEUS} in shared/data/real-meshes beside or above the checkout")
    source = pv.read(folder / GLUTEUS).triangulate().clean()
    wf = build_wireframe(auto_slice(source, 20, axis=(0.0, 0.0, 1.0)).to_muscle("gluteus maximus"), lat=40, long=40)
    line = wf.insertion - wf.origin
    for f in (0.6, 1.4):
        p = pose(wf, wf.origin, wf.origin + f * line)
        assert self_intersecting_faces(pose_mesh(p)) == 0 and not p.warnings, (f, p.warnings)
    axis = np.cross(line, np.eye(3)[np.argmin(np.abs(line))])
    axis /= np.linalg.norm(axis)
    for degrees in (60, 120):
        r = Rotation.from_rotvec(np.radians(degrees) * axis).as_matrix()
        pivot = wf.insertion - 0.1 * line
        p = pose(wf, wf.origin, pivot + r @ (wf.insertion - pivot), insertion_rotation=r)
        folds = self_intersecting_faces(pose_mesh(p))
        assert folds == 0 or any("gluteus maximus" in w and "cross inside" in w for w in p.warnings)

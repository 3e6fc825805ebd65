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


def _padded(grid):
    """The grid padded by hand: end slices repeated, vertices wrapped."""
    ext = np.concatenate([grid[:, :, :1], grid, grid[:, :, -1:]], axis=2)
    return np.concatenate([ext[..., -1:], ext, ext[..., :1]], axis=3)


def test_compiled_placement_and_normals_are_the_formulas(stack):
    from pipeline.model import kernels

    frames, centres, factors, grid, _ = _random_pose(stack, 3)
    m, s, _, n_lat = stack.local.shape
    ext, world, normal = np.empty((m, 3, s + 2, n_lat + 2)), np.empty((m, 3, s, n_lat)), np.empty((m, 3, s, n_lat))
    origins = np.array([[1.0, -2.0, 3.0]] * m)
    kernels.place_default(frames, factors, centres, stack.local, ext)
    kernels.pad(ext, world, origins)
    kernels.normals(ext, normal)
    expected = _padded(grid)
    np.testing.assert_allclose(ext, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(world, grid + origins[:, :, None, None], rtol=0, atol=1e-12)
    d1 = expected[:, :, 2:, 2:] - expected[:, :, :-2, :-2]
    d2 = expected[:, :, :-2, 2:] - expected[:, :, 2:, :-2]
    cross = np.cross(d2, d1, axis=1)
    np.testing.assert_allclose(normal, cross / np.linalg.norm(cross, axis=1, keepdims=True), rtol=0, atol=1e-12)


def test_compiled_line_of_action_is_linear_interpolation_along_the_arc():
    from pipeline.model.line_of_action import _along, _arc_table

    rng = np.random.default_rng(4)
    curve = np.cumsum(rng.normal(size=(3, 25, 3)), axis=1)
    arc = _arc_table(curve)
    steps = np.linalg.norm(np.diff(curve, axis=1), axis=2)
    np.testing.assert_allclose(arc[:, 1:], np.cumsum(steps, axis=1), rtol=1e-14)
    targets = np.sort(rng.uniform(-1.0, arc[:, -1:] + 1.0, size=(3, 9)), axis=1)
    points = _along(curve, arc, targets)
    for k in range(3):
        for c in range(3):
            np.testing.assert_allclose(points[k, :, c], np.interp(targets[k], arc[k], curve[k, :, c]), atol=1e-12)


def test_crossing_depth_is_how_far_slices_reach_past_their_neighbours_planes(stack):
    from pipeline.model.crossing import _crossing

    frames, centres, factors, grid, normals = _random_pose(stack, 5)
    depth = _crossing(frames, centres, normals, factors, stack)
    rel = np.moveaxis(grid, 1, -1)
    ahead = np.einsum("msli,msi->msl", rel[:, 1:] - centres[:, :-1, None], normals[:, :-1]).min(axis=2)
    behind = np.einsum("msli,msi->msl", rel[:, :-1] - centres[:, 1:, None], normals[:, 1:]).max(axis=2)
    checked = np.isfinite(depth)
    assert checked.any() and (np.maximum(-ahead, behind)[checked] >= 0).any()
    np.testing.assert_allclose(depth[checked], np.maximum(-ahead, behind)[checked], atol=1e-9)
    # pairs skipped by the bound are apart
    assert np.all(np.maximum(-ahead, behind)[~checked] < 0)


def test_a_muscle_poses_the_same_alone_as_in_a_stack():
    """Stacking is only a speed-up: each muscle's pose, scales and slab
    volumes do not depend on the muscles posed with it."""
    from pipeline.model.pose import pose_stack

    wfs = [build_wireframe(m, lat=16, long=14) for m in make_synthetic_library(5, seed=3)]
    both = stack_wireframes(wfs)
    rotation = Rotation.from_rotvec([0.0, 0.0, 0.6]).as_matrix()
    origins = np.array([w.origin for w in wfs])
    insertions = np.array([w.origin + rotation @ (0.8 * (w.insertion - w.origin)) for w in wfs])
    turns = [rotation if k % 2 else None for k in range(5)]
    together = pose_stack(both, origins, insertions, insertion_rotations=turns)
    assert not any(together.warnings)
    for k, wf in enumerate(wfs):
        alone = pose_stack(
            stack_wireframes([wf]), origins[k : k + 1], insertions[k : k + 1], insertion_rotations=[turns[k]]
        )
        np.testing.assert_allclose(alone.grid[0], together.grid[k], rtol=0, atol=1e-9)
        np.testing.assert_allclose(alone.normal_grid[0], together.normal_grid[k], rtol=0, atol=1e-9)
        np.testing.assert_allclose(alone.slab_volumes[0], together.slab_volumes[k], rtol=1e-12)
        np.testing.assert_allclose(alone.scales[0], together.scales[k], rtol=1e-12)


def test_compiled_rotations_are_scipys_and_rodrigues():
    from pipeline.model import kernels
    from pipeline.model.rotations import _rodrigues, _rotate

    turns = Rotation.from_rotvec([[np.pi - 1e-9, 0.0, 0.0], [1e-5, 2e-5, 0.0], [0.0, 0.0, 0.0], [0.3, -2.0, 1.0]])
    matrices = np.concatenate([turns.as_matrix(), Rotation.random(50, random_state=1).as_matrix()])
    np.testing.assert_allclose(
        kernels.rotation_vectors(matrices), Rotation.from_matrix(matrices).as_rotvec(), rtol=0, atol=1e-12
    )
    rng = np.random.default_rng(2)
    fractions, rotvecs = rng.uniform(0.0, 1.0, (4, 6)), rng.normal(size=(4, 3))
    fractions[0] = 0.0
    vectors, after = rng.normal(size=(4, 6, 3)), Rotation.random(4, random_state=3).as_matrix()
    np.testing.assert_allclose(
        kernels.rotate_shared(fractions, rotvecs, vectors),
        _rotate(fractions[..., None] * rotvecs[:, None], vectors),
        atol=1e-14,
    )
    np.testing.assert_allclose(
        kernels.shared_rotations(fractions, rotvecs, after),
        _rodrigues(fractions[..., None] * rotvecs[:, None]) @ after[:, None],
        atol=1e-14,
    )

"""The skeleton's compiled loops against the numpy formulations they replace:
:func:`pipeline.skeleton.wrap.wrap_depth` and the per-pass push towards the
slices' centres."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.errors import MuscleBenchError
from pipeline.skeleton import kernels
from pipeline.skeleton.posing import (
    PUSH_FACING,
    PUSH_PASSES,
    PUSH_REACH,
    PUSH_TOL_MM,
    SkeletonRig,
    push_out_of_wraps,
)
from pipeline.skeleton.wrap import KINDS, MAX_WRAP_DEPTH_MM, WrapObject, kernel_dimensions, wrap_depth

WRAPS = {
    "sphere": {"radius": 20.0},
    "cylinder": {"radius": 10.0, "length": 60.0},
    "ellipsoid": {"radii": np.array([30.0, 20.0, 12.0])},
    "torus": {"inner_radius": 6.0, "outer_radius": 25.0},
}
#: Each one's local bounding box's half sizes, a little enlarged (mm).
BOXES = {
    "sphere": 1.3 * np.array([20.0, 20.0, 20.0]),
    "cylinder": 1.3 * np.array([10.0, 10.0, 30.0]),
    "ellipsoid": 1.3 * np.array([30.0, 20.0, 12.0]),
    "torus": 1.3 * np.array([31.0, 31.0, 6.0]),
}


def placed(rng):
    t = np.eye(4)
    t[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    t[:3, 3] = rng.uniform(-100.0, 100.0, 3)
    return t


def in_ground(local, ground):
    return local @ ground[:3, :3].T + ground[:3, 3]


def compiled(points, wrap, ground):
    return kernels.depth_normal(np.ascontiguousarray(points, dtype=float), *kernel_dimensions(wrap), ground)


def reference_push(vertices, wraps, centres):
    """The centre-directed push in numpy, every still pressed vertex of a
    pass moved at once."""
    out = np.array(vertices, float)
    deepest = 0.0
    for wrap, ground in wraps:
        held = wrap_depth(centres, wrap, ground)[0] > MAX_WRAP_DEPTH_MM
        depth = wrap_depth(out, wrap, ground)[0]
        depth[held] = 0.0
        pressed = np.flatnonzero(depth > 0.0)
        if not pressed.size:
            continue
        deepest = max(deepest, float(depth.max()))
        points = out[pressed]
        offset = points - centres[pressed]
        room = PUSH_REACH * np.linalg.norm(offset, axis=1)
        inward = -offset / np.maximum(room / PUSH_REACH, 1e-12)[:, None]
        active = np.arange(len(points))
        for _ in range(PUSH_PASSES):
            depth, normal = wrap_depth(points[active], wrap, ground)
            keep = (depth > PUSH_TOL_MM) & (room[active] > 1e-9)
            active, depth, normal = active[keep], depth[keep], normal[keep]
            if not active.size:
                break
            facing = np.maximum(np.sum(inward[active] * normal, axis=1), PUSH_FACING)
            move = np.minimum(depth / facing, room[active])
            room[active] -= move
            points[active] += move[:, None] * inward[active]
        out[pressed] = points
    return out, deepest


def test_the_kind_codes_are_the_indices_in_kinds():
    codes = {
        "cylinder": kernels.CYLINDER,
        "sphere": kernels.SPHERE,
        "ellipsoid": kernels.ELLIPSOID,
        "torus": kernels.TORUS,
    }
    for kind, dims in WRAPS.items():
        assert kernel_dimensions(WrapObject("w", kind, "b", np.eye(4), dims))[0] == KINDS.index(kind) == codes[kind]
    assert kernel_dimensions(WrapObject("e", "ellipsoid", "b", np.eye(4), WRAPS["ellipsoid"]))[1:] == (30, 20, 12)


@pytest.mark.parametrize("kind", KINDS)
def test_compiled_depth_and_normal_are_wrap_depth_inside_and_outside(kind):
    rng = np.random.default_rng(KINDS.index(kind))
    wrap = WrapObject("w", kind, "b", np.eye(4), WRAPS[kind])
    for _ in range(3):
        ground = placed(rng)
        points = in_ground(rng.uniform(-BOXES[kind], BOXES[kind], (400, 3)), ground)
        depth, normal = compiled(points, wrap, ground)
        expected_depth, expected_normal = wrap_depth(points, wrap, ground)
        assert 50 < np.count_nonzero(expected_depth) < 350
        np.testing.assert_allclose(depth, expected_depth, rtol=0, atol=1e-12)
        np.testing.assert_allclose(normal, expected_normal, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, atol=1e-12)
        assert kernels.deepest(points, *kernel_dimensions(wrap), ground) == pytest.approx(
            expected_depth.max(), abs=1e-12
        )


def test_compiled_fallbacks_are_wrap_depth_s():
    # at the centre, on the axis (a radial vector or the gradient vanishes), on the torus' circle
    ground = np.eye(4)
    turned = placed(np.random.default_rng(7))
    cases = {
        "sphere": ([[0.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]], [20.0]),
        "cylinder": ([[0.0, 0.0, 5.0], [0.0, 0.0, -5.0], [0.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]] * 3, [10.0] * 3),
        "ellipsoid": ([[0.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]], [12.0]),
        "torus": (
            [[0.0, 0.0, 3.0], [25.0, 0.0, 0.0]],
            [[-25.0 / np.hypot(25.0, 3.0), 0.0, 3.0 / np.hypot(25.0, 3.0)], [0.0, 0.0, 1.0]],
            [0.0, 6.0],
        ),
    }
    for kind, (points, normals, depths) in cases.items():
        wrap = WrapObject("w", kind, "b", np.eye(4), WRAPS[kind])
        depth, normal = compiled(points, wrap, ground)
        np.testing.assert_allclose(normal, wrap_depth(points, wrap, ground)[1], rtol=0, atol=0)
        np.testing.assert_allclose(normal, normals, atol=1e-12)
        np.testing.assert_allclose(depth, depths, atol=1e-12)
        # the same points with the object turned and moved
        depth, normal = compiled(in_ground(np.array(points), turned), wrap, turned)
        expected_depth, expected_normal = wrap_depth(in_ground(np.array(points), turned), wrap, turned)
        np.testing.assert_allclose(depth, expected_depth, rtol=0, atol=1e-12)
        np.testing.assert_allclose(normal, expected_normal, rtol=0, atol=1e-12)
    # a short cylinder: points nearer a cap than the side, on the plane z == 0 (normal +z) or below it
    short = WrapObject("c", "cylinder", "b", np.eye(4), {"radius": 10.0, "length": 4.0})
    points = [[1.0, 0.0, 0.0], [0.0, 2.0, -0.5], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    depth, normal = compiled(points, short, ground)
    np.testing.assert_allclose(normal, wrap_depth(points, short, ground)[1], rtol=0, atol=0)
    np.testing.assert_allclose(normal, [[0, 0, 1], [0, 0, -1], [0, 0, 1], [0, 0, 1]], atol=0)
    np.testing.assert_allclose(depth, [2.0, 1.5, 2.0, 1.0], atol=1e-12)


def scattered(kind, rng, count=1000):
    """Wrap objects placed at random with slices' centres about their
    surfaces (some deep inside) and vertices a few mm around them."""
    wrap = WrapObject("w", kind, "b", np.eye(4), WRAPS[kind])
    ground = placed(rng)
    centres = in_ground(rng.uniform(-BOXES[kind], BOXES[kind], (count, 3)), ground)
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    vertices = centres + rng.uniform(0.5, 12.0, (count, 1)) * direction
    return wrap, ground, centres, vertices


@pytest.mark.parametrize("kind", KINDS)
def test_the_compiled_push_is_the_per_pass_numpy_push(kind):
    rng = np.random.default_rng(10 + KINDS.index(kind))
    wrap, ground, centres, vertices = scattered(kind, rng)
    moved, deepest = push_out_of_wraps(vertices, [(wrap, ground)], centres)
    expected, expected_deepest = reference_push(vertices, [(wrap, ground)], centres)
    np.testing.assert_allclose(moved, expected, rtol=0, atol=1e-9)
    assert deepest == pytest.approx(expected_deepest, abs=1e-9)
    # the comparison means something: many vertices pressed and moved (those deeper than the tolerance), most out
    held = wrap_depth(centres, wrap, ground)[0] > MAX_WRAP_DEPTH_MM
    pressed = (wrap_depth(vertices, wrap, ground)[0] > PUSH_TOL_MM) & ~held
    shift = np.linalg.norm(moved - vertices, axis=1)
    assert pressed.sum() > 50 and np.all(shift[pressed] > 0) and np.all(shift[~pressed] == 0)
    assert np.median(wrap_depth(moved[pressed], wrap, ground)[0]) <= PUSH_TOL_MM
    assert deepest > 1.0
    # held vertices stay, inside or not
    assert np.count_nonzero(held & (wrap_depth(vertices, wrap, ground)[0] > 0)) > 10
    np.testing.assert_array_equal(moved[held], vertices[held])


def test_the_compiled_push_through_several_wraps_in_turn():
    rng = np.random.default_rng(20)
    wrap, ground, centres, vertices = scattered("cylinder", rng)
    sphere = WrapObject("s", "sphere", "b", np.eye(4), WRAPS["sphere"])
    near = np.eye(4)
    near[:3, 3] = ground[:3, 3] + ground[:3, 2] * 25.0
    wraps = [(wrap, ground), (sphere, near)]
    moved, deepest = push_out_of_wraps(vertices, wraps, centres)
    expected, expected_deepest = reference_push(vertices, wraps, centres)
    np.testing.assert_allclose(moved, expected, rtol=0, atol=1e-9)
    assert deepest == pytest.approx(expected_deepest, abs=1e-9)
    # the second object presses too, and the input is left as it was
    assert np.abs(expected - reference_push(vertices, wraps[:1], centres)[0]).max() > 0.1
    assert not np.shares_memory(moved, vertices)
    assert np.any(np.linalg.norm(moved - vertices, axis=1) > 1.0)


def test_no_wraps_and_no_vertices_push_nothing():
    vertices = np.arange(12.0).reshape(4, 3)
    moved, deepest = push_out_of_wraps(vertices, [], vertices + 1.0)
    np.testing.assert_array_equal(moved, vertices)
    assert deepest == 0.0
    sphere = WrapObject("s", "sphere", "b", np.eye(4), WRAPS["sphere"])
    moved, deepest = push_out_of_wraps(np.zeros((0, 3)), [(sphere, np.eye(4))], np.zeros((0, 3)))
    assert moved.shape == (0, 3) and deepest == 0.0


def test_centres_that_are_not_one_per_vertex_are_refused():
    sphere = WrapObject("s", "sphere", "b", np.eye(4), WRAPS["sphere"])
    with pytest.raises(MuscleBenchError, match=r"\(4, 3\) and \(3, 3\)"):
        push_out_of_wraps(np.zeros((4, 3)), [(sphere, np.eye(4))], np.zeros((3, 3)))
    with pytest.raises(MuscleBenchError, match="expected"):
        push_out_of_wraps(np.zeros((4, 2)), [(sphere, np.eye(4))], np.zeros((4, 2)))


def test_the_rig_s_depths_are_wrap_depth_s():
    class Rig:
        attachments = (0, 1)

        def _wraps(self, skeleton):
            return skeleton

    rng = np.random.default_rng(30)
    per_muscle = [[], []]
    for kind in KINDS:
        wrap, ground, _, _ = scattered(kind, rng)
        per_muscle[0].append((wrap, ground))
    # two muscles' grids (3, S, L) about the cylinder; the second muscle has no wrap objects
    local = rng.uniform(-BOXES["cylinder"], BOXES["cylinder"], (8, 10, 3))
    grid = np.stack([np.moveaxis(in_ground(local, per_muscle[0][0][1]), -1, 0)] * 2)
    depth = SkeletonRig._depths(Rig(), grid, per_muscle)
    vertices = np.moveaxis(grid[0], 0, -1).reshape(-1, 3)
    expected = max(wrap_depth(vertices, w, g)[0].max() for w, g in per_muscle[0])
    assert expected > 0
    np.testing.assert_allclose(depth, [expected, 0.0], rtol=0, atol=1e-12)

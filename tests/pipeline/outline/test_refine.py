"""Refinement operations: each returns a new outline; bad input raises and changes nothing."""

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.outline import refine
from pipeline.outline.raster import outline_from_mask, rasterize

SHAPE = (40, 60)


def _two_blobs():
    m = np.zeros(SHAPE, bool)
    m[10:30, 5:25] = True
    m[10:30, 25:45] = True  # two squares touching along x = 24.5
    m[2:4, 50:52] = True  # an island
    return outline_from_mask(m)


def test_cut_keeps_seed_side():
    o = _two_blobs()
    cut = refine.cut_outline(o, [(25, 5), (25, 35)], (10, 20))
    mask = rasterize(cut, SHAPE)
    assert mask[20, 10] and not mask[20, 30] and not mask[3, 51]
    assert 400 <= mask.sum() <= 420
    with pytest.raises(MuscleBenchError, match="does not divide"):
        refine.cut_outline(o, [(0, 0), (3, 0)], (10, 20))


def test_lassos_islands_holes():
    o = _two_blobs()
    square = [(30, 15), (36, 15), (36, 21), (30, 21)]
    sub = refine.subtract_lasso(o, square)
    assert rasterize(sub, SHAPE).sum() == rasterize(o, SHAPE).sum() - 36
    assert rasterize(refine.fill_holes(sub), SHAPE).sum() == rasterize(o, SHAPE).sum()
    assert rasterize(refine.erase_islands(o), SHAPE).sum() == 800
    added = refine.add_lasso(o, [(50, 30), (56, 30), (56, 36), (50, 36)])
    assert rasterize(added, SHAPE).sum() == rasterize(o, SHAPE).sum() + 36
    with pytest.raises(MuscleBenchError, match="crosses itself"):
        refine.add_lasso(o, [(0, 0), (10, 10), (10, 0), (0, 10)])


@pytest.mark.slow
def test_vertices_smooth_simplify():
    o = _two_blobs()
    ref = refine.nearest_vertex(o, (45, 30))
    moved = refine.move_vertex(o, ref, (50, 35))
    assert rasterize(moved, SHAPE).sum() > rasterize(o, SHAPE).sum()
    deleted = refine.delete_vertex(o, ref)
    assert len(deleted.regions[ref.region].outer) == len(o.regions[ref.region].outer) - 1
    inserted = refine.insert_vertex(o, ref, (46, 31))
    assert len(inserted.regions[ref.region].outer) == len(o.regions[ref.region].outer) + 1
    simple = refine.simplify_outline(o, tolerance_px=1.0)
    assert simple.n_points <= o.n_points
    smooth = refine.smooth_outline(o, radius_px=2.0)
    assert abs(rasterize(smooth, SHAPE).sum() - 800) < 40


def test_tendon_by_lightness_and_lasso():
    o = _two_blobs()
    image = np.full((*SHAPE, 3), 60, np.uint8)
    image[10:30, 5:10] = 220
    t = refine.mark_tendon_lightness(o, image, min_lightness=50, smooth_px=0)
    assert abs(t.tendon_area_px - 100) < 5
    t2 = refine.mark_tendon_lasso(o, [(30, 10), (40, 10), (40, 20), (30, 20)])
    assert t2.tendon_area_px == pytest.approx(100, abs=3)


def test_brush_paints_and_erases_a_thick_stroke():
    o = _two_blobs()
    before = rasterize(o, SHAPE)
    # a horizontal stroke of radius 2 from x = 45 to 55 on row 20: right of the squares
    painted = refine.paint_stroke(o, [(45, 20), (55, 20)], 2.0, SHAPE)
    mask = rasterize(painted, SHAPE)
    yy, xx = np.mgrid[: SHAPE[0], : SHAPE[1]]
    dist = np.hypot(np.maximum(np.maximum(45 - xx, xx - 55), 0), yy - 20)
    assert np.array_equal(mask, before | (dist <= 2.0))
    assert painted.status == "edited"
    erased = refine.paint_stroke(o, [(15, 15), (15, 25)], 1.0, SHAPE, erase=True)
    rubbed = np.hypot(xx - 15, np.maximum(np.maximum(15 - yy, yy - 25), 0)) <= 1.0
    assert np.array_equal(rasterize(erased, SHAPE), before & ~rubbed)
    assert rubbed.sum() == 3 * 11 + 2  # a 3 px wide band and its two round caps
    disk = refine.paint_stroke(refine.SliceOutline(regions=[]), [(58, 38)], 3.0, SHAPE)  # clipped at the corner
    assert np.array_equal(rasterize(disk, SHAPE), np.hypot(xx - 58, yy - 38) <= 3.0)
    with pytest.raises(MuscleBenchError, match="outside"):
        refine.paint_stroke(o, [(100, 100), (120, 100)], 2.0, SHAPE)
    with pytest.raises(MuscleBenchError, match="radius"):
        refine.paint_stroke(o, [(10, 10)], 0.0, SHAPE)
    with pytest.raises(MuscleBenchError, match="empty"):
        refine.paint_stroke(refine.erase_islands(o), [(5, 20), (45, 20)], 30.0, SHAPE, erase=True)


def test_brush_keeps_the_tendon_inside_the_outline():
    o = refine.mark_tendon_lasso(_two_blobs(), [(30, 10), (40, 10), (40, 20), (30, 20)])
    erased = refine.paint_stroke(o, [(35, 5), (35, 35)], 2.0, SHAPE, erase=True)
    assert erased.tendon_area_px == pytest.approx(100 - 5 * 10, abs=1)  # a 5 px wide band through the 10 x 10 tendon
    assert rasterize(erased, SHAPE).sum() == rasterize(o, SHAPE).sum() - 5 * 20


def test_registered_refinements_apply_with_their_option():
    mask = np.zeros((40, 40), bool)
    mask[5:25, 5:25] = True
    mask[30:33, 30:33] = True  # an island
    outline = outline_from_mask(mask)
    assert refine.REFINEMENTS.names() == ("erase_islands", "fill_holes", "smooth", "simplify")
    kept = refine.REFINEMENTS["erase_islands"](outline)
    assert rasterize(kept, (40, 40)).sum() == 400
    smooth = refine.REFINEMENTS["smooth"]
    assert smooth.option is not None and smooth.option.name == "radius_px"
    smoothed = smooth(kept, 3.0)
    direct = refine.smooth_outline(kept, radius_px=3.0)
    assert all(np.array_equal(a.outer, b.outer) for a, b in zip(smoothed.regions, direct.regions))
    # the square's corners are rounded off: fewer pixels, none outside the square
    area = rasterize(smoothed, (40, 40))
    assert 360 < area.sum() < 400 and not (area & ~mask).any()
    with pytest.raises(MuscleBenchError, match="refinement must be one of erase_islands"):
        refine.REFINEMENTS["blur"]

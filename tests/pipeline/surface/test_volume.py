"""Mask stacks to cropped volumes: checks, cropping, shape-based interpolation."""

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.surface.caps import EndTaper, cap_field, closing_point, end_taper, end_tapers, section_gauge, taper_slope
from pipeline.surface.extract import SurfaceParams, extract_surface
from pipeline.surface.fields import interpolate_slices, refine_slice_fields, sub_slices
from pipeline.surface.volume import VolumeParams, check_mask_stack, crop_mask_stack

AFFINE = np.array([[0.5, 0, 0, 10.0], [0, 0.5, 0, -4.0], [0, 0, -4.0, 30.0], [0, 0, 0, 1]])


def world_of_voxels(mask, affine):
    k, r, c = np.nonzero(mask)
    return (np.column_stack([c, r, k, np.ones_like(k)]) @ affine.T)[:, :3]


def cone(k=9, size=60):
    """A cone along k: radius 4 px on slice 1 growing by 2 px a slice."""
    rows, cols = np.mgrid[0:size, 0:size]
    radius = np.where((np.arange(k) >= 1) & (np.arange(k) <= k - 2), 2.0 + 2.0 * np.arange(k), 0.0)
    return ((rows - 30) ** 2 + (cols - 28) ** 2)[None] < radius[:, None, None] ** 2


def test_crop_keeps_world_positions_and_leaves_empty_faces():
    mask = cone()
    vol = crop_mask_stack(mask, AFFINE, params=VolumeParams(margin=3))
    before = world_of_voxels(mask, AFFINE)
    after = world_of_voxels(vol.mask, vol.affine)
    np.testing.assert_allclose(np.sort(before, axis=0), np.sort(after, axis=0))
    m = vol.mask
    assert not (m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any() or m[:, :, 0].any() or m[:, :, -1].any())
    # radius 16 px on slice 7: rows 15 to 45, 31 rows, plus 3 each side
    assert m.shape[1] == 31 + 6
    assert vol.voxel_volume_mm3 == pytest.approx(0.5 * 0.5 * 4.0)
    assert vol.warnings == ()


def test_muscle_on_the_border_is_padded_and_warned():
    mask = np.zeros((4, 20, 20), bool)
    mask[:, 0:6, 5:10] = True
    vol = crop_mask_stack(mask, AFFINE)
    assert not vol.mask[:, 0].any() and not vol.mask[0].any()
    assert vol.mask.sum() == mask.sum()
    assert len(vol.warnings) == 1 and "top row" in vol.warnings[0] and "first slice" in vol.warnings[0]
    np.testing.assert_allclose(
        np.sort(world_of_voxels(mask, AFFINE), axis=0), np.sort(world_of_voxels(vol.mask, vol.affine), axis=0)
    )


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda m: m, "no outlines"),
        (lambda m: m.__setitem__((3, slice(5, 9), slice(5, 9)), True) or m, "only slice 3"),
        (
            lambda m: (
                (
                    m.__setitem__((slice(2, 4), slice(5, 9), slice(5, 9)), True),
                    m.__setitem__((6, slice(5, 9), slice(5, 9)), True),
                )
                and m
            ),
            "slices 4, 5 have no outline",
        ),
        (
            lambda m: (
                (
                    m.__setitem__((2, slice(1, 4), slice(1, 4)), True),
                    m.__setitem__((3, slice(10, 14), slice(10, 14)), True),
                )
                and m
            ),
            "slices 2 and 3 do not overlap",
        ),
    ],
)
def test_bad_mask_stacks_are_rejected_with_the_slices_named(build, message):
    mask = build(np.zeros((8, 16, 16), bool))
    with pytest.raises(MuscleBenchError, match=message):
        check_mask_stack(mask)


def test_bad_params_and_affine():
    with pytest.raises(MuscleBenchError, match="odd"):
        VolumeParams(interpolation=2)
    with pytest.raises(MuscleBenchError, match="margin"):
        VolumeParams(margin=0)
    with pytest.raises(MuscleBenchError, match="singular"):
        crop_mask_stack(cone(), np.diag([1.0, 1.0, 0.0, 1.0]))
    with pytest.raises(MuscleBenchError, match="shape"):
        crop_mask_stack(np.zeros((4, 4)), AFFINE)


def test_shape_based_interpolation_morphs_the_cross_section():
    mask = cone()
    vol = crop_mask_stack(mask, AFFINE, params=VolumeParams(interpolation=3))
    base = crop_mask_stack(mask, AFFINE)
    assert vol.mask.shape[0] == (base.mask.shape[0] - 1) * 3 + 1
    np.testing.assert_array_equal(vol.mask[::3], base.mask)
    assert vol.affine[2, 2] == pytest.approx(-4.0 / 3.0)
    # fine slice 10 is original slice 2 1/3 (the crop starts at slice -1): radius 6 2/3 px
    k_fine = 3 * 3 + 1
    area = vol.mask[k_fine].sum()
    assert area == pytest.approx(np.pi * (6 + 2 / 3) ** 2, rel=0.06)
    # the end caps: the first outlined slice is repeated once outward, not morphed to nothing
    first = np.flatnonzero(vol.mask.reshape(vol.mask.shape[0], -1).any(axis=1))[0]
    np.testing.assert_array_equal(vol.mask[first], vol.mask[first + 1])
    assert vol.mask[first - 1].sum() == 0


def test_interpolation_factor_one_is_identity():
    mask = cone()
    fine, affine = interpolate_slices(mask, AFFINE, factor=1)
    np.testing.assert_array_equal(fine, mask)
    np.testing.assert_allclose(affine, AFFINE)


@pytest.mark.parametrize("end, exponent", [(0.5, 1.0), (0.3, 0.5), (0.8, 0.35)])
def test_end_taper_recovers_a_power_law_end_from_three_cross_sections(end, exponent):
    radii = tuple((end + i) ** exponent for i in range(3))
    found = end_taper(radii)
    assert found == pytest.approx((end, exponent), rel=1e-6)


def test_end_taper_declines_swelling_cut_off_and_unfittable_ends():
    assert end_taper((5.0, 4.0, 3.0)) is None  # swelling towards the end
    assert end_taper((5.0, 5.0, 6.0)) is None  # cut off: not shrinking
    # shrinking, but less and less inward: the belly's curve flattens the
    # third section (the three-point exponent is 0.12); the bluntest end the
    # model has, through the last two sections, closes 0.56 spacings out
    end, exponent = end_taper((23.66, 30.54, 32.93))
    assert exponent == 0.25
    assert (end / (end + 1.0)) ** 0.25 == pytest.approx(23.66 / 30.54, rel=1e-9)
    assert end == pytest.approx(0.563, abs=0.001)
    # hardly shrinking at all: even the bluntest end would close beyond the empty slice
    assert end_taper((10.0, 11.0, 11.4)) is None


def test_cap_field_puts_the_crossing_where_the_taper_closes():
    rows, cols = np.mgrid[0:81, 0:81]
    d = (20.0 - np.hypot(rows - 40, cols - 40)).astype(np.float32)  # a disc's signed distance, peak 20
    end, exponent = 0.6, 0.5
    cap = cap_field(d, taper=(end, exponent))
    assert cap.max() < 0
    # linear interpolation between the slices crosses at d / (d - F)
    crossing = d / (d - cap)
    assert crossing[40, 40] == pytest.approx(end, rel=1e-5)
    q = d[40, 50] / 20.0  # half-way to the rim
    assert crossing[40, 50] == pytest.approx(end * (1 - (1 - q) ** (1 / exponent)), rel=1e-5)
    # the dome: two thirds of a spacing at the thickest point
    dome = cap_field(d, taper=None)
    assert (d / (d - dome))[40, 40] == pytest.approx(2 / 3, rel=1e-5)


def disc(centre, radius, size=120):
    rows, cols = np.mgrid[0:size, 0:size]
    return (rows - centre[0]) ** 2 + (cols - centre[1]) ** 2 < radius**2


def test_closing_point_extends_the_centroid_track_to_zero_size():
    # the second section is the last one scaled by 1.4 about (60, 70)
    c, a = np.array([60.0, 70.0]), np.array([55.0, 60.0])
    last = disc(a, 14.0)
    second = disc(c + 1.4 * (a - c), 14.0 * 1.4)
    row, col = closing_point(last, second, 1.4)
    assert (row, col) == pytest.approx((60.0, 70.0), abs=0.3)
    # two nearly equal sections give a direction but no scale: the point
    # stays within the last section's equivalent radius of its centroid
    row, col = closing_point(last, disc(a + (0.0, -3.0), 14.0), 1.01)
    assert np.hypot(row - 55.0, col - 60.0) == pytest.approx(np.sqrt(last.sum() / np.pi), rel=1e-6)


def test_section_gauge_is_the_fraction_of_each_ray_inside():
    rows, cols = np.mgrid[0:121, 0:121]
    d = (30.0 - np.hypot(rows - 60, cols - 60)).astype(np.float32)  # a disc, 1 mm pixels
    gauge = section_gauge(d, (60.0, 60.0), pixel_mm=1.0)
    inside = d > 0
    np.testing.assert_allclose(gauge, 1.0 - d[inside] / 30.0, atol=1e-6)
    # an ellipse 40 x 20 px about its centre: rho / R(theta)
    ellipse = ((cols - 60) / 40.0) ** 2 + ((rows - 60) / 20.0) ** 2 < 1.0
    import cv2

    signed = cv2.distanceTransform(ellipse.view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    signed -= cv2.distanceTransform((~ellipse).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    gauge = section_gauge(signed, (60.0, 60.0), pixel_mm=1.0)
    r, c = np.nonzero(signed > 0)
    exact = np.sqrt(((c - 60) / 40.0) ** 2 + ((r - 60) / 20.0) ** 2)
    assert np.abs(gauge - exact).max() < 0.05
    assert gauge.max() < 1.0


def test_cap_field_shrinks_the_section_towards_its_closing_point():
    # a half disc against a wall at col 60, closing at the wall's midpoint
    rows, cols = np.mgrid[0:81, 0:101]
    half = (np.hypot(rows - 40, cols - 60) < 25) & (cols >= 60)
    import cv2

    d = cv2.distanceTransform(half.view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    d -= cv2.distanceTransform((~half).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    end, exponent = 0.6, 0.5
    cap = cap_field(d, taper=(end, exponent), centre=(40.0, 59.5), pixel_mm=1.0)
    crossing = d / (d - cap)
    # highest next to the wall (the centroid lies 10.6 px away from it) ...
    assert crossing[40, 61] > 0.95 * end
    # ... and at a pixel half-way along a ray, where the scale (1 - h/end)**p is one half
    assert crossing[40, 72] == pytest.approx(end * (1 - (12.5 / 25.0) ** (1 / exponent)), rel=0.05)
    assert cap.max() < 0


def test_taper_slope_of_a_disc_is_the_outline_speed_everywhere():
    rows, cols = np.mgrid[0:81, 0:81]
    d = (0.5 * (40.0 - np.hypot(rows - 40, cols - 40))).astype(np.float32)  # radius 20 mm at 0.5 mm pixels
    d[:, :3] = -1e6  # a filler the slope must not read
    taper = EndTaper(cap=0, last=1, end=0.5, exponent=0.7, centre=(40.0, 40.0))
    slope = taper_slope(d, taper, pixel_mm=0.5, valid_above=-1e3)
    # D = R - rho scaled towards the centre: the field grows by p R / end per spacing
    inner = np.hypot(rows - 40, cols - 40) < 30
    np.testing.assert_allclose(slope[inner], 0.7 * 20.0 / 0.5, rtol=0.01)
    assert np.isnan(slope[:, :4]).all() and not np.isnan(slope[:, 4:]).any()


def test_end_slopes_give_the_last_gap_its_tangent_at_the_end_slice():
    field = np.full((5, 3, 3), 2.0, np.float32)
    outlined = np.array([False, True, True, True, False])
    slopes = {1: np.full((3, 3), 1.5, np.float32), 3: np.full((3, 3), np.nan, np.float32)}
    slopes[3][1, 1] = -0.5
    fine = refine_slice_fields(field, factor=4, outlined=outlined, valid_above=-1e6, end_slopes=slopes)
    t = np.arange(1, 4) / 4.0
    hermite = t**3 - 2 * t**2 + t  # the Hermite basis of the first tangent
    np.testing.assert_allclose(fine[5:8, 0, 0], 2.0 + 1.5 * hermite, rtol=1e-6)
    # the other end: -0.5 per spacing inward at the pixel that has a slope
    np.testing.assert_allclose(fine[9:12, 1, 1][::-1], 2.0 - 0.5 * hermite, rtol=1e-6)
    np.testing.assert_allclose(fine[9:12, 0, 0], 2.0, rtol=1e-6)  # NaN slope: linear


def test_an_end_against_a_wall_closes_at_the_wall():
    # half cones against the plane col = 59.5, closing half a spacing out
    px = 0.5
    affine = np.array([[px, 0, 0, 0], [0, px, 0, 0], [0, 0, -4.0, 0], [0, 0, 0, 1.0]])
    k = np.arange(11)
    radius = 12.0 * np.sqrt(np.clip(np.minimum(k - 0.5, 9.5 - k), 0, None))
    rows, cols = np.mgrid[0:100, 0:100]
    mask = (((rows - 50) ** 2 + (cols - 60) ** 2)[None] < radius[:, None, None] ** 2) & (cols >= 60)[None]
    tapers = end_tapers(mask)
    assert sorted(tapers) == [(0, 1), (10, 9)]
    assert tapers[0, 1].centre == pytest.approx((50.0, 59.5), abs=0.3)
    points = np.asarray(extract_surface(crop_mask_stack(mask, affine)).mesh.points)
    kk = -points[:, 2] / 4.0
    cap = kk < 1.0
    x, y = points[cap, 0] / px, points[cap, 1] / px
    r = 12.0 * np.sqrt(np.clip(kk[cap] - 0.5, 0, None))
    error = np.maximum(np.hypot(x - 60, y - 50) - r, 59.5 - x) * px
    # shrunk towards the section's centroid instead, 0.49 mm
    assert np.abs(error).mean() < 0.25


def test_double_cone_closes_between_the_last_slices_with_its_volume():
    px, dz = 0.25, 2.0
    affine = np.array([[px, 0, 0, 0], [0, px, 0, 0], [0, 0, dz, 0], [0, 0, 0, 1.0]])
    k = np.arange(11)
    radius = 6.0 * np.clip(np.minimum(k - 0.5, 9.5 - k), 0, None)  # tips at k = 0.5 and 9.5
    rows, cols = np.mgrid[0:80, 0:80]
    mask = ((rows - 40) ** 2 + (cols - 40) ** 2)[None] < radius[:, None, None] ** 2
    exact = 2 * np.pi * (6 * 4.5 * px) ** 2 * (4.5 * dz) / 3
    surface = extract_surface(crop_mask_stack(mask, affine), params=SurfaceParams(end_cap="taper"))
    z = surface.mesh.points[:, 2] / dz
    assert 0.4 < z.min() < 0.7 and 9.3 < z.max() < 9.6
    assert surface.volume_mm3 == pytest.approx(exact, rel=0.02)


def test_sub_slices_keep_each_at_least_the_thinnest_pixels():
    assert sub_slices(spacing_mm=4.0, pixel_mm=0.66) == 2  # the phantom: 6.1 px apart
    assert sub_slices(spacing_mm=1.0, pixel_mm=0.33) == 1  # a 1 mm stack: 3.0 px, not divided
    assert sub_slices(spacing_mm=4.0, pixel_mm=0.5, min_px=2.0) == 4
    assert sub_slices(spacing_mm=0.5, pixel_mm=1.0) == 1
    with pytest.raises(MuscleBenchError, match="positive"):
        sub_slices(spacing_mm=0.0, pixel_mm=1.0)
    with pytest.raises(MuscleBenchError, match="sub-slice"):
        sub_slices(spacing_mm=4.0, pixel_mm=1.0, min_px=0.0)


def test_cubic_refinement_is_exact_on_a_parabola_in_z_and_linear_next_to_a_cap():
    # every pixel's value a parabola of the slice index: Catmull-Rom's
    # central tangents are exact for it, the linear blend is not
    z = np.arange(7, dtype=np.float32)
    field = np.repeat((10.0 - (z - 3.0) ** 2)[:, None, None], 4, axis=1).repeat(5, axis=2).astype(np.float32)
    outlined = np.ones(7, bool)
    fine = refine_slice_fields(field, factor=4, outlined=outlined, valid_above=-1e6)
    assert fine.shape == (25, 4, 5)
    np.testing.assert_array_equal(fine[::4], field)
    zf = np.arange(25) / 4.0
    exact = 10.0 - (zf - 3.0) ** 2
    inner = (zf > 1) & (zf < 5)  # gaps with two slices on either side
    np.testing.assert_allclose(fine[inner, 2, 3], exact[inner], atol=1e-4)
    # the end gaps take the parabola through their three slices: exact too
    np.testing.assert_allclose(fine[~inner, 2, 3], exact[~inner], atol=1e-4)
    linear = refine_slice_fields(field, factor=4, outlined=outlined, valid_above=-1e6, method="linear")
    assert np.abs(linear[inner, 2, 3] - exact[inner]).max() > 0.2
    # the gap next to a slice that is not outlined (an end cap) stays linear
    capped = outlined.copy()
    capped[0] = False
    ends = refine_slice_fields(field, factor=4, outlined=capped, valid_above=-1e6)
    np.testing.assert_allclose(ends[1:4, 0, 0], linear[1:4, 0, 0], atol=1e-6)
    # and so does a pixel where a neighbour holds the far filler
    far = field.copy()
    far[4, 0, 0] = -1e9
    mixed = refine_slice_fields(far, factor=4, outlined=outlined, valid_above=-1e6)
    blend = (1 - np.arange(1, 4) / 4.0) * far[2, 0, 0] + np.arange(1, 4) / 4.0 * far[3, 0, 0]
    np.testing.assert_allclose(mixed[9:12, 0, 0], blend, rtol=1e-6)
    np.testing.assert_allclose(mixed[9:12, 1, 1], fine[9:12, 1, 1])
    with pytest.raises(MuscleBenchError, match="between-slice"):
        refine_slice_fields(field, factor=2, outlined=outlined, valid_above=-1e6, method="spline")
    with pytest.raises(MuscleBenchError, match="one per slice"):
        refine_slice_fields(field, factor=2, outlined=outlined[:3], valid_above=-1e6)

"""Outlining measured on the phantom: Dice against its truth, user actions, the tendon, necks."""

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.io.outlines import MuscleOutlines
from pipeline.io.truth import TISSUES
from pipeline.outline.interpolate import interpolate_outlines
from pipeline.outline.propagate import propagate_outline
from pipeline.outline.raster import outline_from_mask, rasterize, rasterize_tendon
from pipeline.outline.refine import cut_necks
from pipeline.outline.rough import rough_outline
from pipeline.outline.threshold import sample_tendon_colour
from pipeline.phantom.evaluate import (
    dice,
    outline_phantom_muscle,
    shared_border_polyline,
    tendon_click,
)
from pipeline.phantom.truth import load_truth

TOUCHING_PAIR = ("triceps long", "triceps lateral")


@pytest.fixture(scope="module")
def truth(phantom_study):
    return load_truth(phantom_study)


@pytest.fixture(scope="module")
def small_truth(small_phantom):
    return load_truth(small_phantom)


def test_one_seed_per_muscle_meets_the_dice_targets(phantom_study, truth):
    for m in truth.muscles:
        r = outline_phantom_muscle(phantom_study, m.name, truth=truth)
        target = 0.93 if m.name in TOUCHING_PAIR else 0.97
        assert r["dice_mean"] >= target, (
            m.name,
            r["dice_mean"],
            [(s["slice"], round(s["dice"], 2)) for s in r["slices"]],
        )
        assert r["dice_3d"] >= target
        assert r["slices_outlined"] == r["slices_in_truth"] == m.last_slice - m.first_slice + 1
        # seed, propagate both ways, + tendon click, + cut and its continued propagation
        cut = r["cut_slice"]
        expected = (
            3 + (tendon_click(truth, m.name) is not None) + (cut is not None) + (cut not in (None, m.seed["slice"]))
        )
        assert r["actions"] == expected
        if m.name in TOUCHING_PAIR:
            assert r["cut_slice"] is not None


def test_tendon_sample_makes_the_tendon_part(phantom_study, truth):
    from scipy import ndimage

    m = truth.muscle("biceps")
    click = tendon_click(truth, "biceps")
    k = click["slice"]
    image = phantom_study.image(k)
    muscle = truth.labels[k] == m.label
    depth = ndimage.distance_transform_edt(muscle & (truth.tissue[k] == TISSUES["muscle"]))
    # a click on the dark rim of muscle (3 px thick here): deep in it, on a pixel of the plain muscle
    # colour; where the threshold rejects the pixel clicked, the user clicks the next likeliest one
    rows, cols = np.nonzero(depth >= 0.7 * depth.max())
    off = np.abs(image[rows, cols].astype(float) - image[muscle & (truth.tissue[k] == TISSUES["muscle"])].mean(axis=0))
    tendon = sample_tendon_colour(image, (click["x"], click["y"]))
    assert tendon.mean_lab[0] > 55  # light
    clicks = 0
    for i in np.argsort(off.sum(axis=1)):
        clicks += 1
        try:
            plain = rough_outline(image, (cols[i], rows[i]))
            found = rough_outline(image, (cols[i], rows[i]), tendon=tendon)
        except MuscleBenchError as exc:
            assert "rejects" in str(exc)
            continue
        break
    assert clicks <= 10, "the rim's plain muscle pixels should mostly be accepted"
    assert dice(rasterize(plain.outline, phantom_study.shape), muscle) < 0.8
    assert dice(rasterize(found.outline, phantom_study.shape), muscle) > 0.95
    assert dice(rasterize_tendon(found.outline, phantom_study.shape), muscle & truth.tendon[k]) > 0.9


def test_propagation_on_phantom_slices(small_phantom, small_truth):
    shape = small_phantom.shape
    for name in ("biceps", "brachialis"):
        m = small_truth.muscle(name)
        k = m.seed["slice"]
        start = outline_from_mask(small_truth.labels[k] == m.label)
        for step in (-1, 1):
            r = propagate_outline(small_phantom.image(k + step), start, previous_image=small_phantom.image(k))
            assert r.ok, r.message
            assert dice(rasterize(r.outline, shape), small_truth.labels[k + step] == m.label) > 0.93


def test_propagation_stops_where_the_muscle_ends(phantom_study, truth):
    m = truth.muscle("coracobrachialis")
    k = m.last_slice
    last = outline_from_mask(truth.labels[k] == m.label)
    r = propagate_outline(phantom_study.image(k + 1), last, previous_image=phantom_study.image(k))
    assert not r.ok and "stopped" in r.message


def test_interpolation_on_phantom_slices(small_phantom, small_truth):
    shape = small_phantom.shape
    m = small_truth.muscle("brachialis")
    k = m.seed["slice"]
    keys = {j: outline_from_mask(small_truth.labels[j] == m.label) for j in (k - 1, k + 1)}
    filled, reports = interpolate_outlines(MuscleOutlines(m.name, keys), shape)
    assert [r["slice"] for r in reports] == [k]
    assert filled.slices[k].status == "interpolated"
    assert dice(rasterize(filled.slices[k], shape), small_truth.labels[k] == m.label) > 0.93


def test_cut_line_from_the_shared_border_separates_the_pair(phantom_study, truth):
    long_, lateral = truth.muscle("triceps long"), truth.muscle("triceps lateral")
    k = 22
    union = (truth.labels[k] == long_.label) | (truth.labels[k] == lateral.label)
    line = shared_border_polyline(truth.labels[k], long_.label, lateral.label)
    from pipeline.outline.workflow import cut_keeping

    keep = np.zeros(phantom_study.shape, bool)
    keep[long_.seed["y"], long_.seed["x"]] = True
    kept, removed = cut_keeping(outline_from_mask(union), line, keep, phantom_study.shape)
    assert dice(rasterize(kept, phantom_study.shape), truth.labels[k] == long_.label) > 0.97
    assert dice(removed, truth.labels[k] == lateral.label) > 0.97


def test_cut_necks_separates_discs_joined_by_a_bridge():
    yy, xx = np.mgrid[:60, :100]
    a = (xx - 25) ** 2 + (yy - 30) ** 2 < 15**2
    b = (xx - 72) ** 2 + (yy - 30) ** 2 < 18**2
    bridge = (yy == 30) & (xx > 30) & (xx < 65)
    keep = np.zeros_like(a)
    keep[30, 25] = True
    out = cut_necks(a | b | bridge, keep, 2)
    assert not (out & b).any()
    assert (out & a).sum() == a.sum()
    assert (out & bridge & ~a).sum() <= 4  # at most the bridge's first pixels stay
    thin = (yy >= 28) & (yy <= 30) & (xx > 10) & (xx < 50)  # thinner than the disk everywhere: kept
    assert np.array_equal(cut_necks(thin, thin, 2), thin)

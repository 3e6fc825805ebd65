"""The phantom study: reproducible, realistic in colour, and its truth self-consistent."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.study import Study
from pipeline.io.truth import TISSUES
from pipeline.phantom.generate import PhantomParams, make_phantom_study
from pipeline.phantom.truth import load_truth

#: (mean, std) RGB measured on the real Visible Human Female slice's left arm.
REAL = {
    "muscle": ((62, 37, 27), (16, 16, 10)),
    "fat": ((171, 150, 98), (24, 26, 18)),
    "gelatin": ((42, 104, 138), (3, 8, 8)),
    "bone": ((162, 127, 87), None),
}


def _files(root):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.slow
def test_same_seed_gives_identical_files_and_another_seed_differs(tmp_path):
    a = make_phantom_study(tmp_path / "a", seed=3, slices=5, size=96)
    b = make_phantom_study(tmp_path / "b", seed=3, slices=5, size=96)
    c = make_phantom_study(tmp_path / "c", seed=4, slices=5, size=96)
    fa, fb, fc = _files(a.root), _files(b.root), _files(c.root)
    assert "truth/labels.npz" in fa and "truth/muscles.json" in fa and "images/slice_0004.png" in fa
    assert fa == fb
    assert fa.keys() == fc.keys()
    assert fa["images/slice_0002.png"] != fc["images/slice_0002.png"]
    assert fa["truth/labels.npz"] != fc["truth/labels.npz"]


def test_study_is_named_synthetic_with_the_promised_geometry(phantom_study):
    study = Study.load(phantom_study.root)
    assert study.name == "Synthetic phantom (seed 0)" and study.synthetic
    assert study.n_slices == 40 and study.shape == (400, 400)
    assert study.pixel_mm == pytest.approx(0.66) and study.slice_spacing_mm == pytest.approx(4.0)
    truth = load_truth(study)
    assert len(truth.muscles) >= 5
    assert truth.labels.shape == truth.tendon.shape == (40, 400, 400)


def _tissue_pixels(study, truth, names, erode=2):
    pixels = []
    for k in range(study.n_slices):
        mask = np.isin(truth.tissue[k], [TISSUES[n] for n in names])
        if erode:
            mask = ndimage.binary_erosion(mask, iterations=erode)
        pixels.append(study.image(k)[mask])
    return np.concatenate(pixels).astype(float)


@pytest.mark.parametrize(
    "tissue, codes",
    [
        ("muscle", ["muscle"]),
        ("fat", ["fat"]),
        ("gelatin", ["gelatin"]),
        ("bone", ["cortex", "marrow"]),
    ],
)
def test_tissue_colours_match_the_real_slice(phantom_study, tissue, codes):
    truth = load_truth(phantom_study)
    pixels = _tissue_pixels(phantom_study, truth, codes, erode=0 if tissue == "bone" else 2)
    mean, std = REAL[tissue]
    assert len(pixels) > 1000
    np.testing.assert_array_less(np.abs(pixels.mean(axis=0) - mean), 10.0)
    if tissue == "muscle":
        assert np.all(pixels.std(axis=0) >= 0.7 * np.asarray(std)), pixels.std(axis=0)


def test_muscle_is_not_easier_than_the_real_thing(phantom_study):
    """The thesis' 0..50 box holds about 21% of real muscle pixels; the phantom's must stay under half."""
    truth = load_truth(phantom_study)
    pixels = _tissue_pixels(phantom_study, truth, ["muscle"])
    in_box = np.all(pixels <= 50, axis=1).mean()
    print(f"thesis box holds {in_box:.1%} of the phantom's muscle pixels")
    assert 0.05 < in_box < 0.5


def test_vessels_are_dark_and_inside_the_threshold(phantom_study):
    truth = load_truth(phantom_study)
    pixels = _tissue_pixels(phantom_study, truth, ["vessel"], erode=1)
    assert len(pixels) > 100
    assert np.all(np.median(pixels, axis=0) <= 50)


def test_seed_pixels_lie_deep_inside_their_muscle(phantom_study):
    truth = load_truth(phantom_study)
    for m in truth.muscles:
        k, x, y = m.seed["slice"], m.seed["x"], m.seed["y"]
        assert m.first_slice <= k <= m.last_slice
        mask = truth.labels[k] == m.label
        assert mask[y, x], m.name
        depth = ndimage.distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1][y, x]
        assert depth >= 5, (m.name, depth)


def test_the_touching_pair_shares_a_border_with_and_without_a_fascia_line(phantom_study):
    truth = load_truth(phantom_study)
    long_, lateral = truth.muscle("triceps long"), truth.muscle("triceps lateral")
    assert "triceps lateral" in long_.touches and "triceps long" in lateral.touches
    shared_on = []
    for k in range(phantom_study.n_slices):
        a, b = truth.labels[k] == long_.label, truth.labels[k] == lateral.label
        shared = (a & ndimage.binary_dilation(b)).sum()
        if shared:
            shared_on.append((k, shared, (truth.tissue[k] == TISSUES["fascia"]).any()))
    assert len(shared_on) >= 5
    assert any(line for _, _, line in shared_on) and not all(line for _, _, line in shared_on)
    assert max(n for _, n, _ in shared_on) >= 10


def test_one_muscle_has_tendon_at_both_ends(phantom_study):
    truth = load_truth(phantom_study)
    biceps = truth.muscle("biceps")
    assert biceps.tendon_ends == ["superior", "inferior"]
    fraction = [
        truth.tendon[k][truth.labels[k] == biceps.label].mean()
        for k in range(biceps.first_slice, biceps.last_slice + 1)
    ]
    middle = len(fraction) // 2
    assert fraction[0] > 0.5 and fraction[-1] > 0.5 and fraction[middle] == 0
    tendon_colour = phantom_study.image(biceps.first_slice + 1)[truth.tendon[biceps.first_slice + 1]].mean(axis=0)
    assert tendon_colour.min() > 120


def test_labels_agree_with_the_analytic_cross_sections(phantom_study):
    truth = load_truth(phantom_study)
    px = phantom_study.pixel_mm**2
    checked = 0
    for m in truth.muscles:
        for k in range(m.first_slice, m.last_slice + 1, 3):
            pixels = int((truth.labels[k] == m.label).sum())
            if pixels < 300:
                continue
            exact = m.area_mm2(float(phantom_study.z_mm[k]))
            assert pixels * px == pytest.approx(exact, rel=0.02), (m.name, k)
            tendon = int((truth.tendon[k] & (truth.labels[k] == m.label)).sum())
            if tendon > 150:
                assert tendon * px == pytest.approx(m.tendon_area_mm2(float(phantom_study.z_mm[k])), rel=0.04)
            checked += 1
    assert checked >= 20


def test_labels_sum_to_the_volume(phantom_study):
    truth = load_truth(phantom_study)
    voxel = phantom_study.pixel_mm**2 * phantom_study.slice_spacing_mm
    for m in truth.muscles:
        assert (truth.labels == m.label).sum() * voxel == pytest.approx(m.volume_mm3, rel=0.05), m.name


@pytest.mark.slow
@pytest.mark.parametrize("name", ["biceps", "triceps lateral"])
def test_surface_is_closed_and_holds_the_analytic_volume(small_phantom, name):
    m = load_truth(small_phantom).muscle(name)
    mesh = m.surface(resolution_mm=0.5)
    assert mesh.n_cells > 1000
    assert (
        mesh.extract_feature_edges(
            boundary_edges=True, feature_edges=False, manifold_edges=False, non_manifold_edges=True
        ).n_cells
        == 0
    )
    assert abs(mesh.volume) == pytest.approx(m.volume_mm3, rel=0.01)
    line = m.centreline
    assert line[0, 2] > line[-1, 2]
    assert m.contains(line[len(line) // 2][None]).all()


def test_small_phantom_keeps_the_same_limb(small_phantom, phantom_study):
    small, full = load_truth(small_phantom), load_truth(phantom_study)
    for a, b in zip(small.muscles, full.muscles):
        assert a.name == b.name and a.volume_mm3 == pytest.approx(b.volume_mm3, rel=1e-9)


def test_a_study_that_is_not_a_phantom_is_rejected_by_name(tmp_path):
    study = Study.create(tmp_path / "plain", "plain", [np.zeros((8, 8, 3), np.uint8)], pixel_mm=1, slice_spacing_mm=1)
    with pytest.raises(FormatError, match="muscles.json"):
        load_truth(study)


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"slices": 0}, "slices"),
        ({"slices": 1000}, "slices"),
        ({"size": 10}, "size"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
    ],
)
def test_bad_parameters_are_rejected(kwargs, word):
    with pytest.raises(MuscleBenchError, match=word):
        PhantomParams(**kwargs)


@pytest.mark.slow
def test_centreline_runs_through_the_clipped_muscles_mass(small_phantom):
    """The line of action follows the muscle's actual (clipped) cross-sections,
    not its analytic shape's centre: it passes within 1.5 mm of the centre of
    mass of the labelled voxels (the deltoid's shape centre lies ~10 mm off)."""
    truth = load_truth(small_phantom)
    z = -np.arange(small_phantom.n_slices) * small_phantom.slice_spacing_mm
    rows, cols = np.mgrid[: small_phantom.shape[0], : small_phantom.shape[1]] * small_phantom.pixel_mm
    for name in ("deltoid", "brachialis", "triceps long"):
        m = truth.muscle(name)
        mask = truth.labels == m.label
        count = mask.sum(axis=(1, 2)).astype(float)
        mass = np.array([(count * z).sum(), (mask * cols).sum(), (mask * rows).sum()]) / count.sum()
        mass = mass[[1, 2, 0]]
        line = m.centreline
        assert line[0, 2] > line[-1, 2]
        at = np.array([np.interp(mass[2], line[::-1, 2], line[::-1, k]) for k in range(2)])
        assert np.hypot(*(at - mass[:2])) < 1.5, name
        shape_centre = m.shape.shape.centre_at(float(m.shape.s_at(mass[2])))
        if name == "deltoid":
            assert np.hypot(*(shape_centre - mass[:2])) > 5.0

"""Studies: save/load round trip, the affine, the bounded slice cache."""

import json

import numpy as np
import pytest

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.study import Study


def _images(n, h=12, w=16):
    rng = np.random.default_rng(0)
    return [rng.integers(0, 256, (h, w, 3), dtype=np.uint8) for _ in range(n)]


def test_round_trip_keeps_geometry_and_pixels(tmp_path):
    images = _images(3)
    made = Study.create(
        tmp_path / "s",
        "demo",
        images,
        pixel_mm=0.66,
        slice_spacing_mm=4.0,
        z0_mm=-100.0,
        meta={"who": "test"},
        thresholds={"kind": "lab", "distance": 20},
    )
    loaded = Study.load(tmp_path / "s")
    assert loaded.to_json() == made.to_json()
    assert loaded.shape == (12, 16) and loaded.n_slices == 3
    for k in range(3):
        np.testing.assert_array_equal(loaded.image(k), images[k])
    assert loaded.meta == {"who": "test"} and loaded.thresholds["distance"] == 20


def test_affine_maps_pixels_to_millimetres(tmp_path):
    s = Study.create(tmp_path / "s", "demo", _images(5), pixel_mm=0.33, slice_spacing_mm=1.0, z0_mm=10.0)
    np.testing.assert_allclose(s.z_mm, [10, 9, 8, 7, 6])
    xyz = s.pixel_to_world([100, 0], [50, 7], [3, 0])
    np.testing.assert_allclose(xyz, [[33.0, 16.5, 7.0], [0.0, 2.31, 10.0]])
    np.testing.assert_allclose(s.affine @ [100, 50, 3, 1], [33.0, 16.5, 7.0, 1.0])
    np.testing.assert_allclose(s.world_to_pixel(xyz), [[100, 50, 3], [0, 7, 0]], atol=1e-12)
    saved = json.loads((s.root / "study.json").read_text())
    np.testing.assert_allclose(saved["space_directions"], np.diag([0.33, 0.33, -1.0]))
    assert saved["space_origin"] == [0.0, 0.0, 10.0]


def test_slice_cache_stays_within_its_budget(tmp_path):
    images = _images(10, h=100, w=100)  # 30 kB each
    Study.create(tmp_path / "s", "demo", images, pixel_mm=1, slice_spacing_mm=1)
    s = Study.load(tmp_path / "s", cache_bytes=3 * 30_000)
    assert len(s.cache) == 0, "opening a study must not load slices"
    for k in range(10):
        s.image(k)
    assert len(s.cache) == 3 and s.cache.nbytes <= 3 * 30_000
    np.testing.assert_array_equal(s.image(2), images[2])
    with pytest.raises(ValueError):
        s.image(0)[0, 0, 0] = 1  # cached slices are read-only


def test_bad_study_files_name_the_file(tmp_path):
    with pytest.raises(FormatError, match="study.json is missing"):
        Study.load(tmp_path)
    (tmp_path / "study.json").write_text("{not json")
    with pytest.raises(FormatError, match=r"study\.json:1: expected JSON"):
        Study.load(tmp_path)
    s = Study.create(tmp_path / "s", "demo", _images(2), pixel_mm=1, slice_spacing_mm=1)
    obj = json.loads((s.root / "study.json").read_text())
    obj["pixel_mm"] = -1
    (s.root / "study.json").write_text(json.dumps(obj))
    with pytest.raises(FormatError, match="field 'pixel_mm': expected a number from"):
        Study.load(s.root)
    obj["pixel_mm"] = 1
    obj["space_directions"] = [[2, 0, 0], [0, 1, 0], [0, 0, -1]]
    (s.root / "study.json").write_text(json.dumps(obj))
    with pytest.raises(FormatError, match="disagree"):
        Study.load(s.root)


def test_wrong_sized_slice_and_bad_index(tmp_path):
    from pipeline.io.images import save_png

    s = Study.create(tmp_path / "s", "demo", _images(2), pixel_mm=1, slice_spacing_mm=1)
    save_png(s.image_path(1), np.zeros((5, 5, 3), np.uint8))
    with pytest.raises(FormatError, match=r"slice_0001\.png: expected a 16x12 image, got 5x5"):
        s.image(1)
    with pytest.raises(MuscleBenchError, match="slice 7 is outside"):
        s.image(7)

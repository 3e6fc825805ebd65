"""A muscle's notes, reference images and tendon colour sample, kept in the study."""

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.io.study import Study
from pipeline.outline.annotations import (
    add_reference_images,
    load_notes,
    load_tendon_colour,
    muscle_lightness,
    reference_images,
    save_notes,
    save_tendon_colour,
)
from pipeline.outline.raster import outline_from_mask
from pipeline.outline.threshold import TendonColour


@pytest.fixture
def study(tmp_path):
    img = np.zeros((20, 20, 3), np.uint8)
    img[5:15, 5:15] = (62, 37, 27)
    return Study.create(tmp_path / "s", "s", [img], pixel_mm=1, slice_spacing_mm=1)


def test_notes_round_trip_and_a_broken_file_is_named(study):
    assert load_notes(study, "teres minor") == ""
    save_notes(study, "teres minor", "origin: lateral border of the scapula")
    assert load_notes(study, "teres minor") == "origin: lateral border of the scapula"
    (study.root / "notes" / "teres minor.json").write_text("{")
    with pytest.raises(MuscleBenchError, match=r"teres minor\.json: expected a JSON notes file"):
        load_notes(study, "teres minor")


def test_reference_images_are_copied_never_overwritten(study, tmp_path):
    src = tmp_path / "atlas.png"
    src.write_bytes(b"first")
    add_reference_images(study, "biceps", [src])
    src.write_bytes(b"second")
    add_reference_images(study, "biceps", [src])
    kept = reference_images(study, "biceps")
    assert [p.name for p in kept] == ["atlas-1.png", "atlas.png"]
    assert {p.read_bytes() for p in kept} == {b"first", b"second"}
    with pytest.raises(MuscleBenchError, match="does not exist"):
        add_reference_images(study, "biceps", [tmp_path / "missing.png"])


def test_tendon_colour_is_kept_in_study_json(study):
    save_tendon_colour(study, "biceps", TendonColour((71.0, 5.0, 8.0), 10.0), {"slice": 0, "x": 3, "y": 4})
    tendon, place = load_tendon_colour(Study.load(study.root), "biceps")
    assert tendon.mean_lab == (71.0, 5.0, 8.0) and tendon.distance == 10.0
    assert place == {"slice": 0, "x": 3, "y": 4}
    save_tendon_colour(study, "biceps", None)
    assert load_tendon_colour(Study.load(study.root), "biceps") == (None, {})


def test_muscle_lightness_inside_the_outline(study):
    mask = np.zeros((20, 20), bool)
    mask[5:15, 5:15] = True
    lightness = muscle_lightness(study.image(0), outline_from_mask(mask))
    assert 15 < lightness < 25  # CIE L* of RGB (62, 37, 27) is about 19
    assert muscle_lightness(study.image(0), None) is None

"""One mask source for a muscle: its outlines, or the phantom's truth when it has none."""

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.io.outlines import MuscleOutlines, save_outlines
from pipeline.io.truth import read_truth
from pipeline.outline.masks import OUTLINES, TRUTH, MaskSource
from pipeline.outline.raster import outline_from_mask
from pipeline.phantom.truth import load_truth


def test_truth_masks_are_the_labels_and_agree_with_the_loaded_truth(small_phantom):
    files = read_truth(small_phantom)
    source = MaskSource.best(small_phantom, "biceps")
    assert source.kind == TRUTH
    whole, tendon = source.muscle_masks(), source.tendon_masks()
    label = files.label_of("biceps")
    np.testing.assert_array_equal(whole, files.labels == label)
    np.testing.assert_array_equal(tendon, files.tendon & (files.labels == label))
    assert tendon.sum() > 0 and whole.sum() > tendon.sum()
    loaded = MaskSource.truth(small_phantom, "biceps", truth=load_truth(small_phantom))
    np.testing.assert_array_equal(loaded.muscle_masks(), whole)


def test_outlines_win_over_the_truth_once_drawn(small_phantom_copy):
    study = small_phantom_copy
    truth = MaskSource.truth(study, "biceps")
    k = int(np.argmax(truth.muscle_masks().sum(axis=(1, 2))))
    drawn = truth.muscle_masks()[k]
    save_outlines(study, MuscleOutlines("biceps", {k: outline_from_mask(drawn, tendon_mask=truth.tendon_masks()[k])}))
    source = MaskSource.best(study, "biceps")
    assert source.kind == OUTLINES
    masks = source.muscle_masks()
    assert masks.sum() == masks[k].sum()  # only the outlined slice
    # the traced outline fills the same pixels (their centres inside the polygon)
    assert abs(int(masks[k].sum()) - int(drawn.sum())) <= 0.02 * drawn.sum()


def test_a_missing_muscle_or_source_is_named(small_phantom, tmp_path):
    with pytest.raises(MuscleBenchError, match="no muscle 'pronator quadratus' in the phantom"):
        MaskSource.truth(small_phantom, "pronator quadratus")
    with pytest.raises(MuscleBenchError, match="'biceps' has no outlines"):
        MaskSource.outlines(small_phantom, "biceps")
    with pytest.raises(MuscleBenchError, match="mask source must be one of"):
        MaskSource.named(small_phantom, "biceps", "guess")


def test_the_muscle_box_holds_the_same_voxels_as_the_whole_stack(small_phantom_copy):
    study = small_phantom_copy
    truth = load_truth(study)
    muscle = truth.muscles[0]
    for k in range(muscle.first_slice, muscle.last_slice + 1, 3):
        outline = outline_from_mask(truth.labels[k] == muscle.label, status="edited")
        save_outlines(study, MuscleOutlines(muscle.name, {**load_outlines_slices(study, muscle.name), k: outline}))
    for source in (MaskSource.outlines(study, muscle.name), MaskSource.truth(study, muscle.name)):
        whole = source.muscle_masks()
        box, (k0, r0, c0) = source.muscle_box()
        assert box.sum() == whole.sum() > 0
        placed = np.zeros_like(whole)
        placed[k0 : k0 + box.shape[0], r0 : r0 + box.shape[1], c0 : c0 + box.shape[2]] = box
        np.testing.assert_array_equal(placed, whole)
        assert box.shape[0] < whole.shape[0]


def load_outlines_slices(study, muscle):
    from pipeline.io.outlines import load_outlines

    return dict(load_outlines(study, muscle).slices)

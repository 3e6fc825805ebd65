"""Import: folders, raw frames, shrink and every-N arithmetic."""

import numpy as np
import pytest

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.images import RawLayout, save_png
from pipeline.io.importing import ImportParams, import_study


def _write_pngs(folder, n, h=10, w=14):
    folder.mkdir()
    images = []
    for k in range(n):
        img = np.full((h, w, 3), k * 10, np.uint8)
        img[:, :, 1] = np.arange(w)[None, :]
        save_png(folder / f"avf{1000 + k}.png", img)
        images.append(img)
    return images


def test_shrink_and_every_update_geometry(tmp_path):
    images = _write_pngs(tmp_path / "src", 9)
    study = import_study(
        tmp_path / "src", tmp_path / "out", ImportParams(pixel_mm=0.33, spacing_mm=1.0, shrink=True, every=4)
    )
    assert study.n_slices == 3  # slices 0, 4, 8
    assert study.pixel_mm == pytest.approx(0.66) and study.slice_spacing_mm == 4.0
    assert study.shape == (5, 7)
    np.testing.assert_array_equal(study.image(1), images[4][::2, ::2])
    np.testing.assert_array_equal(study.image(2)[:, :, 1], np.arange(0, 14, 2)[None, :].repeat(5, 0))


def test_plain_import_copies_images_unchanged(tmp_path):
    images = _write_pngs(tmp_path / "src", 3)
    study = import_study(tmp_path / "src", tmp_path / "out")
    assert study.pixel_mm == 0.33 and study.slice_spacing_mm == 1.0
    for k in range(3):
        np.testing.assert_array_equal(study.image(k), images[k])
        assert study.image_path(k).read_bytes() == (tmp_path / "src" / f"avf{1000 + k}.png").read_bytes()


def test_raw_frames_stay_raw_and_decode(tmp_path):
    src = tmp_path / "raw"
    src.mkdir()
    rng = np.random.default_rng(3)
    frames = [rng.integers(0, 256, (6, 8, 3), dtype=np.uint8) for _ in range(4)]
    for k, f in enumerate(frames):
        (src / f"c{k}.raw").write_bytes(f.transpose(2, 0, 1).tobytes())
    study = import_study(src, tmp_path / "out", ImportParams(raw=RawLayout(8, 6, planar=True), every=2))
    assert study.raw == RawLayout(8, 6, planar=True) and study.n_slices == 2
    np.testing.assert_array_equal(study.image(1), frames[2])
    shrunk = import_study(src, tmp_path / "out2", ImportParams(raw=RawLayout(8, 6), shrink=True))
    assert shrunk.raw is None
    np.testing.assert_array_equal(shrunk.image(3), frames[3][::2, ::2])


def test_bad_imports_say_what_is_wrong(tmp_path):
    with pytest.raises(MuscleBenchError, match="no such file or folder"):
        import_study(tmp_path / "nothing", tmp_path / "out")
    (tmp_path / "empty").mkdir()
    with pytest.raises(MuscleBenchError, match="no PNG, TIFF or JPEG"):
        import_study(tmp_path / "empty", tmp_path / "out")
    raw = tmp_path / "one.raw"
    raw.write_bytes(b"\0" * 10)
    with pytest.raises(MuscleBenchError, match="need their size"):
        import_study(raw, tmp_path / "out")
    with pytest.raises(FormatError, match=r"one\.raw: expected 144 bytes"):
        import_study(raw, tmp_path / "out", ImportParams(raw=RawLayout(8, 6)))
    with pytest.raises(MuscleBenchError, match="--every"):
        ImportParams(every=0)
    src = tmp_path / "mixed"
    src.mkdir()
    save_png(src / "a1.png", np.zeros((4, 4, 3), np.uint8))
    save_png(src / "a2.png", np.zeros((5, 4, 3), np.uint8))
    with pytest.raises(FormatError, match=r"a2\.png: expected a 4x4 image"):
        import_study(src, tmp_path / "out3")

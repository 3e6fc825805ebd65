"""A failed import names the file and leaves nothing behind."""

import numpy as np
import pytest

from pipeline.errors import FormatError
from pipeline.io.images import save_png
from pipeline.io.importing import import_study


def truncated_png(path, size=(40, 30)):
    """A PNG cut off halfway through its pixel data (the way a copy interrupted leaves one)."""
    rng = np.random.default_rng(0)
    save_png(path, rng.integers(0, 255, (size[1], size[0], 3), dtype=np.uint8))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


@pytest.fixture
def sources(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    save_png(src / "a0.png", np.zeros((30, 40, 3), np.uint8))
    return src


@pytest.mark.parametrize("damage", ["truncated", "random bytes"])
def test_a_damaged_image_fails_the_import_and_leaves_no_folder(sources, tmp_path, damage):
    bad = sources / "a1.png"
    if damage == "truncated":
        truncated_png(bad)
    else:
        bad.write_bytes(np.random.default_rng(1).integers(0, 255, 5000, dtype=np.uint8).tobytes())
    with pytest.raises(FormatError, match="a1.png"):
        import_study(sources, tmp_path / "new")
    assert not (tmp_path / "new").exists()


def test_a_failed_import_into_a_chosen_folder_removes_only_what_it_wrote(sources, tmp_path):
    truncated_png(sources / "a1.png")
    out = tmp_path / "chosen"
    out.mkdir()
    (out / "mine.txt").write_text("the user's")
    with pytest.raises(FormatError, match="incomplete"):
        import_study(sources, out)
    assert sorted(p.name for p in out.iterdir()) == ["mine.txt"]

"""Files MuscleBench writes get the permissions of any program's output."""

import os
import stat

import pytest

from pipeline.io.atomic import atomic_write_json, atomic_write_text, temporary_path
from pipeline.io.study import Study


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_new_files_get_0666_less_the_umask(tmp_path, umask_022):
    assert mode(atomic_write_text(tmp_path / "a.txt", "x")) == 0o644
    os.umask(0o027)
    assert mode(atomic_write_json(tmp_path / "b.json", {"a": 1})) == 0o640
    tmp = temporary_path(tmp_path / "mesh.vtp")
    assert mode(tmp) == 0o640


def test_a_replaced_file_keeps_its_own_mode(tmp_path, umask_022):
    path = atomic_write_text(tmp_path / "notes.txt", "one")
    os.chmod(path, 0o664)
    atomic_write_text(path, "two")
    assert mode(path) == 0o664 and path.read_text() == "two"


def test_a_study_and_its_images_are_readable_by_others(tmp_path, umask_022):
    import numpy as np

    study = Study.create(tmp_path / "s", "s", [np.zeros((8, 8, 3), np.uint8)], pixel_mm=1.0, slice_spacing_mm=1.0)
    written = [p for p in study.root.rglob("*") if p.is_file()]
    assert written and {mode(p) for p in written} == {0o644}

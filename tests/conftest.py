"""Fixtures shared by the whole suite.

``phantom_study``
    The default phantom (seed 0, 40 slices, 400 px), made once per session.
``small_phantom``
    A small phantom (seed 0, 16 slices, 200 px), made once per session.
``small_phantom_copy``
    A writable copy of ``small_phantom`` in the test's own folder.
``real_slice_path``
    The real Visible Human Female slice in ``../shared/data``; the test is
    skipped where it is absent (a user's clone).

Tests must not write into these studies' folders; copy them first.

Markers: a test that uses ``qtbot`` is marked ``gui`` (it needs a display),
and one that uses the full ``phantom_study`` is marked ``slow`` (making it
takes seconds); ``make test-fast`` leaves both out.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from pipeline.io.study import Study
from pipeline.phantom.generate import make_phantom_study

#: The real slice in the ``shared/data`` folder beside the clone or beside a folder above it (a git worktree's).
REAL_SLICE = next(
    (
        p / "shared" / "data" / "visible-female-avf1432a.png"
        for p in Path(__file__).resolve().parents[2:]
        if (p / "shared" / "data" / "visible-female-avf1432a.png").is_file()
    ),
    Path(__file__).resolve().parents[2] / "shared" / "data" / "visible-female-avf1432a.png",
)


@pytest.fixture(scope="session")
def phantom_study(tmp_path_factory) -> Study:
    return make_phantom_study(tmp_path_factory.mktemp("phantom") / "study", seed=0)


@pytest.fixture(scope="session")
def small_phantom(tmp_path_factory) -> Study:
    return make_phantom_study(tmp_path_factory.mktemp("small_phantom") / "study", seed=0, slices=16, size=200)


@pytest.fixture
def small_phantom_copy(small_phantom, tmp_path) -> Study:
    root = tmp_path / "small_phantom"
    shutil.copytree(small_phantom.root, root)
    return Study.load(root)


@pytest.fixture(scope="session")
def real_slice_path() -> Path:
    path = REAL_SLICE.resolve()
    if not path.is_file():
        pytest.skip("the real Visible Human slice is not in ../shared/data (a user's clone)")
    return path


def pytest_collection_modifyitems(config, items):
    for item in items:
        names = getattr(item, "fixturenames", ())
        if "qtbot" in names:
            item.add_marker(pytest.mark.gui)
        if "phantom_study" in names:
            item.add_marker(pytest.mark.slow)

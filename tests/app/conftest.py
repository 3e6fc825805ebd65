"""Fixtures for the application's tests: isolated settings and data folders."""

import numpy as np
import pytest

from pipeline.io.study import Study


@pytest.fixture(autouse=True)
def isolated_settings(tmp_path, monkeypatch):
    """Keep QSettings and the built-in phantom out of the user's home."""
    from PySide6.QtCore import QSettings

    QSettings.setPath(QSettings.Format.NativeFormat, QSettings.Scope.UserScope, str(tmp_path / "settings"))
    QSettings.setPath(QSettings.Format.IniFormat, QSettings.Scope.UserScope, str(tmp_path / "settings"))
    monkeypatch.setenv("MUSCLEBENCH_DATA", str(tmp_path / "data"))
    yield


@pytest.fixture
def gradient_study(tmp_path):
    """A 4-slice study whose pixels encode their position: R = col, G = row, B = 40 * k."""
    h, w = 120, 160
    images = []
    for k in range(4):
        img = np.zeros((h, w, 3), np.uint8)
        img[..., 0] = np.arange(w)[None, :]
        img[..., 1] = np.arange(h)[:, None]
        img[..., 2] = 40 * k
        images.append(img)
    return Study.create(tmp_path / "gradient", "gradient", images, pixel_mm=0.5, slice_spacing_mm=2.0, z0_mm=10.0)

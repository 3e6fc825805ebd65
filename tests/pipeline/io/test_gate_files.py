"""Mesh files and label maps pass the same gate as every other file read:
regular files only, bounded sizes, volumes bounded before they are inflated."""

import os

import numpy as np
import pytest

from pipeline.errors import FormatError
from pipeline.io import validate
from pipeline.io.labels import read_labels
from pipeline.io.meshes import read_mesh, read_vtp


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe.vtp"
    os.mkfifo(path)
    return path


def test_a_fifo_is_refused_at_once_as_a_mesh(fifo):
    for read in (read_mesh, read_vtp):
        with pytest.raises(FormatError, match="regular"):
            read(fifo)


def test_a_link_to_a_device_is_refused_as_a_label_map(tmp_path):
    link = tmp_path / "labels.nii.gz"
    link.symlink_to("/dev/zero")
    with pytest.raises(FormatError, match="regular"):
        read_labels(link)


def test_an_oversized_mesh_file_is_refused_before_reading(tmp_path, monkeypatch):
    import pyvista as pv

    path = tmp_path / "sphere.stl"
    pv.Sphere().save(path)
    assert read_mesh(path).n_cells > 0
    monkeypatch.setattr("pipeline.io.meshes.MAX_MESH_BYTES", 100)
    with pytest.raises(FormatError, match="at most 100 bytes"):
        read_mesh(path)


def test_an_nrrd_claiming_too_many_voxels_is_refused_from_its_header(tmp_path, monkeypatch):
    import nrrd

    path = tmp_path / "labels.nrrd"
    nrrd.write(str(path), np.zeros((4, 5, 6), np.uint8), {"space": "left-posterior-superior"}, index_order="F")
    monkeypatch.setattr("pipeline.io.labels.MAX_LABEL_VOXELS", 100)
    with pytest.raises(FormatError, match="at most 100 voxels, got 120"):
        read_labels(path)
    assert validate.MAX_LABEL_VOXELS > 120

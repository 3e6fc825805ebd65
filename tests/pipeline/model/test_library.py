"""The library summary: planes, length and the rest model's volume of every ``.points`` file."""

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.io.points import read_points
from pipeline.model.library import pose_library, summarise_library
from pipeline.model.measures import pose_mesh
from pipeline.model.synthetic_library import write_synthetic_library
from pipeline.model.wireframe import build_wireframe


def test_every_file_is_summarised_and_its_volume_is_the_written_surface(tmp_path):
    paths = write_synthetic_library(tmp_path / "lib", 4)
    (tmp_path / "lib" / "broken.points").write_text("numplanes 2\ntendon x\n")
    library = summarise_library(tmp_path / "lib")
    assert [e.name for e in library.entries] == [p.stem for p in paths]
    assert len(library.errors) == 1 and "broken.points" in str(library.errors[0])
    entry = library.entries[1]
    muscle = read_points(paths[1])
    assert entry.planes == len(muscle.planes) == 9 and entry.path == paths[1]
    centroids = np.array([p.centroid for p in muscle.planes])
    assert entry.length_mm == pytest.approx(np.linalg.norm(np.diff(centroids, axis=0), axis=1).sum())
    # the volume, measured independently: pyvista's volume of the rest model's closed surface
    # (the model integrates its solid slab by slab, the mesh is that solid's triangulation)
    posed = pose_library([build_wireframe(muscle)], stretch=1.0)
    assert entry.volume_mm3 == pytest.approx(pose_mesh(posed.poses[0]).volume, rel=2e-3)
    assert 0 < entry.muscle_volume_mm3 < entry.volume_mm3 and 0 < entry.tendon_fraction < 1


def test_a_stretch_keeps_the_volume_and_lengthens_the_muscle(tmp_path):
    muscle = read_points(write_synthetic_library(tmp_path, 1)[0])
    w = build_wireframe(muscle)
    rest, long = (pose_library([w], stretch=s).poses[0] for s in (1.0, 1.3))
    assert long.chord_mm == pytest.approx(1.3 * rest.chord_mm)
    assert pose_mesh(long).volume == pytest.approx(pose_mesh(rest).volume, rel=0.02)
    with pytest.raises(MuscleBenchError, match="stretch"):
        pose_library([w], stretch=float("nan"))


def test_a_study_without_a_points_folder_has_an_empty_library(tmp_path):
    library = summarise_library(tmp_path / "points")
    assert library.entries == [] and library.errors == []

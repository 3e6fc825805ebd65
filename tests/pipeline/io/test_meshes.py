"""Mesh export: each registered format round-trips a mesh; a new format is one registration."""

import numpy as np
import pytest
import pyvista as pv

from app.cli import build_parser
from pipeline.errors import MuscleBenchError
from pipeline.io.meshes import EXPORT_FORMATS, MeshFormat, export_format_names, export_mesh, register_export_format


@pytest.mark.parametrize("suffix", EXPORT_FORMATS.names())
def test_each_registered_format_round_trips_the_volume(tmp_path, suffix):
    sphere = pv.Sphere(radius=5.0, theta_resolution=40, phi_resolution=40)
    path = export_mesh(sphere, tmp_path / f"m{suffix}")
    back = pv.read(path).triangulate()
    assert back.n_cells == sphere.n_cells
    assert back.volume == pytest.approx(sphere.volume, rel=1e-4)
    assert [p.name for p in tmp_path.iterdir()] == [f"m{suffix}"]  # no temporary left


def _xyz(mesh, path):
    np.savetxt(path, np.asarray(mesh.points), fmt="%.4f")


def test_a_registered_format_is_exported_and_offered_by_the_cli(tmp_path):
    register_export_format(MeshFormat(".xyz", "points as text", _xyz))
    try:
        assert "xyz" in export_format_names()
        sub = next(a for a in build_parser()._actions if a.dest == "command")
        assert "stl,ply,obj,xyz" in sub.choices["reconstruct"].format_help().replace("\n", "").replace(" ", "")
        mesh = pv.Sphere(radius=2.0)
        np.testing.assert_allclose(np.loadtxt(export_mesh(mesh, tmp_path / "m.xyz")), mesh.points, atol=1e-4)
    finally:
        EXPORT_FORMATS.unregister(".xyz")
    with pytest.raises(MuscleBenchError, match="export format must be one of .stl, .ply, .obj, got .xyz"):
        export_mesh(pv.Sphere(), tmp_path / "again.xyz")

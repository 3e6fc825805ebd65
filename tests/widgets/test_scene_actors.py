import numpy as np
import pytest
import pyvista as pv

from pipeline.model.synthetic_library import make_synthetic_library
from pipeline.playback.mesh import actor_material, prepare_scene_mesh
from pipeline.playback.scene import PlaybackParams, Scene
from widgets.scene_actors import add_scene_actors


@pytest.fixture
def scene_mesh():
    scene = Scene(make_synthetic_library(2, planes=5, points_per_plane=16), params=PlaybackParams(lat=8, long=6))
    return prepare_scene_mesh(scene, 0)


@pytest.mark.slow
def test_actors_draw_the_scene_mesh_itself_with_the_muscle_material_and_the_layers_asked_for(scene_mesh):
    """One test: VTK's first render window takes over a second to open."""
    plotter = pv.Plotter(off_screen=True)
    try:
        actors = add_scene_actors(plotter, scene_mesh)
        assert set(actors) == {"muscles", "grid", "lines", "ends"}
        for name, poly in (("muscles", scene_mesh.surface), ("grid", scene_mesh.grid), ("lines", scene_mesh.lines)):
            assert actors[name].GetMapper().GetInput() is poly  # no copy between the mesh and the drawing
            assert plotter.actors[name] is actors[name]
        prop, material = actors["muscles"].GetProperty(), actor_material()
        assert prop.GetSpecularPower() == pytest.approx(material["specular_power"])
        assert prop.GetDiffuse() == pytest.approx(material["diffuse"])
        assert prop.GetBackfaceCulling()
        assert not actors["grid"].GetVisibility()
        assert actors["lines"].GetVisibility() and actors["ends"].GetVisibility()
        assert plotter.ren_win.GetMultiSamples() == 0
    finally:
        plotter.close()
    plotter = pv.Plotter(off_screen=True)
    try:
        actors = add_scene_actors(plotter, scene_mesh, wireframe=True, line_of_action=False)
        assert actors["grid"].GetVisibility()
        assert not actors["lines"].GetVisibility() and not actors["ends"].GetVisibility()
        before = np.array(actors["muscles"].GetBounds())
        scene_mesh.surface.points[:] += (10.0, 0.0, 0.0)
        scene_mesh.surface.Modified()
        after = np.array(actors["muscles"].GetBounds())
        np.testing.assert_allclose(after[:2], before[:2] + 10.0)
    finally:
        plotter.close()

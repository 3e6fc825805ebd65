"""The 3D actors of a playback scene, shared by the timeline workspace and
the ``render`` command so both draw the same picture."""

from __future__ import annotations

from pipeline.playback.mesh import SceneMesh, actor_material


def _scene_actor(
    poly,
    *,
    color=None,
    rgb_array: str | None = None,
    line_width: float | None = None,
    point_size: float | None = None,
    lit: bool = False,
):
    """A VTK actor drawing ``poly`` as it is: no filter between the data and
    the mapper, so overwriting the points in place is all a frame needs."""
    from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper

    mapper = vtkPolyDataMapper()
    mapper.SetInputData(poly)
    mapper.SetStatic(True)
    if rgb_array is not None:
        mapper.SetScalarModeToUsePointFieldData()
        mapper.SelectColorArray(rgb_array)
        mapper.SetColorModeToDirectScalars()
        mapper.InterpolateScalarsBeforeMappingOff()
        mapper.ScalarVisibilityOn()
    else:
        mapper.ScalarVisibilityOff()
    actor = vtkActor()
    actor.SetMapper(mapper)
    prop = actor.GetProperty()
    if color is not None:
        prop.SetColor(*color)
    prop.SetLighting(lit)
    if line_width is not None:
        prop.SetLineWidth(line_width)
    if point_size is not None:
        prop.SetPointSize(point_size)
    return actor


def add_scene_actors(plotter, mesh: SceneMesh, *, wireframe: bool = False, line_of_action: bool = True) -> dict:
    """Add a scene mesh's actors to a pyvista plotter (offscreen or Qt).

    The surface is lit with the Table 4.1 muscle material, shaded smoothly
    from the model's own normals and coloured per vertex by the
    muscle-to-tendon mix; its back faces are culled (the surface is closed
    and its triangles face outward). The wireframe grid, lines of action and
    end points share or mirror the mesh's points, so updating the mesh moves
    them all. The mappers read the mesh directly (no pyvista filters in
    between, which would copy it every frame), and multisample
    anti-aliasing is switched off: under software OpenGL (Xvfb) it
    multiplies the cost of a frame several times. Returns the actors by
    name (``muscles``, ``grid``, ``lines``, ``ends``).
    """
    plotter.ren_win.SetMultiSamples(0)
    muscles = _scene_actor(mesh.surface, rgb_array="RGB", lit=True)
    prop = muscles.GetProperty()
    prop.SetInterpolationToGouraud()
    material = actor_material()
    prop.SetAmbient(material["ambient"])
    prop.SetDiffuse(material["diffuse"])
    prop.SetSpecular(material["specular"])
    prop.SetSpecularPower(material["specular_power"])
    prop.BackfaceCullingOn()
    actors = {
        "muscles": muscles,
        "grid": _scene_actor(mesh.grid, color=(0.1, 0.1, 0.1), line_width=1),
        "lines": _scene_actor(mesh.lines, color=(1.0, 0.85, 0.1), line_width=2),
        "ends": _scene_actor(mesh.ends, color=(1.0, 1.0, 1.0), point_size=8),
    }
    actors["ends"].GetProperty().SetRenderPointsAsSpheres(True)
    for name, actor in actors.items():
        plotter.add_actor(actor, name=name, reset_camera=False, render=False, pickable=False)
    actors["grid"].SetVisibility(wireframe)
    actors["lines"].SetVisibility(line_of_action)
    actors["ends"].SetVisibility(line_of_action)
    return actors

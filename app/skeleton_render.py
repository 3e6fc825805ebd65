"""Drawing skeleton-driven frames: the bones with the muscles, offscreen or
in a Qt plotter, and rendering a played trajectory to PNG frames.

The muscles are drawn with the timeline's actors (:func:`widgets.scene_actors.add_scene_actors`
on a :class:`pipeline.playback.mesh.SceneMesh`), the bones as one lit,
bone-coloured actor on :class:`pipeline.skeleton.bones.BoneMeshes`.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from pipeline.playback.export import FrameWriter
from pipeline.playback.mesh import SceneMesh
from pipeline.skeleton.bones import BoneMeshes
from pipeline.skeleton.posing import SkeletonFrame

#: The bones' colour (ivory) under the headlight.
BONE_COLOUR = (0.89, 0.85, 0.76)


def add_bone_actor(plotter, bones: BoneMeshes):
    """Add the bones to a pyvista plotter as one actor reading ``bones.surface`` directly."""
    from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper

    mapper = vtkPolyDataMapper()
    mapper.SetInputData(bones.surface)
    mapper.ScalarVisibilityOff()
    actor = vtkActor()
    actor.SetMapper(mapper)
    prop = actor.GetProperty()
    prop.SetColor(*BONE_COLOUR)
    prop.SetInterpolationToGouraud()
    prop.SetAmbient(0.15)
    prop.SetDiffuse(0.8)
    prop.SetSpecular(0.1)
    plotter.add_actor(actor, name="bones", reset_camera=False, render=False, pickable=False)
    return actor


def skeleton_plotter(frame: SkeletonFrame, bones: BoneMeshes, *, size=(800, 600), plotter=None):
    """An offscreen plotter (or ``plotter``) drawing ``frame``'s muscles and
    the bones; returns it with the muscles' :class:`SceneMesh`."""
    import pyvista as pv

    from app.commands.render import BACKGROUND, use_headlight
    from widgets.scene_actors import add_scene_actors

    if plotter is None:
        plotter = pv.Plotter(off_screen=True, window_size=list(size))
    plotter.set_background(BACKGROUND[0], top=BACKGROUND[1])
    use_headlight(plotter)
    mesh = SceneMesh(frame.poses)
    add_scene_actors(plotter, mesh, line_of_action=False)
    add_bone_actor(plotter, bones)
    return plotter, mesh


def frame_view(plotter, frames: list[SkeletonFrame]) -> None:
    """A view from the model's side (OpenSim's ground: x forward, y up, z to
    the right) holding every frame's muscles with a margin."""
    points = np.vstack([f.poses.vertices.reshape(-1, 3) for f in frames])
    low, high = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (low + high)
    extent = float(np.linalg.norm(high - low))
    plotter.camera.focal_point = centre.tolist()
    plotter.camera.position = (centre + np.array([0.35 * extent, 0.1 * extent, 2.0 * extent])).tolist()
    plotter.camera.up = (0.0, 1.0, 0.0)
    margin = 0.2 * (high - low)
    plotter.reset_camera(bounds=np.stack([low - margin, high + margin], axis=1).ravel().tolist())


def render_skeleton_frames(
    frames: list[tuple[float, SkeletonFrame]], bones: BoneMeshes, out: str | Path, *, size=(800, 600), fps=30.0
) -> dict:
    """Render played skeleton frames offscreen into ``out`` (PNGs or an .mp4).

    Returns ``frames``, ``files``, ``seconds`` and ``fps`` (drawing and
    writing; the posing was done before).
    """
    start = time.perf_counter()
    plotter, mesh = skeleton_plotter(frames[0][1], bones, size=size)
    try:
        frame_view(plotter, [f for _, f in frames])
        writer = FrameWriter(out, fps=fps)
        for _, frame in frames:
            mesh.update(frame.poses)
            bones.update(frame.skeleton)
            plotter.render()
            writer.write(np.asarray(plotter.screenshot(return_img=True))[..., :3])
        files = writer.close()
    finally:
        plotter.close()
    seconds = time.perf_counter() - start
    return {"frames": len(files), "files": [str(f) for f in files], "seconds": seconds, "fps": len(files) / seconds}

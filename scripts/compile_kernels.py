"""Compile the muscle model's and the skeleton's numba kernels once, into
their on-disk cache.

``make`` runs this after installing, so the first pose in the workbench, the
CLI or a test loads the compiled loops instead of compiling them. It plays
two small synthetic muscles through the timeline's scene over the fidelity
benchmark's trajectories in both modes (stretch, flexes, patch rotations,
twist, keyframes), and poses them directly with end rotations, a bend tight
enough to cross and a given path: every branch that calls a kernel, with the
arrays each call gets (numba compiles once per kind of array). Then it
pushes a ring of vertices out of each kind of wrap object towards its centre
and measures the depths left, as a skeleton pose does (C-contiguous float64
vertices, centres and transforms), and takes the depths and normals the
tests compare with :func:`pipeline.skeleton.wrap.wrap_depth`.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial.transform import Rotation

from app.bench.fidelity import fidelity_trajectories
from pipeline.model.measures import measure, measure_stack
from pipeline.model.pose import pose
from pipeline.model.synthetic_library import make_oblique_muscle, make_synthetic_library
from pipeline.model.wireframe import build_wireframe
from pipeline.playback.scene import PlaybackParams, Scene
from pipeline.skeleton import kernels as skeleton_kernels
from pipeline.skeleton.posing import push_out_of_wraps
from pipeline.skeleton.wrap import KINDS, WrapObject, kernel_dimensions

#: One wrap object of each kind, mm.
WRAP_DIMENSIONS = {
    "cylinder": {"radius": 5.0, "length": 20.0},
    "sphere": {"radius": 5.0},
    "ellipsoid": {"radii": np.array([6.0, 5.0, 4.0])},
    "torus": {"inner_radius": 2.0, "outer_radius": 5.0},
}


def compile_skeleton_kernels() -> None:
    """A ring pressed on each kind of wrap object, as :meth:`SkeletonRig.frame
    <pipeline.skeleton.posing.SkeletonRig.frame>` presses and measures one."""
    theta = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
    centre = np.array([0.0, 0.0, 5.5])
    ring = centre + 3.0 * np.c_[np.cos(theta), np.zeros_like(theta), np.sin(theta)]
    centres = np.repeat(centre[None], len(ring), axis=0)
    for kind in KINDS:
        wrap = WrapObject("w", kind, "b", np.eye(4), WRAP_DIMENSIONS[kind])
        ground = np.eye(4)
        moved, _ = push_out_of_wraps(ring, [(wrap, ground)], centres)
        skeleton_kernels.deepest(moved, *kernel_dimensions(wrap), ground)
        skeleton_kernels.depth_normal(moved, *kernel_dimensions(wrap), ground)


def main() -> None:
    start = time.perf_counter()
    for muscle in (make_synthetic_library(2)[1], make_oblique_muscle()):
        for mode in ("default", "thesis"):
            scene = Scene([muscle], params=PlaybackParams(lat=12, long=10, mode=mode, frames=3))
            wf = scene.wireframe(muscle.name)
            for trajectory in fidelity_trajectories(wf.origin, wf.insertion).values():
                scene.set_trajectory(trajectory)
                for i in range(3):
                    measure_stack(scene.frame(i).poses)
        wf = build_wireframe(muscle, lat=12, long=10)
        line = wf.insertion - wf.origin
        axis = np.cross(line, np.eye(3)[np.argmin(np.abs(line))])
        turn = Rotation.from_rotvec(np.radians(120.0) * axis / np.linalg.norm(axis)).as_matrix()
        bent = wf.origin + turn @ line * 0.5
        for mode in ("default", "thesis"):
            measure(pose(wf, wf.origin, wf.origin + 0.8 * line, mode=mode))
            measure(pose(wf, wf.origin, bent, origin_rotation=turn.T, insertion_rotation=turn, mode=mode))
        middle = wf.origin + 0.5 * line + 0.1 * np.linalg.norm(line) * axis / np.linalg.norm(axis)
        measure(pose(wf, wf.origin, wf.insertion, path=np.array([wf.origin, middle, wf.insertion])))
    compile_skeleton_kernels()
    elapsed = time.perf_counter() - start
    print(f"compile_kernels: the model's and the skeleton's kernels are compiled and cached ({elapsed:.1f} s)")


if __name__ == "__main__":
    main()

"""Compile the muscle model's numba kernels once, into their on-disk cache.

``make`` runs this after installing, so the first pose in the workbench, the
CLI or a test loads the compiled loops instead of compiling them. It plays
two small synthetic muscles through the timeline's scene over the fidelity
benchmark's trajectories in both modes (stretch, flexes, patch rotations,
twist, keyframes), and poses them directly with end rotations, a bend tight
enough to cross and a given path: every branch that calls a kernel, with the
arrays each call gets (numba compiles once per kind of array).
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
    print(f"compile_kernels: the model's kernels are compiled and cached ({time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main()

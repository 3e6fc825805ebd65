"""Compile the muscle model's numba kernels once, into their on-disk cache.

``make`` runs this after installing, so the first pose in the workbench, the
CLI or a test loads the compiled loops instead of compiling them. It poses a
small synthetic muscle through each branch that calls a kernel: both modes,
end rotations, a given path, a bend tight enough to cross, and measures it.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.model.measures import measure
from pipeline.model.pose import pose
from pipeline.model.synthetic_library import make_oblique_muscle, make_synthetic_library
from pipeline.model.wireframe import build_wireframe


def main() -> None:
    start = time.perf_counter()
    for muscle in (make_synthetic_library(1)[0], make_oblique_muscle()):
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

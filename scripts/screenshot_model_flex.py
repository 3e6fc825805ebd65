"""Regenerate ``docs/screenshots/model-flex-before-after.png``: a real muscle
(Visible Human Female semitendinosus, ``shared/data/real-meshes``) sliced
with 20 planes along z and flexed 90 degrees about a joint a tenth of its
length from its insertion, posed in thesis mode (left) and default mode
(right), rendered offscreen with pyvista.

Run under ``xvfb-run -a python scripts/screenshot_model_flex.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyvista as pv
from scipy.spatial.transform import Rotation

from app.bench.model import find_real_meshes
from pipeline.model.measures import pose_mesh, self_intersecting_faces
from pipeline.model.pose import pose
from pipeline.model.wireframe import build_wireframe
from pipeline.slicing.auto import auto_slice

OUT = Path(__file__).resolve().parents[1] / "docs" / "screenshots" / "model-flex-before-after.png"
MUSCLE = "VHF_Left_Muscle_Semitendinosus_smooth.stl"
DEGREES = 90.0


def main() -> None:
    folder = find_real_meshes()
    if folder is None:
        raise SystemExit("no shared/data/real-meshes beside or above the checkout")
    source = pv.read(folder / MUSCLE).triangulate().clean()
    muscle = auto_slice(source, 20, axis=(0.0, 0.0, 1.0)).to_muscle("semitendinosus")
    wf = build_wireframe(muscle, lat=40, long=40)
    line = wf.insertion - wf.origin
    axis = np.cross(line, np.eye(3)[int(np.argmin(np.abs(line)))])
    axis /= np.linalg.norm(axis)
    pivot = wf.insertion - 0.1 * line
    r = Rotation.from_rotvec(np.radians(DEGREES) * axis).as_matrix()
    insertion = pivot + r @ (wf.insertion - pivot)
    rest = abs(pose_mesh(pose(wf, wf.origin, wf.insertion)).volume)
    plotter = pv.Plotter(off_screen=True, shape=(1, 2), window_size=(1400, 800), border=False)
    for column, mode in enumerate(("thesis", "default")):
        p = pose(wf, wf.origin, insertion, insertion_rotation=r, mode=mode)
        mesh = pose_mesh(p)
        change = 100.0 * (abs(mesh.volume) / rest - 1.0)
        folds = self_intersecting_faces(mesh)
        plotter.subplot(0, column)
        plotter.set_background("white")
        plotter.add_mesh(mesh, scalars="RGB", rgb=True, smooth_shading=True)
        plotter.add_mesh(pv.lines_from_points(p.centres), color="gold", line_width=3)
        plotter.add_text(
            f"{mode} mode: volume {change:+.1f}%, {folds} self-crossing faces",
            font_size=12,
            color="black",
        )
        plotter.view_vector(axis)
        plotter.reset_camera()
    plotter.link_views()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    plotter.screenshot(str(OUT))
    plotter.close()
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()

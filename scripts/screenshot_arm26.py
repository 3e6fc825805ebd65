"""Regenerate docs/screenshots/arm26-flexion.png: OpenSim's arm26 at 0, 65 and
130 degrees of elbow flexion with six synthetic library muscles riding its
six muscle paths, bones posed by OpenSim (run under xvfb-run; needs the
shared data beside the checkout)."""

import sys
from pathlib import Path

import numpy as np
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.bench.skeleton import arm26_rig, find_arm26  # noqa: E402
from app.skeleton_render import frame_view, skeleton_plotter  # noqa: E402
from pipeline.skeleton.bones import BoneMeshes  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "docs" / "screenshots" / "arm26-flexion.png"


def main() -> int:
    path = find_arm26()
    if path is None:
        print("arm26.osim is not in shared/data beside this checkout", file=sys.stderr)
        return 2
    rig = arm26_rig(path)
    frames = [rig.frame({"r_elbow_flex": angle}) for angle in (0.0, 65.0, 130.0)]
    bones = BoneMeshes(rig.model, max_triangles=None)
    plotter, mesh = skeleton_plotter(frames[0], bones, size=(520, 760))
    images = []
    try:
        frame_view(plotter, frames)
        for frame in frames:
            mesh.update(frame.poses)
            bones.update(frame.skeleton)
            plotter.render()
            images.append(np.asarray(plotter.screenshot(return_img=True))[..., :3])
    finally:
        plotter.close()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.hstack(images)).save(OUT)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

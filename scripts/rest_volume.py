"""Print how well the rest model holds each real muscle's volume, split
into the body and the tips.

Each mesh in ``shared/data/real-meshes`` is sliced as ``musclebench slice
MESH OUT.points --planes N --axis z`` does and built at each resolution.
Per muscle, plane count and resolution it prints, against the source mesh
(pyvista volumes):

- ``total``: the rest surface's volume (end caps included) against the mesh's;
- ``body``: the rest surface between the end planes (the slabs without the
  caps) against the mesh between the end planes;
- ``tips``: the model's two caps against the mesh's volume beyond each end
  plane (the closed piece of the mesh cut off by the plane nearest its
  centroid), and their error as a share of the mesh's volume.

Run ``python scripts/rest_volume.py --planes 10,20,30,40 --res 15,40,100``.
"""

from __future__ import annotations

import argparse

import numpy as np
import pyvista as pv

from app.bench.model import find_real_meshes
from pipeline.model.measures import pose_mesh
from pipeline.model.pose import pose_stack, stack_wireframes
from pipeline.model.slabs import slab_volumes
from pipeline.model.wireframe import build_wireframe
from pipeline.slicing.auto import auto_slice


def beyond_plane(mesh: pv.PolyData, point: np.ndarray, inward: np.ndarray) -> float:
    """Volume of the closed piece of ``mesh`` on the far side of the plane
    through ``point`` (``inward`` points into the body) nearest ``point``."""
    clipped = mesh.clip_closed_surface(normal=-inward, origin=point)
    if not clipped.n_points:
        return 0.0
    pieces = [p.extract_surface(algorithm="dataset_surface") for p in clipped.connectivity("all").split_bodies()]
    nearest = min(pieces, key=lambda p: float(np.linalg.norm(p.points - point, axis=1).min()))
    return abs(float(nearest.volume))


def split(mesh: pv.PolyData, muscle, res: int) -> dict:
    """Body, tips and total of one sliced muscle's rest model against its mesh."""
    volume = abs(float(mesh.volume))
    first, last = muscle.planes[0], muscle.planes[-1]
    line = last.centroid - first.centroid
    n0 = first.normal * np.sign(first.normal @ line)
    n1 = last.normal * np.sign(last.normal @ line)
    tips_source = np.array([beyond_plane(mesh, first.centroid, n0), beyond_plane(mesh, last.centroid, -n1)])
    wf = build_wireframe(muscle, lat=res, long=res)
    rest = pose_stack(stack_wireframes([wf]), wf.origin[None], wf.insertion[None])
    body = slab_volumes(
        rest.relative[:, :, 1:-1, 1:-1], rest.centres - rest.origins[:, None, :], rest.slice_normals, np.zeros((1, 2))
    )
    rel = wf.vertices[[0, -1]] - wf.centres[[0, -1], None]
    end_areas = 0.5 * np.einsum("sli,si->s", np.cross(rel, np.roll(rel, -1, axis=1)), wf.frames[[0, -1], 2])
    total = abs(float(pose_mesh(rest.poses[0]).volume))
    body_source = volume - tips_source.sum()
    return {
        "total_pct": 100.0 * (total / volume - 1.0),
        "body_pct": 100.0 * (float(body.sum()) / body_source - 1.0),
        "tips_source_mm3": tips_source,
        "tips_model_mm3": end_areas * wf.cap_heights / 3.0,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planes", default="20", help="plane counts, comma-separated")
    parser.add_argument("--res", default="40", help="resolutions (lat = long), comma-separated")
    args = parser.parse_args()
    folder = find_real_meshes()
    if folder is None:
        raise SystemExit("no shared/data/real-meshes beside or above the checkout")
    for path in sorted(folder.glob("*.stl")):
        mesh = pv.read(path).triangulate().clean()
        name = path.stem.removeprefix("VHF_Left_Muscle_").removesuffix("_smooth")
        for n in (int(v) for v in args.planes.split(",")):
            muscle = auto_slice(mesh, n, axis=(0.0, 0.0, 1.0)).to_muscle(name)
            for res in (int(v) for v in args.res.split(",")):
                r = split(mesh, muscle, res)
                tips_err = 100.0 * (r["tips_model_mm3"].sum() - r["tips_source_mm3"].sum()) / abs(mesh.volume)
                print(
                    f"{name:20s} planes {n:2d} {res:3d}x{res:<3d} total {r['total_pct']:+6.2f}%  "
                    f"body {r['body_pct']:+6.2f}%  tips mesh {r['tips_source_mm3'].round().tolist()} "
                    f"model {r['tips_model_mm3'].round().tolist()} mm3 ({tips_err:+.2f}% of the mesh)",
                    flush=True,
                )


if __name__ == "__main__":
    main()

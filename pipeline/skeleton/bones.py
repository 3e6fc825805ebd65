"""A skeleton model's bone meshes as one PolyData posed in place.

:class:`BoneMeshes` reads the meshes a model attaches to its frames (the
``.vtp`` files in its ``Geometry/`` folder), scaled as the model says, and
merges them into one :class:`pyvista.PolyData` whose points
:meth:`BoneMeshes.update` overwrites with each mesh's frame transform from a
:class:`~pipeline.skeleton.model.SkeletonPose`, so a view keeps one actor.
"""

from __future__ import annotations

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.skeleton.model import MM_PER_M, SkeletonModel, SkeletonPose


class BoneMeshes:
    """The model's bone meshes, merged.

    Attributes
    ----------
    surface : pyvista.PolyData
        All bones, in ground mm after :meth:`update`.
    missing : list of str
        Mesh files the model names that are not next to it (left out).

    Parameters
    ----------
    model : SkeletonModel
    pose : SkeletonPose, optional
        Where the bones start (default: the model at its defaults).
    max_triangles : int or None
        Bones with more triangles in all are decimated (``fast_simplification``,
        each bone by the same fraction) to about this many, so drawing them
        costs little next to the muscles; None keeps them whole.
    """

    def __init__(self, model: SkeletonModel, pose: SkeletonPose | None = None, *, max_triangles: int | None = 20_000):
        import pyvista as pv

        meshes, self._frames, self.missing = [], [], []
        for bone in model.bone_meshes:
            if bone.file is None:
                self.missing.append(bone.mesh_file)
                continue
            try:
                mesh = pv.read(bone.file)
            except Exception as exc:  # VTK raises several kinds for unreadable files
                raise MuscleBenchError(f"{bone.file}: expected a bone mesh pyvista reads, got {exc}") from exc
            mesh = mesh.extract_surface(algorithm=None) if not isinstance(mesh, pv.PolyData) else mesh
            mesh = mesh.triangulate()
            mesh.points = np.asarray(mesh.points, float) * np.asarray(bone.scale) * MM_PER_M
            meshes.append(mesh)
            self._frames.append(bone.frame)
        if not meshes:
            raise MuscleBenchError(f"{model.path}: expected bone meshes next to the model, found none")
        total = sum(m.n_cells for m in meshes)
        fraction = 1.0 if max_triangles is None or total <= max_triangles else max_triangles / total
        parts = []
        for mesh in meshes:
            if fraction < 1.0 and mesh.n_cells > 200:
                import fast_simplification

                points, faces = fast_simplification.simplify(
                    np.asarray(mesh.points, np.float32),
                    mesh.faces.reshape(-1, 4)[:, 1:].astype(np.int32),
                    target_reduction=1.0 - fraction,
                )
                mesh = pv.PolyData(points.astype(float), np.hstack([np.full((len(faces), 1), 3), faces]).ravel())
            mesh = mesh.compute_normals(cell_normals=False, split_vertices=False, auto_orient_normals=False)
            normals = np.asarray(mesh.point_data["Normals"], float)
            parts.append((np.asarray(mesh.points, float), mesh.faces.reshape(-1, 4), normals))
        offsets = np.cumsum([0] + [len(p[0]) for p in parts])
        faces = np.vstack([f + np.array([0, o, o, o]) for (_, f, _), o in zip(parts, offsets[:-1])])
        self._local = np.vstack([p[0] for p in parts])
        self._local_normals = np.vstack([p[2] for p in parts])
        self._ranges = list(zip(offsets[:-1], offsets[1:]))
        self.surface = pv.PolyData(self._local.copy(), faces.ravel())
        self.surface.point_data["Normals"] = self._local_normals.copy()
        self.surface.point_data.active_normals_name = "Normals"
        self._points = np.asarray(self.surface.points)
        self._normals = np.asarray(self.surface.point_data["Normals"])
        self.update(pose if pose is not None else model.pose())

    def update(self, pose: SkeletonPose) -> None:
        """Move every bone to its frame's transform in ``pose``."""
        for frame, (a, b) in zip(self._frames, self._ranges):
            t = pose.frames[frame]
            np.matmul(self._local[a:b], t[:3, :3].T, out=self._points[a:b])
            self._points[a:b] += t[:3, 3]
            np.matmul(self._local_normals[a:b], t[:3, :3].T, out=self._normals[a:b])
        self.surface.GetPoints().Modified()
        self.surface.GetPointData().GetNormals().Modified()

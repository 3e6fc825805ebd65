"""The meshes a view draws a :class:`~pipeline.playback.scene.Scene` with.

A :class:`SceneMesh` holds the merged surface and the lines of action as
:class:`pyvista.PolyData` whose points and normals are overwritten in place
each frame, so a view keeps one actor per layer for the whole playback.
Kept apart from the frame loop because only drawing and exporting need VTK.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence, cast

import numpy as np

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.model.measures import pose_mesh
from pipeline.model.pose import PoseStack, load_materials

if TYPE_CHECKING:
    from pipeline.playback.scene import CancelledFn, EndPaths, ProgressFn, Scene


def _check_cancel(cancelled: CancelledFn | None) -> None:
    if cancelled is not None and cancelled():
        raise CancelledError("export cancelled")


def actor_material() -> dict[str, float]:
    """Lighting coefficients of the muscle surface from thesis Table 4.1.

    The per-vertex colour (point data ``"RGB"``, the diffuse mix by tendon
    value) carries the muscle-to-tendon colour; VTK has one specular colour
    and power per actor, so these are the muscle material's (the tendon
    parts are a minority of each muscle). Shading is smooth from the model's
    own normals (point data ``"Normals"``), never recomputed by VTK.

    Returns
    -------
    dict
        ``ambient``, ``diffuse``, ``specular`` (0 to 1) and
        ``specular_power``, as :meth:`pyvista.Plotter.add_mesh` names them.
    """
    m = load_materials()["muscle"]
    diffuse = m["diffuse"]
    ambient_ratio = float(np.mean(m["ambient"]) / max(np.mean(diffuse), 1e-9))
    return {
        "ambient": float(np.clip(0.25 * ambient_ratio, 0.0, 1.0)),
        "diffuse": 0.85,
        "specular": float(np.clip(np.mean(m["specular"]), 0.0, 1.0)),
        "specular_power": float(m["shininess"]),
    }


class SceneMesh:
    """The merged surface of the chosen muscles and their lines of action,
    as PolyData overwritten in place by :meth:`update`.

    ``surface`` has the layout of :func:`pipeline.model.measures.pose_mesh` per
    muscle (LONG x LAT grid vertices, then the two end centres), muscles one
    after another; point data ``Normals``, ``tendon`` and ``RGB``.
    ``grid`` shares the surface's points and draws the wireframe: each
    slice's closed loop and each longitudinal strip. ``lines`` holds one
    polyline per muscle through its slice centres; ``ends`` the origins and
    insertions.

    Parameters
    ----------
    poses : PoseStack
        A frame's poses; fixes the number of muscles and the resolution.
    """

    def __init__(self, poses: PoseStack):
        import pyvista as pv

        self.n_muscles, self.n_long, self.n_lat = poses.vertices.shape[:3]
        per = [pose_mesh(p) for p in poses.poses]
        self.points_per_muscle = per[0].n_points
        faces = [
            m.faces.reshape(-1, 4)
            + np.array([0, k * self.points_per_muscle, k * self.points_per_muscle, k * self.points_per_muscle])
            for k, m in enumerate(per)
        ]
        self.surface = pv.PolyData(np.vstack([m.points for m in per]), np.vstack(faces).ravel())
        for key in ("Normals", "tendon", "RGB"):
            self.surface.point_data[key] = np.concatenate([m.point_data[key] for m in per])
        self.surface.point_data["muscle"] = np.repeat(np.arange(self.n_muscles, dtype=np.int32), self.points_per_muscle)
        self.surface.point_data.active_normals_name = "Normals"
        centres = poses.centres.reshape(-1, 3)
        cells = np.hstack(
            [
                np.full((self.n_muscles, 1), self.n_long),
                np.arange(self.n_muscles * self.n_long).reshape(self.n_muscles, self.n_long),
            ]
        )
        self.lines = pv.PolyData(centres.copy(), lines=cells.ravel())
        self.grid = pv.PolyData()
        self.grid.SetPoints(self.surface.GetPoints())
        self.grid.lines = _grid_lines(self.n_muscles, self.n_long, self.n_lat, self.points_per_muscle)
        self.ends = pv.PolyData(np.vstack([poses.origins, poses.insertions]))
        # Plain numpy views of the VTK arrays: writing through them costs no
        # per-call wrapper work; the arrays are marked modified once per frame.
        self._points = np.asarray(self.surface.points).reshape(self.n_muscles, self.points_per_muscle, 3)
        self._normals = np.asarray(self.surface.point_data["Normals"]).reshape(
            self.n_muscles, self.points_per_muscle, 3
        )
        self._centres = np.asarray(self.lines.points)
        self._ends = np.asarray(self.ends.points)
        self.update(poses)

    def matches(self, poses: PoseStack) -> bool:
        """Whether ``poses`` has this mesh's muscles count and resolution."""
        return poses.vertices.shape[:3] == (self.n_muscles, self.n_long, self.n_lat)

    def update(self, poses: PoseStack) -> None:
        """Overwrite points and normals with ``poses`` (same shape)."""
        if not self.matches(poses):
            raise MuscleBenchError(
                f"scene mesh: expected poses of shape {(self.n_muscles, self.n_long, self.n_lat)}, got "
                f"{poses.vertices.shape[:3]}"
            )
        grid = self.n_long * self.n_lat
        self._points[:, :grid] = poses.vertices.reshape(self.n_muscles, grid, 3)
        self._points[:, grid] = poses.cap_points[:, 0]
        self._points[:, grid + 1] = poses.cap_points[:, 1]
        self._normals[:, :grid] = poses.normals.reshape(self.n_muscles, grid, 3)
        self._normals[:, grid] = -poses.slice_normals[:, 0]
        self._normals[:, grid + 1] = poses.slice_normals[:, -1]
        # Only the two arrays that changed are marked: the mapper then
        # re-uploads their buffers and keeps the triangle index buffer.
        self.surface.GetPoints().Modified()
        self.surface.GetPointData().GetNormals().Modified()
        self._centres[:] = poses.centres.reshape(-1, 3)
        self.lines.GetPoints().Modified()
        n = self.n_muscles
        self._ends[:n] = poses.origins
        self._ends[n:] = poses.insertions
        self.ends.GetPoints().Modified()


def prepare_scene_mesh(
    scene: Scene, index: int = 0, *, progress: ProgressFn | None = None, cancelled: CancelledFn | None = None
) -> SceneMesh | None:
    """Build everything drawing ``scene`` needs after its resolution or its
    chosen muscles changed, off the GUI thread.

    Builds (and caches in ``scene``) each chosen muscle's wireframe, their
    stack, and a :class:`SceneMesh` of frame ``index``, or of the first frame
    the model can pose when that one is skipped. Building the wireframes of
    31 muscles takes about half a second, so a view runs this in a worker on
    a :meth:`Scene.snapshot` and then adopts the result
    (:meth:`Scene.adopt_wireframes`).

    Parameters
    ----------
    scene : Scene
        A scene nobody else is changing meanwhile (a snapshot).
    index : int
        The frame to draw first.
    progress, cancelled : callable, optional, keyword-only
        Worker callbacks; cancelling raises :class:`CancelledError`.

    Returns
    -------
    SceneMesh or None
        None when every frame is skipped.
    """
    names = scene.chosen
    for k, name in enumerate(names):
        _check_cancel(cancelled)
        scene.wireframe(name)
        if progress is not None:
            progress("building wireframes", (k + 1) / len(names))
    _check_cancel(cancelled)
    skipped = scene.skipped_frames()
    if skipped.all():
        return None
    index = min(max(int(index), 0), scene.params.frames - 1)
    if skipped[index]:
        index = int(np.argmin(skipped))
    return SceneMesh(cast(PoseStack, scene.frame(index).poses))


def _grid_lines(n_muscles: int, n_long: int, n_lat: int, stride: int) -> np.ndarray:
    """VTK line cells of the wireframe grids: per muscle, a closed loop per
    slice and an open strip per latitudinal index."""
    cells = []
    for m in range(n_muscles):
        index = m * stride + np.arange(n_long * n_lat).reshape(n_long, n_lat)
        loops = np.hstack([np.full((n_long, 1), n_lat + 1), index, index[:, :1]])
        strips = np.hstack([np.full((n_lat, 1), n_long), index.T])
        cells += [loops.ravel(), strips.ravel()]
    return np.concatenate(cells)


def path_polydata(paths: Sequence[EndPaths]):
    """The origin and insertion paths of muscles as polylines (two per muscle),
    with point data ``end`` (0 origin, 1 insertion)."""
    import pyvista as pv

    pts, cells, ends = [], [], []
    n = 0
    for p in paths:
        for k, track in enumerate((p.origins, p.insertions)):
            pts.append(track)
            cells.append(np.concatenate([[len(track)], n + np.arange(len(track))]))
            ends.append(np.full(len(track), k))
            n += len(track)
    if not pts:
        return pv.PolyData()
    mesh = pv.PolyData(np.vstack(pts), lines=np.concatenate(cells))
    mesh.point_data["end"] = np.concatenate(ends)
    return mesh

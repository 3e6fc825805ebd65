"""Playback: trajectories through the scene, skipped frames, in-place meshes, exports."""

import csv
import math

import numpy as np
import pytest

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.model.measures import pose_mesh
from pipeline.model.synthetic_library import make_synthetic_library
from pipeline.model.trajectory import Keyframe, write_keyframes_csv
from pipeline.playback.export import FrameWriter, export_measures_csv, export_vtp_series
from pipeline.playback.mesh import SceneMesh, path_polydata, prepare_scene_mesh
from pipeline.playback.scene import PlaybackParams, Scene, pose_frame

LIB = make_synthetic_library(3, planes=6, points_per_plane=16)


def small_scene(**kw):
    params = PlaybackParams(lat=8, long=7, frames=kw.pop("frames", 5))
    return Scene(LIB, params=params, **kw)


def meet_at(scene, path, zero_length, keyframes=3) -> str:
    """Give the scene's first muscle keyframes 0, 1, ... whose insertion sits on
    its origin at the ``zero_length`` ones, and its rest insertion at the others."""
    name = scene.chosen[0]
    wf = scene.wireframe(name)
    o, i = tuple(wf.origin), tuple(wf.insertion)
    keys = [Keyframe(k, o, o if k in zero_length else i) for k in range(keyframes)]
    scene.set_trajectory(str(write_keyframes_csv(path, keys)), name)
    return name


def test_stretch_positions_match_hand_computation():
    scene = small_scene(trajectory="stretch:1:0.5:loop")
    for name in scene.chosen:
        wf = scene.wireframe(name)
        paths = scene.end_paths(name)
        # 5 frames at t = 0, .25, .5, .75, 1: fraction 1, .75, .5, .75, 1 of the rest line
        for k, fraction in enumerate([1.0, 0.75, 0.5, 0.75, 1.0]):
            np.testing.assert_allclose(paths.origins[k], wf.origin, atol=1e-9)
            np.testing.assert_allclose(
                paths.insertions[k], wf.origin + fraction * (wf.insertion - wf.origin), atol=1e-9
            )
    frame = scene.frame(2)
    lengths = np.linalg.norm(frame.poses.insertions - frame.poses.origins, axis=1)
    rest = np.array([scene.wireframe(n).rest_length_mm for n in scene.chosen])
    np.testing.assert_allclose(lengths, 0.5 * rest, rtol=1e-9)


def test_flex_of_one_muscle_rotates_its_insertion_about_the_pivot():
    scene = small_scene()
    name = scene.chosen[1]
    wf = scene.wireframe(name)
    pivot = wf.origin
    scene.set_trajectory(f"flex:{pivot[0]},{pivot[1]},{pivot[2]}:0,0,1:90:loop", name)
    ins = scene.end_paths(name).insertions[2]  # t = 0.5: the full 90 degrees about +z
    rel = wf.insertion - pivot
    expected = pivot + np.array([-rel[1], rel[0], rel[2]])
    np.testing.assert_allclose(ins, expected, atol=1e-9)
    # the other muscles keep the scene's stretch
    other = scene.chosen[0]
    assert scene.trajectory_of(other) == "stretch:1:0.75:loop"
    # a new trajectory for all drops the muscle's own
    scene.set_trajectory("stretch:1:1.5")
    assert scene.trajectory_of(name) == "stretch:1:1.5"


def test_bad_trajectory_is_reported_and_nothing_changes():
    scene = small_scene()
    before = scene.end_paths(scene.chosen[0]).insertions.copy()
    with pytest.raises(MuscleBenchError, match="stretch:1:x"):
        scene.set_trajectory("stretch:1:x")
    np.testing.assert_array_equal(scene.end_paths(scene.chosen[0]).insertions, before)


def test_zero_length_frame_is_skipped_with_a_warning(tmp_path):
    scene = small_scene(frames=3)
    name = meet_at(scene, tmp_path / "k.csv", {1})
    assert scene.skipped_frames().tolist() == [False, True, False]
    frame = scene.frame(1)
    assert frame.skipped and frame.poses is None
    assert name in frame.warnings[0] and "skipped" in frame.warnings[0]
    series = scene.muscle_series(name, slices=[3])
    assert np.isnan(series["volume_mm3"][1]) and np.isfinite(series["volume_mm3"][[0, 2]]).all()
    assert series["skipped"].tolist() == [False, True, False]


def test_muscle_series_keeps_volume_and_matches_frames():
    scene = small_scene(trajectory="stretch:1:0.6")
    name = scene.chosen[0]
    series = scene.muscle_series(name, slices=[0, 3])
    np.testing.assert_allclose(series["volume_mm3"], series["volume_mm3"][0], rtol=1e-6)
    frame = scene.frame(2)
    k = scene.chosen.index(name)
    assert series["volume_mm3"][2] == pytest.approx(abs(pose_mesh(frame.poses.poses[k]).volume), rel=1e-9)
    assert series["length_mm"][2] == pytest.approx(frame.poses.lengths[k])
    assert series["chord_mm"][2] == pytest.approx(np.linalg.norm(frame.poses.insertions[k] - frame.poses.origins[k]))
    assert series["area 3"][2] > series["area 3"][0]  # shortening bulges the belly


def test_scene_mesh_update_matches_pose_mesh():
    scene = small_scene()
    mesh = SceneMesh(scene.frame(0).poses)
    frame = scene.frame(2)
    before = mesh.surface.points.copy()
    mesh.update(frame.poses)
    assert not np.allclose(before, mesh.surface.points)
    n = mesh.points_per_muscle
    for k, p in enumerate(frame.poses.poses):
        reference = pose_mesh(p)
        np.testing.assert_allclose(mesh.surface.points[k * n : (k + 1) * n], reference.points, atol=1e-9)
        np.testing.assert_allclose(
            mesh.surface.point_data["Normals"][k * n : (k + 1) * n], reference.point_data["Normals"], atol=1e-9
        )
    np.testing.assert_allclose(mesh.grid.points, mesh.surface.points)
    np.testing.assert_allclose(mesh.lines.points, frame.poses.centres.reshape(-1, 3))
    np.testing.assert_allclose(mesh.ends.points, np.vstack([frame.poses.origins, frame.poses.insertions]))


def test_scene_mesh_triangles_face_outward_so_back_faces_can_be_culled():
    """The view culls back faces: every triangle's winding normal must agree
    with the model's outward vertex normals, in a stretched pose too."""
    scene = small_scene(trajectory="stretch:1:0.6")
    mesh = SceneMesh(scene.frame(2).poses)
    tri = mesh.surface.faces.reshape(-1, 4)[:, 1:]
    p = mesh.surface.points[tri]
    winding = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    normals = mesh.surface.point_data["Normals"][tri].sum(axis=1)
    facing = np.einsum("ij,ij->i", winding, normals)
    assert len(facing) == 3 * (2 * 6 * 8 + 2 * 8)
    assert (facing > 0).all()


def test_update_marks_only_points_and_normals_modified():
    """A frame re-uploads points and normals; the triangles (cells) and the
    colours keep their modification time, so the index buffer is kept."""
    scene = small_scene()
    mesh = SceneMesh(scene.frame(0).poses)
    polys = mesh.surface.GetPolys().GetMTime()
    rgb = mesh.surface.GetPointData().GetArray("RGB").GetMTime()
    points = mesh.surface.GetPoints().GetMTime()
    mesh.update(scene.frame(1).poses)
    assert mesh.surface.GetPoints().GetMTime() > points
    assert mesh.surface.GetPolys().GetMTime() == polys
    assert mesh.surface.GetPointData().GetArray("RGB").GetMTime() == rgb


def test_prepare_scene_mesh_builds_in_a_snapshot_the_live_scene_adopts():
    scene = small_scene()
    scene.set_params(PlaybackParams(lat=9, long=6, frames=5))
    snapshot = scene.snapshot()
    mesh = prepare_scene_mesh(snapshot, 3)
    assert (mesh.n_muscles, mesh.n_long, mesh.n_lat) == (3, 6, 9)
    scene.adopt_wireframes(snapshot)
    for name in scene.chosen:  # taken over, not built again
        assert scene.wireframe(name) is snapshot.wireframe(name)
    np.testing.assert_allclose(mesh.surface.points[:54], scene.frame(3).poses.vertices[0].reshape(-1, 3))
    with pytest.raises(CancelledError):
        prepare_scene_mesh(scene.snapshot(), 0, cancelled=lambda: True)


def test_prepare_scene_mesh_uses_a_frame_that_can_be_posed(tmp_path):
    scene = small_scene(frames=3)
    meet_at(scene, tmp_path / "k.csv", {0})
    assert scene.frame(0).skipped
    mesh = prepare_scene_mesh(scene.snapshot(), 0)
    np.testing.assert_allclose(mesh.surface.points[:56], scene.frame(1).poses.vertices[0].reshape(-1, 3))
    meet_at(scene, tmp_path / "never.csv", {0, 1, 2})
    assert scene.skipped_frames().all()
    assert prepare_scene_mesh(scene.snapshot(), 0) is None


def test_resolution_and_choice_change_the_frame_shape():
    scene = small_scene()
    scene.set_params(PlaybackParams(lat=10, long=5, frames=5))
    scene.set_chosen([scene.chosen[1]])
    assert scene.frame(0).poses.vertices.shape == (1, 5, 10, 3)
    with pytest.raises(MuscleBenchError, match="unknown"):
        scene.set_chosen(["no such muscle"])
    with pytest.raises(MuscleBenchError, match="frame index"):
        scene.frame(5)


def test_frame_reuses_the_arrays_of_the_frame_it_is_given():
    scene = small_scene()
    fresh = scene.frame(3).poses
    previous = scene.frame(1).poses
    reused = scene.frame(3, out=previous).poses
    assert np.shares_memory(reused.vertices, previous.vertices)
    np.testing.assert_allclose(reused.vertices, fresh.vertices, atol=1e-12)
    np.testing.assert_allclose(reused.normals, fresh.normals, atol=1e-12)
    scene.set_params(PlaybackParams(lat=10, long=5, frames=5))
    other = scene.frame(3, out=reused).poses
    assert other.vertices.shape == (3, 5, 10, 3) and not np.shares_memory(other.vertices, reused.vertices)


def test_frame_inputs_pose_apart_from_the_scene_and_tell_a_changed_frame():
    scene = small_scene(trajectory="stretch:1:0.5")
    inputs = scene.frame_inputs(2)
    np.testing.assert_allclose(pose_frame(inputs).poses.vertices, scene.frame(2).poses.vertices, atol=1e-12)
    assert inputs.same_as(scene.frame_inputs(2))
    assert not inputs.same_as(scene.frame_inputs(3))
    scene.set_trajectory("stretch:1:0.8")
    assert not inputs.same_as(scene.frame_inputs(2))  # same stack, other ends
    scene.set_params(PlaybackParams(lat=5, long=4, frames=5))
    assert not inputs.same_as(scene.frame_inputs(2))
    assert pose_frame(inputs).poses.vertices.shape == (3, 7, 8, 3)  # the inputs keep their own stack


def test_params_are_validated():
    with pytest.raises(MuscleBenchError, match="lat"):
        PlaybackParams(lat=2)
    with pytest.raises(MuscleBenchError, match="mode"):
        PlaybackParams(mode="fast")
    with pytest.raises(MuscleBenchError, match="2 frames"):
        PlaybackParams(frames=1)


def test_vtp_series_opens_in_pyvista_with_every_step(tmp_path):
    import pyvista as pv

    scene = small_scene(frames=4, trajectory="stretch:1:0.5:loop")
    pvd = export_vtp_series(scene, tmp_path / "series")
    reader = pv.get_reader(str(pvd))
    assert len(reader.time_values) == 4
    np.testing.assert_allclose(reader.time_values, scene.times)
    bounds = []
    for k in range(4):
        reader.set_active_time_point(k)
        block = reader.read()
        mesh = block[0] if isinstance(block, pv.MultiBlock) else block
        assert mesh.n_points == 3 * (7 * 8 + 2)
        bounds.append(np.array(mesh.points))
    # t = 0, 1/3, 2/3, 1: the stretch goes there and back
    assert not np.allclose(bounds[0], bounds[1])
    np.testing.assert_allclose(bounds[1], bounds[2], atol=1e-5)
    np.testing.assert_allclose(bounds[0], bounds[3], atol=1e-5)


def test_measures_csv_has_a_row_per_frame_and_muscle(tmp_path):
    scene = small_scene(frames=3)
    path = export_measures_csv(scene, tmp_path / "m.csv")
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == 3 * 3
    for r in rows:
        k = int(r["frame"])
        assert float(r["chord_mm"]) == pytest.approx(scene.end_paths(r["muscle"]).lengths[k], rel=1e-6)
        assert float(r["length_mm"]) >= float(r["chord_mm"]) - 1e-6
        assert r["skipped"] == "0"
    series = {n: scene.muscle_series(n) for n in scene.chosen}
    for r in rows:
        assert float(r["volume_mm3"]) == pytest.approx(series[r["muscle"]]["volume_mm3"][int(r["frame"])], rel=1e-6)


def test_export_stops_when_cancelled(tmp_path):
    scene = small_scene(frames=5)
    with pytest.raises(CancelledError):
        export_vtp_series(scene, tmp_path / "s", cancelled=lambda: True)
    assert not list((tmp_path / "s").glob("*.pvd"))


def test_frame_writer_png_and_movie(tmp_path):
    images = [np.full((48, 64, 3), (40 * k, 10, 200 - 40 * k), np.uint8) for k in range(5)]
    png = FrameWriter(tmp_path / "png")
    for im in images:
        png.write(im)
    files = png.close()
    assert [f.name for f in files] == [f"frame_{k:04d}.png" for k in range(5)]
    from PIL import Image

    np.testing.assert_array_equal(np.asarray(Image.open(files[3])), images[3])

    movie = FrameWriter(tmp_path / "out.mp4", fps=10)
    for im in images:
        movie.write(im)
    assert movie.close() == [tmp_path / "out.mp4"]
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(tmp_path / "out.mp4"))
    meta = next(reader)
    decoded = [np.frombuffer(f, np.uint8).reshape(48, 64, 3) for f in reader]
    assert meta["size"] == (64, 48) and len(decoded) == 5
    assert abs(int(decoded[4][..., 0].mean()) - 160) < 12
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]


def test_path_polydata_has_two_tracks_per_muscle():
    scene = small_scene(frames=4)
    paths = path_polydata([scene.end_paths(n) for n in scene.chosen])
    assert paths.n_lines == 6 and paths.n_points == 24
    assert math.isclose(float(paths.point_data["end"].mean()), 0.5)

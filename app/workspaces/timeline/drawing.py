"""The timeline's drawing: the scene's meshes built in a worker and swapped
in, frames posed (the next one ahead on a thread while the current one
renders) and drawn, and the measure plots drawn in a worker.

:class:`TimelineDrawing` is mixed into
:class:`~app.workspaces.timeline.workspace.TimelineWorkspace`.
"""

from __future__ import annotations

import time

import numpy as np

from app.errors import error_dialog, show_error
from app.worker import run_task
from app.workspaces.timeline.jobs import plot_measures, prepare_drawing
from pipeline.errors import MuscleBenchError
from pipeline.playback.mesh import SceneMesh, path_polydata
from pipeline.playback.scene import Scene, pose_frame
from widgets.measure_plots import PlotPicture
from widgets.scene_actors import add_scene_actors


class TimelineDrawing:
    """Meshes, frames and plots of the timeline's scene."""

    # -- drawing ------------------------------------------------------------
    def _clear_actors(self) -> None:
        for name in ("muscles", "grid", "lines", "ends", "paths", "keys"):
            self.plotter.remove_actor(name, render=False)
        self.scene_mesh = None

    def _mesh_fits(self, mesh: SceneMesh | None = None) -> bool:
        """Whether ``mesh`` (default: the drawn one) has the scene's muscles and resolution."""
        m, p = self.scene_mesh if mesh is None else mesh, self.scene.params
        return m is not None and (m.n_muscles, m.n_long, m.n_lat) == (len(self.scene.chosen), p.long, p.lat)

    @property
    def preparing(self) -> bool:
        """Whether new wireframes and meshes are being built (the view holds its last frame)."""
        return self.prepare_task is not None

    def _prepare(self, index: int) -> None:
        """Build the scene's wireframes, mesh and the current muscle's plots
        in a worker, then swap them in (:meth:`_on_prepared`).

        The task has no Qt parent: the worker holds it until it ends, so a
        workspace closed meanwhile does not delete it under the worker; its
        slots then find it stale and do nothing."""
        self._cancel_prepare()
        name = self.current_muscle
        try:
            slices = self.plotted_slices() if self.slices_edit.text().strip() else None
        except MuscleBenchError:
            slices = None
        scene, snapshot = self.scene, self.scene.snapshot()
        task = run_task(prepare_drawing, snapshot, index, name, slices, self._plot_size())
        self.prepare_task = task
        task.finished.connect(lambda result: self._on_prepared(task, scene, snapshot, result))
        task.failed.connect(lambda exc: self._on_prepare_failed(task, exc))
        task.cancelledDone.connect(lambda: self._on_prepare_failed(task, None))
        task.progress.connect(
            lambda stage, f: self.statusText.emit(f"{stage}: {100 * f:.0f}%") if task is self.prepare_task else None
        )

    def _cancel_prepare(self) -> None:
        if self.prepare_task is not None:
            self.prepare_task.cancel()
            self.prepare_task = None

    def _on_prepared(self, task, scene: Scene, snapshot: Scene, result) -> None:
        """Swap in what a :meth:`_prepare` worker built, unless the scene
        changed again meanwhile (then a newer worker is running)."""
        if task is not self.prepare_task or scene is not self.scene or self._closed:
            return
        self.prepare_task = None
        mesh, plotted = result
        self.scene.adopt_wireframes(snapshot)
        if mesh is not None and not self._mesh_fits(mesh):
            self._prepare(self.bar.frame)
            return
        if plotted is not None and snapshot.params == self.scene.params and plotted[0] == self.current_muscle:
            self._cancel_plots()
            self._show_picture(plotted[1])
        else:
            self.refresh_plots()
        self.statusText.emit("")
        if mesh is None:
            self._clear_actors()
            self.plotter.render()
            self.bar.set_warning("every frame is skipped: some muscle's origin meets its insertion throughout")
            return
        self._build_actors(mesh)
        if self.bar.playing:
            return  # the bar's next tick draws it, once the event loop has had a turn between two long steps
        self.show_frame(self.bar.frame)

    def _on_prepare_failed(self, task, exc) -> None:
        if task is not self.prepare_task:
            return
        self.prepare_task = None
        if exc is not None:
            show_error(self, "Cannot build the muscles' meshes", exc)

    def _build_actors(self, mesh: SceneMesh) -> None:
        self._clear_actors()
        self.scene_mesh = mesh
        add_scene_actors(self.plotter, self.scene_mesh)
        self._apply_layers()
        if not self._camera_set:
            self.plotter.view_isometric()
            self.plotter.reset_camera()
            self._camera_set = True

    def _update_paths(self) -> None:
        self.plotter.remove_actor("paths", render=False)
        self.plotter.remove_actor("keys", render=False)
        if self.scene is None or not self.paths_box.isChecked():
            return
        paths = path_polydata([self.scene.end_paths(n) for n in self.scene.chosen])
        if paths.n_points:
            self.plotter.add_mesh(
                paths,
                name="paths",
                scalars="end",
                cmap=["#40c0ff", "#ff60c0"],
                line_width=2,
                show_scalar_bar=False,
                reset_camera=False,
                lighting=False,
            )
        name = self.current_muscle
        traj, keys = self._keyframes.get(name, (None, None))
        if keys and traj is self.scene.trajectory_of(name):
            pts = np.array([k.origin for k in keys] + [k.insertion for k in keys], float)
            self.plotter.add_points(
                pts, name="keys", color="white", point_size=12, render_points_as_spheres=True, reset_camera=False
            )

    def _on_layers_toggled(self, *_):
        self._apply_layers()
        self.plotter.render()

    def _apply_layers(self) -> None:
        """Show the layers the check boxes ask for (drawn at the next render)."""
        actors = self.plotter.actors
        if "grid" in actors:
            actors["grid"].SetVisibility(self.wireframe_box.isChecked())
        for name in ("lines", "ends"):
            if name in actors:
                actors[name].SetVisibility(self.line_box.isChecked())
        self._update_paths()

    def show_frame(self, index: int) -> None:
        """Pose and draw frame ``index``; a skipped frame keeps the last drawing
        and shows its warning on the timeline."""
        if self.scene is None or self._closed or self._nothing_checked:
            return
        if self.skeleton.active:
            self.skeleton.show_frame(index)
            return
        if self.prepare_task is not None:
            return
        if not self._mesh_fits():
            self._prepare(index)
            return
        start = time.perf_counter()
        try:
            inputs = self.scene.frame_inputs(min(index, self.scene.params.frames - 1))
            frame = self._take_ahead(inputs)
            if frame is None:
                reuse = None if self.last_frame is None else self.last_frame.poses
                frame = pose_frame(inputs, out=reuse)
            else:
                self.frames_posed_ahead += 1
        except MuscleBenchError as exc:
            self.bar.pause()
            show_error(self, "Cannot pose the frame", exc)
            return
        if frame.poses is not None:
            self.scene_mesh.update(frame.poses)
        model_s = time.perf_counter() - start
        self.last_frame = frame
        self.bar.set_warning(frame.warnings[0] if frame.warnings else "")
        self.plots.set_playhead(frame.time_s)
        if self.bar.playing and frame.poses is not None:
            self._pose_ahead(frame)
        else:
            self._cycle_start = None
        self.plotter.render()
        total_s = time.perf_counter() - start
        self.frameDrawn.emit(frame.index, model_s, total_s)

    def _pose_ahead(self, frame) -> None:
        """Start posing, into ``frame``'s arrays (the view has copied them),
        the frame the clock will have reached when this one is drawn: one
        frame's drawing time from now, as long as the last frame took."""
        now = time.perf_counter()
        cycle = now - self._cycle_start if self._cycle_start is not None else 1.0 / self.bar.nominal_fps
        self._cycle_start = now
        nxt = self.bar.frame_after(min(cycle, 0.5))
        if nxt is None or nxt == frame.index or nxt >= self.scene.params.frames:
            return
        inputs = self.scene.frame_inputs(nxt)
        self._ahead = (inputs, self._posing.submit(pose_frame, inputs, out=frame.poses))

    def _take_ahead(self, inputs):
        """The frame posed ahead if it is the one ``inputs`` asks for, else
        None; either way the worker is idle afterwards, so its arrays may be
        reused."""
        if self._ahead is None:
            return None
        ahead, future = self._ahead
        self._ahead = None
        try:
            frame = future.result()
        except MuscleBenchError:
            return None
        return frame if ahead.same_as(inputs) else None

    # -- plots --------------------------------------------------------------
    def plotted_slices(self) -> list[int]:
        """Slices whose areas are plotted: the edit's list, else origin, middle and insertion."""
        return self.plots_page.slices(self.scene.params.long)

    @property
    def plotting(self) -> bool:
        """Whether new plots are being drawn in a worker (the old ones stay shown)."""
        return self.plots_task is not None

    def _plot_size(self) -> tuple[int, int]:
        size = self.plots.picture_size()
        return size.width(), size.height()

    def refresh_plots(self) -> None:
        """Redraw the current muscle's curves over the whole timeline, in a
        worker (:func:`plot_measures`); the old plots stay until then."""
        name = self.current_muscle
        if name is None or self.scene is None:
            return
        with error_dialog(self, "Cannot plot the measures"):
            slices = self.plotted_slices()
            self._cancel_plots()
            task = run_task(plot_measures, self.scene.snapshot(), name, slices, self._plot_size())
            self.plots_task = task
            task.finished.connect(lambda picture: self._on_plotted(task, name, picture))
            task.failed.connect(lambda exc: self._on_plots_failed(task, exc))
            task.cancelledDone.connect(lambda: self._on_plots_failed(task, None))

    def _cancel_plots(self) -> None:
        if self.plots_task is not None:
            self.plots_task.cancel()
            self.plots_task = None

    def _on_plotted(self, task, name: str, picture: PlotPicture) -> None:
        if task is not self.plots_task or self._closed:
            return
        self.plots_task = None
        if name == self.current_muscle:
            self._show_picture(picture)

    def _show_picture(self, picture: PlotPicture) -> None:
        """Show new plots; draw them again when the plots' size changed since they were asked for."""
        self.plots.set_picture(picture)
        self.plots.set_playhead(self.bar.time_s)
        if tuple(picture.image.shape[1::-1]) != self._plot_size():
            self.refresh_plots()

    def _on_plots_failed(self, task, exc) -> None:
        if task is not self.plots_task:
            return
        self.plots_task = None
        if exc is not None:
            show_error(self, "Cannot plot the measures", exc)

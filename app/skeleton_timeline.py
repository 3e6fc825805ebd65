"""The timeline's skeleton mode: an OpenSim model drives the library.

:class:`SkeletonController` gives the timeline the model picker, coordinate
sliders and muscle map (:class:`widgets.skeleton_panel.SkeletonPanel`, in
its own side tab beside the trajectory panel). With a model open the trajectory form offers the types
that drive coordinates; *Apply* attaches the chosen muscles by the map and
poses every frame in a worker (progress and Cancel in the panel), and the
view then plays those frames with the model's bones, posed by OpenSim.
Without a model the timeline is as before. Every step is a pipeline call
(:mod:`pipeline.skeleton`), as the CLI's ``--osim`` makes them.
"""

from __future__ import annotations

from PySide6.QtWidgets import QFileDialog, QGroupBox, QLabel, QProgressBar, QPushButton, QVBoxLayout

from app.errors import show_error
from app.skeleton_render import add_bone_actor, frame_view
from app.worker import run_task
from pipeline.errors import MuscleBenchError
from pipeline.playback.mesh import SceneMesh
from pipeline.skeleton.bones import BoneMeshes
from pipeline.skeleton.model import load_model
from pipeline.skeleton.posing import build_rig, play_skeleton
from widgets.scene_actors import add_scene_actors
from widgets.skeleton_panel import SkeletonPanel


def _load(path, *, progress, cancelled):
    """A model and its bones (reading the meshes takes a second)."""
    progress("loading the model", 0.1)
    model = load_model(path)
    progress("reading the bones", 0.5)
    return model, BoneMeshes(model)


def _play(library, model, mapping, trajectory, frames, lat, long, mode, *, progress, cancelled):
    progress("attaching the muscles", 0.0)
    rig = build_rig(library, model, mapping, lat=lat, long=long, mode=mode)
    return rig, [f for _, f in play_skeleton(rig, trajectory, frames, progress=progress, cancelled=cancelled)]


class SkeletonController:
    """The skeleton part of a timeline workspace ``ws`` (see the module docstring).

    The workspace gives it its form (``ws.trajectory_form``), plotter,
    timeline bar, scene and parameters, and asks it to :meth:`apply` and
    :meth:`show_frame` while :attr:`active`.
    """

    def __init__(self, ws):
        self.ws = ws
        self.model = None
        self.bones: BoneMeshes | None = None
        self.rig = None
        self.frames: list = []
        self.mesh: SceneMesh | None = None
        self.task = None
        self.panel = SkeletonPanel(ws)
        self.progress = QProgressBar(ws)
        self.progress.setRange(0, 1000)
        self.cancel_button = QPushButton("Cancel", ws)
        self.cancel_button.setEnabled(False)
        self.status = QLabel(ws)
        self.status.setWordWrap(True)
        self.box = QGroupBox("OpenSim model", ws)
        v = QVBoxLayout(self.box)
        for w in (self.panel, self.progress, self.cancel_button, self.status):
            v.addWidget(w)
        self.panel.openRequested.connect(self._on_open_clicked)
        self.panel.closeRequested.connect(self.close_model)
        self.panel.coordinatesChanged.connect(self._on_coordinates)
        self.panel.mapChanged.connect(lambda *_: self._stale("the map changed: Apply to attach again"))
        self.cancel_button.clicked.connect(self.cancel)

    @property
    def active(self) -> bool:
        """Whether the view plays skeleton frames."""
        return bool(self.frames)

    # -- model ----------------------------------------------------------------
    def _on_open_clicked(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self.ws, "OpenSim model", "", "OpenSim models (*.osim)")
        if path:
            self.open_model(path)

    def open_model(self, path) -> None:
        """Load a model and its bones in a worker."""
        self._start(run_task(_load, path), "Opening the model", self._on_loaded)

    def _on_loaded(self, result) -> None:
        self.model, self.bones = result
        self.frames, self.rig = [], None
        library = list(self.ws.scene.muscles) if self.ws.scene is not None else []
        self.panel.set_model(self.model, library)
        self.ws.trajectory_form.set_drives("coordinates")
        self.ws.trajectory_form.set_coordinates([c.name for c in self.model.coordinates])
        missing = f"; bone meshes not found: {', '.join(self.bones.missing)}" if self.bones.missing else ""
        self.status.setText(f"{self.model.path.name} open: map the muscles, choose a trajectory, Apply{missing}")
        self._draw_bones()

    def close_model(self) -> None:
        """Back to trajectories of the muscles' own ends."""
        self.cancel()
        self.model, self.bones, self.rig, self.frames, self.mesh = None, None, None, [], None
        self.panel.set_model(None, [])
        self.ws.trajectory_form.set_drives("ends")
        for name in ("bones", "muscles", "grid", "lines", "ends"):
            self.ws.plotter.remove_actor(name, render=False)
        self.ws.scene_mesh = None
        self.status.setText("")
        self.ws.show_frame(self.ws.bar.frame)

    def set_library(self, names: list[str]) -> None:
        """The workspace's library changed: the map lists its muscles."""
        if self.model is not None:
            self.panel.set_library(names, self.panel.mapping())
            self._stale("the library changed: Apply to attach it")

    # -- playing ------------------------------------------------------------------
    def apply(self) -> None:
        """Attach the checked muscles by the map and pose every frame of the form's trajectory (a worker)."""
        ws = self.ws
        if self.model is None:
            raise MuscleBenchError("skeleton: expected a model open, got none")
        if ws.scene is None:
            raise MuscleBenchError("skeleton: expected a library loaded, got none")
        trajectory = ws.trajectory_form.trajectory()
        for name in trajectory.at(0.0):
            self.model.coordinate(name)
        library = [ws.scene.muscles[n] for n in ws.checked_muscles()]
        p = ws.scene.params
        task = run_task(_play, library, self.model, self.panel.mapping(), trajectory, p.frames, p.lat, p.long, p.mode)
        self._start(task, f"Posing {p.frames} frames of {trajectory.spec}", self._on_played)
        ws.trajectory_label.setText(f"skeleton: {trajectory.spec}")

    def _on_played(self, result) -> None:
        self.rig, self.frames = result
        ws = self.ws
        ws._cancel_prepare()
        for name in ("muscles", "grid", "lines", "ends", "paths", "keys"):
            ws.plotter.remove_actor(name, render=False)
        self.mesh = SceneMesh(self.frames[0].poses)
        add_scene_actors(ws.plotter, self.mesh, wireframe=ws.wireframe_box.isChecked())
        ws.scene_mesh = None
        self._draw_bones()
        frame_view(ws.plotter, self.frames)
        names = ", ".join(f"{a.library} on {a.muscle} (x{a.scale:.2f})" for a in self.rig.attachments)
        self.status.setText(f"attached {names}")
        self.show_frame(ws.bar.frame)

    def _draw_bones(self) -> None:
        if self.bones is None:
            return
        self.ws.plotter.remove_actor("bones", render=False)
        add_bone_actor(self.ws.plotter, self.bones)
        self.bones.update(self.model.pose(self.panel.coordinates()))
        self.ws.plotter.render()

    def show_frame(self, index: int) -> None:
        """Draw skeleton frame ``index`` (the bones, the muscles, the sliders)."""
        if not self.frames:
            return
        frame = self.frames[min(index, len(self.frames) - 1)]
        self.mesh.update(frame.poses)
        self.bones.update(frame.skeleton)
        self.panel.blockSignals(True)
        self.panel.set_coordinates(frame.values)
        self.panel.blockSignals(False)
        self.ws.bar.set_warning(frame.warnings[0] if frame.warnings else "")
        self.ws.plotter.render()

    def _on_coordinates(self, values: dict) -> None:
        """A slider moved: pose the bones there, and the muscles when attached."""
        if self.model is None:
            return
        try:
            if self.rig is not None and self.mesh is not None:
                frame = self.rig.frame(values)
                self.mesh.update(frame.poses)
                self.bones.update(frame.skeleton)
            else:
                self.bones.update(self.model.pose(values))
        except MuscleBenchError as exc:
            self.status.setText(str(exc))
            return
        self.ws.plotter.render()

    def _stale(self, message: str) -> None:
        if self.frames:
            self.status.setText(message)

    # -- tasks --------------------------------------------------------------------
    def _start(self, task, what: str, done) -> None:
        self.cancel()
        self.task = task
        self.progress.setValue(0)
        self.status.setText(f"{what}...")
        self.cancel_button.setEnabled(True)
        task.progress.connect(
            lambda stage, f: (
                (self.progress.setValue(int(1000 * f)), self.status.setText(f"{stage}: {100 * f:.0f}%"))
                if task is self.task
                else None
            )
        )
        task.finished.connect(lambda result: self._finish(task, done, result))
        task.failed.connect(lambda exc: self._finish(task, None, exc))
        task.cancelledDone.connect(lambda: self._finish(task, None, None))

    def _finish(self, task, done, result) -> None:
        if task is not self.task:
            return
        self.task = None
        self.cancel_button.setEnabled(False)
        self.progress.setValue(1000 if done is not None else 0)
        if done is not None:
            done(result)
        elif isinstance(result, BaseException):
            self.status.setText("")
            show_error(self.ws, "Skeleton", result)
        else:
            self.status.setText("cancelled")

    def cancel(self) -> None:
        if self.task is not None:
            self.task.cancel()
            self.task = None
            self.cancel_button.setEnabled(False)

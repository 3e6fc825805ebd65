"""The timeline's actions on its library, model settings and trajectories.

:class:`TimelineController` is mixed into
:class:`~app.workspaces.timeline.workspace.TimelineWorkspace`: it holds the
:class:`~pipeline.playback.scene.Scene` and changes it through one pipeline
call per action, then asks the drawing side
(:class:`~app.workspaces.timeline.drawing.TimelineDrawing`) to show it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6.QtWidgets import QFileDialog

from app.errors import error_dialog
from pipeline.errors import MuscleBenchError
from pipeline.io.points import read_library
from pipeline.model.synthetic_library import write_synthetic_library
from pipeline.model.trajectory import Keyframe, keyframe_trajectory
from pipeline.playback.scene import DEFAULT_TRAJECTORY, PlaybackParams, Scene

#: Keyframes the editor starts from when a muscle's trajectory is not keyframes.
SEED_KEYFRAMES = 5


class TimelineController:
    """Library, settings, trajectory and keyframe actions of the timeline."""

    # -- library ------------------------------------------------------------
    def load_library(self, path: str | Path) -> bool:
        """Load a ``.points`` file or folder; broken files are listed with their errors.
        True when at least one muscle loaded."""
        path = Path(path)
        loaded = False
        with error_dialog(self, "Cannot load the library", wait_cursor=True):
            muscles, broken = read_library(path)
            self.library_path = path
            self.broken = broken
            self.library_panel.show_library(path, muscles, broken)
            self._nothing_checked = not muscles
            self._clear_actors()
            self._keyframes.clear()
            self.scene = Scene(muscles, params=self._params(), trajectory=DEFAULT_TRAJECTORY) if muscles else None
            self._camera_set = False
            self.skeleton.set_library([m.name for m in muscles])
            if self.scene is not None:
                self.trajectory_panel.set_targets(self.scene.muscles)
                self.trajectory_panel.show_trajectory(None, DEFAULT_TRAJECTORY)
                self._prepare(self.bar.frame)
            loaded = self.scene is not None
        self._update_enabled()
        return loaded

    def make_synthetic_library(self, folder: str | Path) -> bool:
        """Write the 31-muscle synthetic library into ``folder`` and load it."""
        ok = False
        with error_dialog(self, "Cannot write the synthetic library", wait_cursor=True):
            write_synthetic_library(folder)
            ok = True
        return ok and self.load_library(folder)

    def _check_all(self, checked: bool) -> None:
        self.library_panel.set_all_checked(checked)
        self._on_muscle_item_changed(None)

    def checked_muscles(self) -> list[str]:
        return self.library_panel.checked()

    def set_checked_muscles(self, names) -> None:
        """Check exactly ``names`` (for scripts and tests)."""
        self.library_panel.set_checked(names)
        self._on_muscle_item_changed(None)

    @property
    def current_muscle(self) -> str | None:
        """The highlighted muscle of the list (plots and keyframes follow it)."""
        item = self.muscle_list.currentItem()
        if self.scene is None or item is None or item.text() not in self.scene.muscles:
            return None
        return item.text()

    def _on_open_clicked(self) -> None:
        path = QFileDialog.getExistingDirectory(self, "Open a folder of .points files")
        if path:
            self.load_library(path)

    def _on_synthetic_clicked(self) -> None:
        default = self.document.study.root / "synthetic-library"
        try:
            default.mkdir(exist_ok=True)  # the dialog can only choose a folder that exists
        except OSError:
            default = self.document.study.root
        path = QFileDialog.getExistingDirectory(self, "Folder for the synthetic library (31 muscles)", str(default))
        if path:
            self.make_synthetic_library(path)

    def _on_document_points_changed(self, _muscle: str) -> None:
        """Reload the study's library after an export, when it is the one shown (or none is)."""
        study_dir = Path(self.document.study.points_dir).resolve()
        if self.library_path is None or Path(self.library_path).resolve() == study_dir or self.scene is None:
            self.load_library(study_dir)

    # -- settings -----------------------------------------------------------
    def _params(self) -> PlaybackParams:
        return self.model_panel.params(self.bar.nominal_fps)

    def _on_settings_changed(self, *_):
        if self.scene is None:
            return
        with error_dialog(self, "Cannot change the settings", wait_cursor=True):
            self.scene.set_params(self._params())
            if self.bar.n_frames != self.scene.params.frames:
                self.bar.set_timeline(self.scene.params.frames)
            if self._mesh_fits():
                self.refresh_plots()
                self.show_frame(self.bar.frame)
            else:
                self._prepare(self.bar.frame)

    def _on_muscle_item_changed(self, _item) -> None:
        if self.scene is None:
            return
        names = self.checked_muscles()
        self._nothing_checked = not names
        if not names:
            self._cancel_prepare()
            self._clear_actors()
            self.plotter.render()
            self.statusText.emit("no muscle chosen")
            return
        with error_dialog(self, "Cannot choose the muscles"):
            self.scene.set_chosen(names)
            if self._mesh_fits():
                self.show_frame(self.bar.frame)
            else:
                self._prepare(self.bar.frame)

    def _on_current_muscle_changed(self) -> None:
        self.refresh_plots()
        self._show_keyframes_of_current()
        if self.paths_box.isChecked():
            self._update_paths()
            self.plotter.render()

    # -- trajectories -------------------------------------------------------
    def trajectory_choice(self):
        """The trajectory the form describes, built per muscle about its own rest ends."""
        return self.trajectory_panel.choice()

    def apply_trajectory(self, trajectory, muscle: str | None = None, *, refill_editor: bool = True) -> bool:
        """Give ``muscle`` (None: all) a trajectory spec or Trajectory; True when applied."""
        ok = False
        with error_dialog(self, "Cannot apply the trajectory", wait_cursor=True):
            if self.scene is None:
                raise MuscleBenchError("trajectory: expected a library loaded, got none")
            self.scene.set_trajectory(trajectory, muscle)
            text = trajectory if isinstance(trajectory, str) else getattr(trajectory, "spec", "keyframes")
            self.trajectory_panel.show_trajectory(muscle, text)
            self.refresh_plots()
            if refill_editor:
                self._show_keyframes_of_current()
            self._update_paths()
            self.show_frame(self.bar.frame)
            ok = True
        return ok

    def _on_apply_clicked(self) -> None:
        with error_dialog(self, "Cannot apply the trajectory"):
            if self.skeleton.model is not None:
                self.skeleton.apply()
                return
            self.apply_trajectory(self.trajectory_choice(), self.trajectory_panel.target())

    def _on_csv_browse_clicked(self, field: str) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Keyframe CSV", "", "CSV files (*.csv)")
        if path:
            self.trajectory_form.set_value(field, path)

    def _on_edit_keys_clicked(self) -> None:
        self._show_keyframes_of_current()
        self.side_tabs.setCurrentIndex(1)

    def _show_keyframes_of_current(self) -> None:
        """Fill the editor from the current muscle's trajectory: its keyframes,
        or :data:`SEED_KEYFRAMES` samples of its path."""
        name = self.current_muscle
        if name is None:
            return
        self.keyframe_label.setText(f"Keyframes of: {name}")
        self.keyframe_editor.set_keyframes(self.seed_keyframes(name))

    def seed_keyframes(self, name: str) -> list[Keyframe]:
        """Keyframes that reproduce (or sample) muscle ``name``'s trajectory."""
        traj = self.scene.trajectory_of(name)
        if traj is self._keyframes.get(name, (None,))[0]:
            return list(self._keyframes[name][1])
        paths = self.scene.end_paths(name)
        rows = np.linspace(0, len(paths.origins) - 1, SEED_KEYFRAMES).round().astype(int)
        times = self.scene.times
        return [
            Keyframe(
                time=float(times[r]),
                origin=tuple(map(float, paths.origins[r])),
                insertion=tuple(map(float, paths.insertions[r])),
            )
            for r in rows
        ]

    def _on_keyframes_changed(self, keyframes: list) -> None:
        name = self.current_muscle
        if name is None:
            return
        traj = keyframe_trajectory(keyframes, spec=f"keyframes of {name}")
        self._keyframes[name] = (traj, list(keyframes))
        self.apply_trajectory(traj, name, refill_editor=False)

    def _on_keyframes_load(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Load keyframes", "", "CSV files (*.csv)")
        if path:
            with error_dialog(self, "Cannot load the keyframes"):
                self.keyframe_editor.load_csv(path)

    def _on_keyframes_save(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Save keyframes", "keyframes.csv", "CSV files (*.csv)")
        if path:
            with error_dialog(self, "Cannot save the keyframes"):
                self.keyframe_editor.save_csv(path)
                self.document.message.emit(f"keyframes saved to {path}")

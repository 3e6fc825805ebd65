"""The timeline: a ``.points`` library played through the muscle model.

Left, the library (the study's ``points/`` folder, any folder, or a
synthetic one made on demand), its muscles with check boxes and its broken
files with their errors, the model settings (LATITUDINAL / LONGITUDINAL
resolution, thesis or default mode, frames) that apply at once, and the
trajectory of all muscles or of the current one. Centre, the posed muscles
in a 3D view with the Table 4.1 materials, optional wireframe, lines of
action and origin/insertion paths, over a timeline bar. Right, plots of the
current muscle's measures that follow the playhead, the keyframe editor,
and the exports.

Every frame comes from :class:`pipeline.playback.scene.Scene`; the view's
PolyData are overwritten in place (:class:`pipeline.playback.scene.SceneMesh`), so
a frame costs one pose of every muscle, one upload of points and normals and
one render. During playback the next frame is posed on a worker thread while
the current one renders (VTK releases Python's lock while it draws), so the
model's share of a frame overlaps the drawing. When the resolution or the
chosen muscles change, the new wireframes and meshes (half a second for 31
muscles) are built in a worker while the view keeps its last frame, then
swapped in (:func:`pipeline.playback.scene.prepare_scene_mesh`). PNG and movie
exports render on the GUI thread one frame per timer tick and hand the
images to a writer in a worker; the ``.vtp`` series and the measures CSV run
wholly in a worker. Both show progress and Cancel.
"""

from __future__ import annotations

import queue
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtGui import QAction, QBrush, QColor, QKeySequence
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QListWidget,
    QListWidgetItem,
    QMenu,
    QProgressBar,
    QPushButton,
    QSpinBox,
    QSplitter,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from app.commands.render import add_scene_actors
from app.document import StudyDocument
from app.errors import error_dialog, show_error
from app.worker import run_task
from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.io.points import read_library
from pipeline.model.synthetic_library import write_synthetic_library
from pipeline.model.trajectory import Keyframe, keyframe_trajectory
from pipeline.playback.scene import (
    DEFAULT_TRAJECTORY,
    FrameWriter,
    PlaybackParams,
    Scene,
    SceneMesh,
    export_measures_csv,
    export_vtp_series,
    path_polydata,
    pose_frame,
    prepare_scene_mesh,
)
from widgets.keyframe_editor import KeyframeEditor
from widgets.measure_plots import MeasurePlots, PlotPicture, render_measure_plots
from widgets.mesh_view import MeshView
from widgets.timeline_bar import TimelineBar

#: Wait between two exported frames, ms (the GUI's other work runs in between).
EXPORT_TICK_MS = 1
#: Keyframes the editor starts from when a muscle's trajectory is not keyframes.
SEED_KEYFRAMES = 5
ALL_MUSCLES = "All muscles"


def _spec_floats(text: str, count: int, what: str) -> str:
    parts = [p for p in text.replace(" ", "").split(",") if p]
    if len(parts) != count:
        raise MuscleBenchError(f"trajectory: expected {what} as {count} comma-separated numbers, got {text!r}")
    return ",".join(parts)


def default_plotted_slices(n_long: int) -> list[int]:
    """Slices plotted when the user names none: origin, middle and insertion."""
    return sorted({0, n_long // 2, n_long - 1})


def plot_measures(
    scene: Scene, muscle: str, slices: list[int] | None, size_px: tuple[int, int], *, progress=None, cancelled=None
) -> PlotPicture:
    """Worker: ``muscle``'s measures over the whole timeline (areas of
    ``slices``, None: the default ones), drawn as a picture of ``size_px``."""
    if slices is None:
        slices = default_plotted_slices(scene.params.long)
    series = scene.muscle_series(muscle, slices=slices)
    if cancelled is not None and cancelled():
        raise CancelledError("plots cancelled")
    return render_measure_plots(
        series["times"],
        title=muscle,
        length_mm=series["length_mm"],
        volume_mm3=series["volume_mm3"],
        muscle_volume_mm3=series["muscle_volume_mm3"],
        areas_mm2={f"slice {k}": series[f"area {k}"] for k in slices},
        skipped=series["skipped"],
        size_px=size_px,
    )


def _prepare_drawing(
    scene: Scene,
    index: int,
    muscle: str | None,
    slices: list[int] | None,
    size_px: tuple[int, int],
    *,
    progress,
    cancelled,
):
    """Worker: the scene mesh of ``scene`` at frame ``index`` and, for the
    plots, ``(muscle, picture)`` (None without a muscle)."""
    mesh = prepare_scene_mesh(scene, index, progress=progress, cancelled=cancelled)
    if muscle is None:
        return mesh, None
    return mesh, (muscle, plot_measures(scene, muscle, slices, size_px, cancelled=cancelled))


def _write_frames(frames: queue.Queue, writer: FrameWriter, total: int, *, progress, cancelled) -> list[Path]:
    """Worker: write the images put on ``frames`` until ``None``; abort on cancel."""
    try:
        while True:
            image = frames.get()
            if image is None:
                break
            if cancelled():
                raise CancelledError("export cancelled")
            writer.write(image)
            progress("writing frames", writer.count / total)
        if cancelled():
            raise CancelledError("export cancelled")
        return writer.close()
    except BaseException:
        writer.abort()
        raise


class TimelineWorkspace(QWidget):
    """Play a muscle library through the model, plot it and export it."""

    title = "Timeline"
    statusText = Signal(str)
    #: A frame was drawn: (frame index, model seconds, total seconds).
    frameDrawn = Signal(int, float, float)

    def __init__(self, document: StudyDocument, parent: QWidget | None = None):
        super().__init__(parent)
        self.document = document
        self.scene: Scene | None = None
        self.scene_mesh: SceneMesh | None = None
        self.library_path: Path | None = None
        self.broken: list = []
        self.last_frame = None
        #: Poses the next frame of a playback while the current one renders.
        self._posing = ThreadPoolExecutor(max_workers=1, thread_name_prefix="pose-ahead")
        #: (inputs, future) of the frame being posed ahead, or None.
        self._ahead = None
        #: Frames drawn from poses made ahead (the rest were posed when asked for).
        self.frames_posed_ahead = 0
        self._cycle_start: float | None = None
        self._keyframes: dict[str, tuple[object, list[Keyframe]]] = {}
        self.export_task = None
        self.prepare_task = None
        self.plots_task = None
        self._nothing_checked = False
        self._export_timer: QTimer | None = None
        self._camera_set = False
        self._closed = False
        self._build()
        self._connect()
        self.load_library(document.study.points_dir)

    # -- layout -------------------------------------------------------------
    def _build(self) -> None:
        self.library_label = QLabel("(no library)", self)
        self.library_label.setWordWrap(True)
        self.study_button = QPushButton("Study library", self)
        self.open_button = QPushButton("Open folder...", self)
        self.synthetic_button = QPushButton("Make synthetic library (31 muscles)", self)
        self.muscle_list = QListWidget(self)
        self.all_button = QPushButton("All", self)
        self.none_button = QPushButton("None", self)
        self.broken_label = QLabel(self)
        self.broken_label.setWordWrap(True)
        self.broken_label.setStyleSheet("color: #c03030;")

        library_box = QGroupBox("Library", self)
        lib = QVBoxLayout(library_box)
        lib.addWidget(self.library_label)
        row = QHBoxLayout()
        row.addWidget(self.study_button)
        row.addWidget(self.open_button)
        lib.addLayout(row)
        lib.addWidget(self.synthetic_button)
        lib.addWidget(self.muscle_list, 1)
        row = QHBoxLayout()
        row.addWidget(self.all_button)
        row.addWidget(self.none_button)
        lib.addLayout(row)
        lib.addWidget(self.broken_label)

        self.lat_spin = QSpinBox(self)
        self.long_spin = QSpinBox(self)
        for spin in (self.lat_spin, self.long_spin):
            spin.setRange(3, 80)
            spin.setValue(20)
            spin.setKeyboardTracking(False)
        self.mode_box = QComboBox(self)
        self.mode_box.addItems(["default", "thesis"])
        self.frames_spin = QSpinBox(self)
        self.frames_spin.setRange(2, 5000)
        self.frames_spin.setValue(120)
        self.frames_spin.setKeyboardTracking(False)
        self.wireframe_box = QCheckBox("Wireframe", self)
        self.line_box = QCheckBox("Line of action", self)
        self.line_box.setChecked(True)
        self.paths_box = QCheckBox("Origin / insertion paths", self)
        model_box = QGroupBox("Model", self)
        form = QFormLayout(model_box)
        form.addRow("LATITUDINAL", self.lat_spin)
        form.addRow("LONGITUDINAL", self.long_spin)
        form.addRow("Mode", self.mode_box)
        form.addRow("Frames", self.frames_spin)
        form.addRow(self.wireframe_box)
        form.addRow(self.line_box)
        form.addRow(self.paths_box)

        self.target_box = QComboBox(self)
        self.kind_box = QComboBox(self)
        self.kind_box.addItems(["stretch", "flex", "keyframe CSV"])
        self.stretch_a = QDoubleSpinBox(self)
        self.stretch_b = QDoubleSpinBox(self)
        for spin, value in ((self.stretch_a, 1.0), (self.stretch_b, 0.75)):
            spin.setRange(0.05, 5.0)
            spin.setSingleStep(0.05)
            spin.setDecimals(3)
            spin.setValue(value)
        self.pivot_edit = QLineEdit("0,0,0", self)
        self.axis_edit = QLineEdit("1,0,0", self)
        self.degrees_spin = QDoubleSpinBox(self)
        self.degrees_spin.setRange(-360.0, 360.0)
        self.degrees_spin.setValue(60.0)
        self.csv_edit = QLineEdit(self)
        self.csv_button = QPushButton("...", self)
        self.apply_button = QPushButton("Apply trajectory", self)
        self.edit_keys_button = QPushButton("Edit keyframes", self)
        self.trajectory_label = QLabel(self)
        self.trajectory_label.setWordWrap(True)
        traj_box = QGroupBox("Trajectory", self)
        tf = QFormLayout(traj_box)
        tf.addRow("For", self.target_box)
        tf.addRow("Kind", self.kind_box)
        tf.addRow("Stretch A", self.stretch_a)
        tf.addRow("Stretch B", self.stretch_b)
        tf.addRow("Pivot (mm)", self.pivot_edit)
        tf.addRow("Axis", self.axis_edit)
        tf.addRow("Angle (deg)", self.degrees_spin)
        csv_row = QHBoxLayout()
        csv_row.addWidget(self.csv_edit, 1)
        csv_row.addWidget(self.csv_button)
        tf.addRow("CSV", csv_row)
        row = QHBoxLayout()
        row.addWidget(self.apply_button)
        row.addWidget(self.edit_keys_button)
        tf.addRow(row)
        tf.addRow(self.trajectory_label)

        left = QWidget(self)
        lv = QVBoxLayout(left)
        lv.setContentsMargins(0, 0, 0, 0)
        lv.addWidget(library_box, 1)
        lv.addWidget(model_box)
        lv.addWidget(traj_box)
        left.setMinimumWidth(270)
        left.setMaximumWidth(380)

        self.view = MeshView(self, lighting="headlight", native_window=True, gradient_background=False, multi_samples=0)
        self.view.setMinimumSize(400, 300)
        self.plotter = self.view.plotter
        self.bar = TimelineBar(self, n_frames=self.frames_spin.value())
        centre = QWidget(self)
        cv = QVBoxLayout(centre)
        cv.setContentsMargins(0, 0, 0, 0)
        cv.addWidget(self.view, 1)
        cv.addWidget(self.bar)

        self.plots = MeasurePlots(self)
        self.slices_edit = QLineEdit(self)
        self.slices_edit.setToolTip("Slices (0 = origin) whose cross-section areas are plotted")
        plots_page = QWidget(self)
        pv_ = QVBoxLayout(plots_page)
        pv_.setContentsMargins(0, 0, 0, 0)
        pv_.addWidget(self.plots, 1)
        srow = QHBoxLayout()
        srow.addWidget(QLabel("Area of slices", self))
        srow.addWidget(self.slices_edit, 1)
        pv_.addLayout(srow)

        self.keyframe_editor = KeyframeEditor(self)
        self.keyframe_label = QLabel("Keyframes of: (none)", self)
        keys_page = QWidget(self)
        kv = QVBoxLayout(keys_page)
        kv.setContentsMargins(0, 0, 0, 0)
        kv.addWidget(self.keyframe_label)
        kv.addWidget(self.keyframe_editor, 1)

        self.png_button = QPushButton("PNG frames...", self)
        self.movie_button = QPushButton("Movie (MP4)...", self)
        self.vtp_button = QPushButton(".vtp series + .pvd...", self)
        self.csv_export_button = QPushButton("Measures CSV...", self)
        self.progress = QProgressBar(self)
        self.progress.setRange(0, 1000)
        self.cancel_button = QPushButton("Cancel", self)
        self.cancel_button.setEnabled(False)
        self.export_label = QLabel(self)
        self.export_label.setWordWrap(True)
        export_page = QWidget(self)
        ev = QVBoxLayout(export_page)
        for w in (
            self.png_button,
            self.movie_button,
            self.vtp_button,
            self.csv_export_button,
            self.progress,
            self.cancel_button,
            self.export_label,
        ):
            ev.addWidget(w)
        ev.addStretch(1)

        self.side_tabs = QTabWidget(self)
        self.side_tabs.addTab(plots_page, "Plots")
        self.side_tabs.addTab(keys_page, "Keyframes")
        self.side_tabs.addTab(export_page, "Export")
        self.side_tabs.setMinimumWidth(300)

        splitter = QSplitter(Qt.Orientation.Horizontal, self)
        splitter.addWidget(left)
        splitter.addWidget(centre)
        splitter.addWidget(self.side_tabs)
        splitter.setStretchFactor(1, 1)
        layout = QHBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(splitter)
        self._on_kind_changed()

    def _connect(self) -> None:
        self.study_button.clicked.connect(lambda: self.load_library(self.document.study.points_dir))
        self.open_button.clicked.connect(self._on_open_clicked)
        self.synthetic_button.clicked.connect(self._on_synthetic_clicked)
        self.muscle_list.itemChanged.connect(self._on_muscle_item_changed)
        self.muscle_list.currentItemChanged.connect(lambda *_: self._on_current_muscle_changed())
        self.all_button.clicked.connect(lambda: self._check_all(True))
        self.none_button.clicked.connect(lambda: self._check_all(False))
        for spin in (self.lat_spin, self.long_spin, self.frames_spin):
            spin.valueChanged.connect(self._on_settings_changed)
        self.mode_box.currentIndexChanged.connect(self._on_settings_changed)
        self.wireframe_box.toggled.connect(self._on_layers_toggled)
        self.line_box.toggled.connect(self._on_layers_toggled)
        self.paths_box.toggled.connect(self._on_layers_toggled)
        self.kind_box.currentIndexChanged.connect(self._on_kind_changed)
        self.csv_button.clicked.connect(self._on_csv_browse_clicked)
        self.apply_button.clicked.connect(self._on_apply_clicked)
        self.edit_keys_button.clicked.connect(self._on_edit_keys_clicked)
        self.bar.frameChanged.connect(self.show_frame)
        self.slices_edit.editingFinished.connect(self.refresh_plots)
        self.plots.sizeChanged.connect(lambda _size: self.refresh_plots())
        self.keyframe_editor.keyframesChanged.connect(self._on_keyframes_changed)
        self.keyframe_editor.loadRequested.connect(self._on_keyframes_load)
        self.keyframe_editor.saveRequested.connect(self._on_keyframes_save)
        self.png_button.clicked.connect(lambda: self._on_render_export_clicked(movie=False))
        self.movie_button.clicked.connect(lambda: self._on_render_export_clicked(movie=True))
        self.vtp_button.clicked.connect(self._on_vtp_clicked)
        self.csv_export_button.clicked.connect(self._on_csv_export_clicked)
        self.cancel_button.clicked.connect(self.cancel_export)

    def menus(self) -> list[QMenu]:
        menu = QMenu("&Timeline", self)
        play = QAction("&Play / pause", menu)
        play.setShortcut(QKeySequence("Ctrl+Space"))
        play.triggered.connect(self.bar.toggle)
        back = QAction("Step &back", menu)
        back.triggered.connect(lambda: self.bar.step(-1))
        forward = QAction("Step &forward", menu)
        forward.triggered.connect(lambda: self.bar.step(1))
        menu.addActions([play, back, forward])
        menu.addSeparator()
        for text, button in (
            ("Export PNG frames...", self.png_button),
            ("Export movie...", self.movie_button),
            ("Export .vtp series...", self.vtp_button),
            ("Export measures CSV...", self.csv_export_button),
        ):
            action = QAction(text, menu)
            action.triggered.connect(button.click)
            menu.addAction(action)
        return [menu]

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
            self.synthetic_button.setVisible(not muscles)
            self.library_label.setText(
                f"{path}\n{len(muscles)} muscles" + (f", {len(broken)} broken" if broken else "")
            )
            self.broken_label.setText("\n".join(f"broken: {e}" for e in broken))
            self._fill_muscle_list(muscles, broken)
            self._nothing_checked = not muscles
            self._clear_actors()
            self._keyframes.clear()
            self.scene = Scene(muscles, params=self._params(), trajectory=DEFAULT_TRAJECTORY) if muscles else None
            self._camera_set = False
            if self.scene is not None:
                self._fill_targets()
                self.trajectory_label.setText(f"all: {DEFAULT_TRAJECTORY}")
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

    def _fill_muscle_list(self, muscles, broken) -> None:
        self.muscle_list.blockSignals(True)
        self.muscle_list.clear()
        for m in muscles:
            item = QListWidgetItem(m.name)
            item.setFlags(item.flags() | Qt.ItemFlag.ItemIsUserCheckable)
            item.setCheckState(Qt.CheckState.Checked)
            self.muscle_list.addItem(item)
        for e in broken:
            item = QListWidgetItem(f"{Path(e.path).name}  (broken)")
            item.setFlags(Qt.ItemFlag.ItemIsEnabled)
            item.setForeground(QBrush(QColor(200, 50, 50)))
            item.setToolTip(str(e))
            self.muscle_list.addItem(item)
        if muscles:
            self.muscle_list.setCurrentRow(0)
        self.muscle_list.blockSignals(False)

    def _fill_targets(self) -> None:
        self.target_box.blockSignals(True)
        self.target_box.clear()
        self.target_box.addItem(ALL_MUSCLES)
        self.target_box.addItems(list(self.scene.muscles))
        self.target_box.blockSignals(False)

    def _check_all(self, checked: bool) -> None:
        self.muscle_list.blockSignals(True)
        for k in range(self.muscle_list.count()):
            item = self.muscle_list.item(k)
            if item.flags() & Qt.ItemFlag.ItemIsUserCheckable:
                item.setCheckState(Qt.CheckState.Checked if checked else Qt.CheckState.Unchecked)
        self.muscle_list.blockSignals(False)
        self._on_muscle_item_changed(None)

    def checked_muscles(self) -> list[str]:
        return [
            self.muscle_list.item(k).text()
            for k in range(self.muscle_list.count())
            if self.muscle_list.item(k).flags() & Qt.ItemFlag.ItemIsUserCheckable
            and self.muscle_list.item(k).checkState() == Qt.CheckState.Checked
        ]

    def set_checked_muscles(self, names) -> None:
        """Check exactly ``names`` (for scripts and tests)."""
        wanted = set(names)
        self.muscle_list.blockSignals(True)
        for k in range(self.muscle_list.count()):
            item = self.muscle_list.item(k)
            if item.flags() & Qt.ItemFlag.ItemIsUserCheckable:
                item.setCheckState(Qt.CheckState.Checked if item.text() in wanted else Qt.CheckState.Unchecked)
        self.muscle_list.blockSignals(False)
        self._on_muscle_item_changed(None)

    @property
    def current_muscle(self) -> str | None:
        """The highlighted muscle of the list (plots and keyframes follow it)."""
        item = self.muscle_list.currentItem()
        if self.scene is None or item is None or item.text() not in self.scene.muscles:
            return None
        return item.text()

    # -- settings -----------------------------------------------------------
    def _params(self) -> PlaybackParams:
        return PlaybackParams(
            lat=self.lat_spin.value(),
            long=self.long_spin.value(),
            mode=self.mode_box.currentText(),
            frames=self.frames_spin.value(),
            fps=self.bar.nominal_fps,
        )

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
    def _on_kind_changed(self, *_):
        kind = self.kind_box.currentText()
        for w in (self.stretch_a, self.stretch_b):
            w.setEnabled(kind == "stretch")
        for w in (self.pivot_edit, self.axis_edit, self.degrees_spin):
            w.setEnabled(kind == "flex")
        for w in (self.csv_edit, self.csv_button):
            w.setEnabled(kind == "keyframe CSV")

    def trajectory_spec(self) -> str:
        """The SPEC 11 trajectory the form describes."""
        kind = self.kind_box.currentText()
        if kind == "stretch":
            return f"stretch:{self.stretch_a.value():g}:{self.stretch_b.value():g}"
        if kind == "flex":
            pivot = _spec_floats(self.pivot_edit.text(), 3, "the pivot")
            axis = _spec_floats(self.axis_edit.text(), 3, "the axis")
            return f"flex:{pivot}:{axis}:{self.degrees_spin.value():g}"
        path = self.csv_edit.text().strip()
        if not path:
            raise MuscleBenchError("trajectory: expected a keyframe CSV file, got none chosen")
        return path

    def apply_trajectory(self, trajectory, muscle: str | None = None, *, refill_editor: bool = True) -> bool:
        """Give ``muscle`` (None: all) a trajectory spec or Trajectory; True when applied."""
        ok = False
        with error_dialog(self, "Cannot apply the trajectory", wait_cursor=True):
            if self.scene is None:
                raise MuscleBenchError("trajectory: expected a library loaded, got none")
            self.scene.set_trajectory(trajectory, muscle)
            text = trajectory if isinstance(trajectory, str) else getattr(trajectory, "spec", "keyframes")
            self.trajectory_label.setText(f"{muscle or 'all'}: {text}")
            self.refresh_plots()
            if refill_editor:
                self._show_keyframes_of_current()
            self._update_paths()
            self.show_frame(self.bar.frame)
            ok = True
        return ok

    def _on_apply_clicked(self) -> None:
        with error_dialog(self, "Cannot apply the trajectory"):
            target = self.target_box.currentText()
            self.apply_trajectory(self.trajectory_spec(), None if target == ALL_MUSCLES else target)

    def _on_csv_browse_clicked(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Keyframe CSV", "", "CSV files (*.csv)")
        if path:
            self.csv_edit.setText(path)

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
        task = run_task(_prepare_drawing, snapshot, index, name, slices, self._plot_size())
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
        n = self.scene.params.long
        text = self.slices_edit.text().replace(" ", "")
        if not text:
            return default_plotted_slices(n)
        text = self.slices_edit.text().replace(" ", "")
        if text:
            try:
                slices = sorted({int(p) for p in text.split(",") if p})
            except ValueError:
                raise MuscleBenchError(f"plots: expected slice numbers separated by commas, got {text!r}") from None
            bad = [s for s in slices if not 0 <= s < n]
            if bad:
                raise MuscleBenchError(f"plots: expected slices in [0, {n - 1}], got {bad}")
            return slices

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

    # -- exports ------------------------------------------------------------
    def _update_enabled(self) -> None:
        busy = self.export_task is not None
        for b in (self.png_button, self.movie_button, self.vtp_button, self.csv_export_button):
            b.setEnabled(self.scene is not None and not busy)
        self.cancel_button.setEnabled(busy)

    def _start_task(self, task, what: str) -> None:
        self.export_task = task
        self.progress.setValue(0)
        self.export_label.setText(f"{what}...")
        task.progress.connect(
            lambda stage, f: (
                self.progress.setValue(int(1000 * f)),
                self.export_label.setText(f"{stage}: {100 * f:.0f}%"),
            )
        )
        task.finished.connect(lambda result: self._on_export_finished(what, result))
        task.failed.connect(lambda exc: self._on_export_failed(what, exc))
        task.cancelledDone.connect(lambda: self._on_export_finished(what, None))
        self._update_enabled()

    def export_vtp(self, folder: str | Path):
        """Start the ``.vtp`` series export into ``folder`` (a worker); returns the task."""
        task = run_task(export_vtp_series, self.scene.snapshot(), folder, parent=self)
        self._start_task(task, "writing the .vtp series")
        return task

    def export_csv(self, path: str | Path):
        """Start the measures CSV export to ``path`` (a worker); returns the task."""
        task = run_task(export_measures_csv, self.scene.snapshot(), path, parent=self)
        self._start_task(task, "writing the measures CSV")
        return task

    def export_frames(self, target: str | Path):
        """Start rendering every frame to PNGs in a folder or to a ``.mp4`` movie.

        Frames are drawn on the GUI thread, one per timer tick (playback is
        paused), and written by a worker. The timer is single-shot and
        restarted after each frame, so every other timer gets its turn
        between two frames. Returns the writer's task.
        """
        self.bar.pause()
        scene = self.scene
        total = scene.params.frames
        frames: queue.Queue = queue.Queue(maxsize=8)
        writer = FrameWriter(target, fps=scene.params.fps)
        task = run_task(_write_frames, frames, writer, total, parent=self)
        self._start_task(task, f"rendering {total} frames")
        state = {"next": 0, "home": self.bar.frame}

        def tick():
            if task.is_cancelled() or state["next"] >= total:
                frames.put(None)
                self.bar.seek(state["home"])
                return
            if not (frames.full() or self.preparing):
                self.show_frame(state["next"])
                frames.put(self.rendered_image())
                state["next"] += 1
            if not self._closed:
                self._export_timer.start()

        self._export_timer = QTimer(self)
        self._export_timer.setSingleShot(True)
        self._export_timer.setInterval(EXPORT_TICK_MS)
        self._export_timer.timeout.connect(tick)
        self._export_timer.start()
        return task

    def rendered_image(self) -> np.ndarray:
        """The frame the view last rendered, (H, W, 3) uint8, read back
        without rendering it again (a screenshot would render twice)."""
        return np.asarray(self.plotter.image)[..., :3].copy()

    def cancel_export(self) -> None:
        if self.export_task is not None:
            self.export_task.cancel()
            self.export_label.setText("cancelling...")

    def _on_export_finished(self, what: str, result) -> None:
        self.export_task = None
        self._update_enabled()
        if result is None:
            self.export_label.setText(f"{what}: cancelled")
        else:
            shown = result[0] if isinstance(result, list) and result else result
            count = f" ({len(result)} files)" if isinstance(result, list) else ""
            self.export_label.setText(f"{what}: done, {shown}{count}")
            self.progress.setValue(1000)
            self.document.message.emit(f"exported {shown}{count}")

    def _on_export_failed(self, what: str, exc) -> None:
        if self._export_timer is not None:
            self._export_timer.stop()
        self.export_task = None
        self._update_enabled()
        self.export_label.setText(f"{what}: failed")
        show_error(self, "Export failed", exc)

    def _on_render_export_clicked(self, *, movie: bool) -> None:
        if movie:
            path, _ = QFileDialog.getSaveFileName(self, "Export movie", "timeline.mp4", "MP4 movies (*.mp4)")
            if path and not path.lower().endswith(".mp4"):
                path += ".mp4"
        else:
            path = QFileDialog.getExistingDirectory(self, "Export PNG frames into a folder")
        if path:
            with error_dialog(self, "Cannot export"):
                self.export_frames(path)

    def _on_vtp_clicked(self) -> None:
        path = QFileDialog.getExistingDirectory(self, "Export a .vtp series into a folder")
        if path:
            with error_dialog(self, "Cannot export"):
                self.export_vtp(path)

    def _on_csv_export_clicked(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Export measures", "measures.csv", "CSV files (*.csv)")
        if path:
            with error_dialog(self, "Cannot export"):
                self.export_csv(path)

    def _on_open_clicked(self) -> None:
        path = QFileDialog.getExistingDirectory(self, "Open a folder of .points files")
        if path:
            self.load_library(path)

    def _on_synthetic_clicked(self) -> None:
        default = str(self.document.study.root / "synthetic-library")
        path = QFileDialog.getExistingDirectory(self, "Folder for the synthetic library (31 muscles)", default)
        if path:
            self.make_synthetic_library(path)

    def close_workspace(self) -> None:
        """Stop playback and exports and close the 3D view."""
        if self._closed:
            return
        self.bar.pause()
        self._ahead = None
        self._posing.shutdown(wait=True, cancel_futures=True)
        self.cancel_export()
        self._cancel_prepare()
        self._cancel_plots()
        if self._export_timer is not None:
            self._export_timer.stop()
        self._closed = True
        self.view.close()

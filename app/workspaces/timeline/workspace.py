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
PolyData are overwritten in place (:class:`pipeline.playback.mesh.SceneMesh`), so
a frame costs one pose of every muscle, one upload of points and normals and
one render. During playback the next frame is posed on a worker thread while
the current one renders (VTK releases Python's lock while it draws), so the
model's share of a frame overlaps the drawing. When the resolution or the
chosen muscles change, the new wireframes and meshes (half a second for 31
muscles) are built in a worker while the view keeps its last frame, then
swapped in (:func:`pipeline.playback.mesh.prepare_scene_mesh`). PNG and movie
exports render on the GUI thread one frame per timer tick and hand the
images to a writer in a worker; the ``.vtp`` series and the measures CSV run
wholly in a worker. Both show progress and Cancel.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from PySide6.QtCore import QTimer, Signal
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QMenu, QWidget

from app.document import StudyDocument
from app.workspaces.timeline.controller import TimelineController
from app.workspaces.timeline.drawing import TimelineDrawing
from app.workspaces.timeline.exports import TimelineExports
from app.workspaces.timeline.layout import build_layout
from pipeline.model.trajectory import Keyframe
from pipeline.playback.mesh import SceneMesh
from pipeline.playback.scene import Scene


class TimelineWorkspace(TimelineController, TimelineDrawing, TimelineExports, QWidget):
    """Play a muscle library through the model, plot it and export it.

    The widgets come from :func:`~app.workspaces.timeline.layout.build_layout`;
    the actions from the controller, drawing and export mixins.
    """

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
        build_layout(self)
        self._connect()
        self.load_library(document.study.points_dir)

    def _connect(self) -> None:
        self.study_button.clicked.connect(lambda: self.load_library(self.document.study.points_dir))
        self.open_button.clicked.connect(self._on_open_clicked)
        self.synthetic_button.clicked.connect(self._on_synthetic_clicked)
        self.document.pointsChanged.connect(self._on_document_points_changed)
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
        self.trajectory_form.browseRequested.connect(self._on_csv_browse_clicked)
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

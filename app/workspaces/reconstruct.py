"""The surface workspace (SPEC section 4, issue 5): reconstruct a muscle's
raw, smoothed, high- and low-resolution meshes from its outlines (or, in a
phantom study, from the phantom's true labels) in a worker thread, and show
them in 3D with the outlines as rings at their slice heights.

Every computation is :func:`pipeline.surface.reconstruct.reconstruct` and
:func:`pipeline.surface.reconstruct.write_reconstruction`; this module binds their
parameters to a form, runs them with progress and Cancel, and draws the result.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QProgressBar,
    QPushButton,
    QSpinBox,
    QSplitter,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from app.document import StudyDocument
from app.errors import error_dialog, show_error
from app.worker import run_task
from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.surface.decimation import DECIMATION_METHODS, DecimationParams
from pipeline.surface.extract import SURFACE_METHODS
from pipeline.surface.reconstruct import (
    MESH_NAMES,
    ReconstructParams,
    mesh_paths,
    reconstruct,
    write_reconstruction,
)
from pipeline.surface.smoothing import SMOOTHING_METHODS
from pipeline.surface.volume import VolumeParams
from widgets.mesh_view import MeshView

SOURCE_OUTLINES = "outlines"
SOURCE_TRUTH = "phantom truth"
STAGES = ("volume", "surface", "smoothing", "high", "low")
LAYER_STYLE = {
    "raw": dict(color=(0.90, 0.38, 0.28)),
    "smoothed": dict(color=(0.80, 0.22, 0.18)),
    "high": dict(color=(0.80, 0.22, 0.18), show_edges=True),
    "low": dict(color=(0.80, 0.22, 0.18), show_edges=True),
}
RING_RGB = (0.2, 0.9, 1.0)
TRUTH_RGB = (0.9, 0.9, 0.95)


def muscle_mask_stack(study, muscle: str, source: str, truth=None) -> np.ndarray:
    """``(K, H, W)`` bool voxels of ``muscle``: its filled outlines, or the
    phantom's true labels (``source`` ``"phantom truth"``, needs ``truth``)."""
    if source == SOURCE_TRUTH:
        if truth is None:
            raise MuscleBenchError(f"{study.root}: not a phantom study, so there is no true label of {muscle!r}")
        return truth.labels == truth.muscle(muscle).label
    from pipeline.io.outlines import list_outlined_muscles
    from pipeline.outline.masks import outline_mask_stack

    if muscle not in list_outlined_muscles(study):
        raise MuscleBenchError(f"muscle {muscle!r} has no outlines in {study.outlines_dir}: outline it first")
    return outline_mask_stack(study, muscle)


def outline_rings_world(study, muscle: str, source: str, truth=None) -> list[np.ndarray]:
    """The muscle's outline rings (outer and holes) in world mm at their slice
    heights: its saved outlines, or the phantom's labels traced.

    Outline vertices are in pixel-centre coordinates (pixel ``c`` centred on
    ``c``), the indices the study's affine maps, so the rings lie exactly on
    the marching-cubes surface of the same outlines.
    """
    from pipeline.io.outlines import load_outlines
    from pipeline.outline.raster import outline_from_mask

    if source == SOURCE_TRUTH:
        mask = muscle_mask_stack(study, muscle, source, truth)
        outlines = {int(k): outline_from_mask(mask[k]) for k in np.flatnonzero(mask.any(axis=(1, 2)))}
    else:
        outlines = load_outlines(study, muscle).slices
    rings = []
    for k, outline in sorted(outlines.items()):
        for region in outline.regions:
            for ring in region.rings:
                ring = np.asarray(ring, float)
                rings.append(study.pixel_to_world(ring[:, 0], ring[:, 1], np.full(len(ring), k)))
    return rings


def reconstruct_muscles(
    study, muscles: list[str], source: str, params: ReconstructParams, truth=None, *, progress, cancelled
) -> list[tuple[str, object, dict]]:
    """Reconstruct and store each muscle in turn (the worker's job).

    Each muscle's files appear only once all of them are written
    (:func:`write_reconstruction` is all or nothing), so a cancel leaves no
    file of the muscle being built.

    Returns
    -------
    list of (muscle, Reconstruction, paths)
    """
    done = []
    for i, muscle in enumerate(muscles):
        prefix = f"{muscle} ({i + 1}/{len(muscles)}): " if len(muscles) > 1 else ""
        mask = muscle_mask_stack(study, muscle, source, truth)
        rec = reconstruct(
            mask, study.affine, params, progress=lambda s, f, p=prefix: progress(p + s, f), cancelled=cancelled
        )
        if cancelled():
            raise CancelledError("reconstruction cancelled before writing")
        progress(prefix + "writing", 1.0)
        paths = write_reconstruction(study, muscle, rec, cancelled=cancelled)
        done.append((muscle, rec, paths))
    return done


class ReconstructWorkspace(QWidget):
    """Reconstruct muscles and look at their surfaces."""

    title = "Surface"
    statusText = Signal(str)

    def __init__(self, document: StudyDocument, parent: QWidget | None = None):
        super().__init__(parent)
        self.document = document
        self.task = None
        self.last_result: list = []
        self._truth = None
        self._truth_loaded = False
        self._stage_seen: list[str] = []

        self.muscle_combo = QComboBox(self)
        self.source_combo = QComboBox(self)
        self.surface_combo = QComboBox(self)
        self.surface_combo.addItems(SURFACE_METHODS)
        self.interpolation_spin = QSpinBox(self)
        self.interpolation_spin.setRange(1, 9)
        self.interpolation_spin.setSingleStep(2)
        self.interpolation_spin.setToolTip("slices per slice spacing after shape-based interpolation (odd)")
        self.smoothing_combo = QComboBox(self)
        self.smoothing_combo.addItems(SMOOTHING_METHODS)
        self.decimation_combo = QComboBox(self)
        self.decimation_combo.addItems(DECIMATION_METHODS)
        self.high_spin = QDoubleSpinBox(self)
        self.low_spin = QDoubleSpinBox(self)
        for spin in (self.high_spin, self.low_spin):
            spin.setRange(0.01, 5.0)
            spin.setDecimals(2)
            spin.setSingleStep(0.05)
            spin.setSuffix(" mm")
        self.thesis_button = QPushButton("Thesis preset", self)
        self.default_button = QPushButton("Default preset", self)
        self.reconstruct_button = QPushButton("Reconstruct", self)
        self.reconstruct_all_button = QPushButton("Reconstruct all", self)
        self.cancel_button = QPushButton("Cancel", self)
        self.cancel_button.setEnabled(False)
        self.progress = QProgressBar(self)
        self.progress.setRange(0, 1000)
        self.progress.setFormat("%p%")
        self.progress_label = QLabel("", self)
        self.stage_table = QTableWidget(len(STAGES), 6, self)
        self.stage_table.setHorizontalHeaderLabels(["stage", "progress", "s", "vertices", "triangles", "volume (mm³)"])
        self.stage_table.verticalHeader().setVisible(False)
        self.stage_table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        self.stage_table.horizontalHeader().setStretchLastSection(True)
        self.stage_bars = []
        for row, name in enumerate(STAGES):
            self.stage_table.setItem(row, 0, QTableWidgetItem(name))
            bar = QProgressBar(self.stage_table)
            bar.setRange(0, 100)
            bar.setTextVisible(False)
            bar.setMaximumHeight(14)
            self.stage_table.setCellWidget(row, 1, bar)
            self.stage_bars.append(bar)
        self.warnings_label = QLabel(self)
        self.warnings_label.setWordWrap(True)

        self.view = MeshView(self)
        self.layer_boxes = {name: QCheckBox(name, self) for name in (*MESH_NAMES, "rings", "truth")}
        self.layer_boxes["rings"].setText("outline rings")
        self.layer_boxes["truth"].setText("true surface")
        self.mesh_info = QLabel(self)
        self.mesh_info.setWordWrap(True)

        form = QFormLayout()
        form.addRow("Muscle", self.muscle_combo)
        form.addRow("Source", self.source_combo)
        form.addRow("Surface", self.surface_combo)
        form.addRow("Interpolation", self.interpolation_spin)
        form.addRow("Smoothing", self.smoothing_combo)
        form.addRow("Decimation", self.decimation_combo)
        form.addRow("High tolerance", self.high_spin)
        form.addRow("Low tolerance", self.low_spin)
        presets = QHBoxLayout()
        presets.addWidget(self.default_button)
        presets.addWidget(self.thesis_button)
        form.addRow(presets)
        params_box = QGroupBox("Reconstruction", self)
        params_box.setLayout(form)
        run = QHBoxLayout()
        run.addWidget(self.reconstruct_button)
        run.addWidget(self.reconstruct_all_button)
        run.addWidget(self.cancel_button)
        controls = QWidget(self)
        controls_layout = QVBoxLayout(controls)
        controls_layout.setContentsMargins(0, 0, 0, 0)
        controls_layout.addWidget(params_box)
        controls_layout.addLayout(run)
        controls_layout.addWidget(self.progress_label)
        controls_layout.addWidget(self.progress)
        controls_layout.addWidget(self.stage_table, 1)
        controls_layout.addWidget(self.warnings_label)

        toggles = QHBoxLayout()
        toggles.addWidget(QLabel("Show:", self))
        for box in self.layer_boxes.values():
            box.setEnabled(False)
            toggles.addWidget(box)
        toggles.addStretch(1)
        right = QWidget(self)
        right_layout = QVBoxLayout(right)
        right_layout.setContentsMargins(0, 0, 0, 0)
        right_layout.addLayout(toggles)
        right_layout.addWidget(self.view, 1)
        right_layout.addWidget(self.mesh_info)
        splitter = QSplitter(Qt.Orientation.Horizontal, self)
        splitter.addWidget(controls)
        splitter.addWidget(right)
        splitter.setStretchFactor(0, 0)
        splitter.setStretchFactor(1, 1)
        controls.setMinimumWidth(440)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(splitter)

        self.set_params(ReconstructParams())
        self.reconstruct_button.clicked.connect(lambda: self.start_reconstruction([self.current_muscle()]))
        self.reconstruct_all_button.clicked.connect(lambda: self.start_reconstruction(self.muscles()))
        self.cancel_button.clicked.connect(self.cancel)
        self.thesis_button.clicked.connect(lambda: self.set_params(ReconstructParams.thesis()))
        self.default_button.clicked.connect(lambda: self.set_params(ReconstructParams()))
        self.muscle_combo.activated.connect(lambda _i: self._on_muscle_chosen())
        self.source_combo.activated.connect(lambda _i: self._on_muscle_chosen())
        for name, box in self.layer_boxes.items():
            box.toggled.connect(lambda on, n=name: self._on_layer_toggled(n, on))
        document.outlinesChanged.connect(lambda _m: self.refresh_muscles())
        document.muscleChanged.connect(self._on_document_muscle_changed)

        self.refresh_muscles()
        self._on_muscle_chosen()

    # -- choices ------------------------------------------------------------
    @property
    def truth(self):
        """The phantom's truth (None for a real study), loaded on first use."""
        if not self._truth_loaded:
            self._truth_loaded = True
            if self.document.study.synthetic:
                try:
                    from pipeline.phantom.generate import load_truth

                    self._truth = load_truth(self.document.study)
                except (ImportError, MuscleBenchError, OSError):
                    self._truth = None
        return self._truth

    def refresh_muscles(self) -> None:
        """Fill the muscle and source choosers from the study's outlines and,
        for a phantom, its true muscles."""
        from pipeline.io.outlines import list_outlined_muscles

        current, source = self.muscle_combo.currentText(), self.source_combo.currentText()
        names = list_outlined_muscles(self.document.study)
        if self.truth is not None:
            names += [m.name for m in self.truth.muscles if m.name not in names]
        self.muscle_combo.clear()
        self.muscle_combo.addItems(names)
        self.source_combo.clear()
        self.source_combo.addItem(SOURCE_OUTLINES)
        if self.truth is not None:
            self.source_combo.addItem(SOURCE_TRUTH)
            self.source_combo.setItemData(
                1, "the phantom's true labels (synthetic ground truth)", Qt.ItemDataRole.ToolTipRole
            )
        for combo, text in ((self.muscle_combo, current), (self.source_combo, source)):
            if combo.findText(text) >= 0:
                combo.setCurrentIndex(combo.findText(text))
        if not source and self.truth is not None and not list_outlined_muscles(self.document.study):
            self.source_combo.setCurrentText(SOURCE_TRUTH)

    def muscles(self) -> list[str]:
        return [self.muscle_combo.itemText(i) for i in range(self.muscle_combo.count())]

    def current_muscle(self) -> str:
        return self.muscle_combo.currentText()

    def set_source(self, source: str) -> None:
        index = self.source_combo.findText(source)
        if index < 0:
            raise MuscleBenchError(f"source {source!r} is not available for this study")
        self.source_combo.setCurrentIndex(index)

    def set_muscle(self, name: str) -> None:
        index = self.muscle_combo.findText(name)
        if index < 0:
            raise MuscleBenchError(f"no muscle {name!r} to reconstruct (have {', '.join(self.muscles()) or 'none'})")
        self.muscle_combo.setCurrentIndex(index)
        self._on_muscle_chosen()

    def params(self) -> ReconstructParams:
        """The form as :class:`ReconstructParams` (raises on a bad combination)."""
        base = ReconstructParams()
        return dataclasses.replace(
            base,
            volume=VolumeParams(margin=base.volume.margin, interpolation=self.interpolation_spin.value()),
            surface=dataclasses.replace(base.surface, method=self.surface_combo.currentText()),
            smoothing=dataclasses.replace(self._smoothing_base, method=self.smoothing_combo.currentText()),
            high=DecimationParams(
                method=self.decimation_combo.currentText(), tolerance_mm=self.high_spin.value(), passes=self._passes
            ),
            low=DecimationParams(
                method=self.decimation_combo.currentText(), tolerance_mm=self.low_spin.value(), passes=self._passes
            ),
        )

    def set_params(self, params: ReconstructParams) -> None:
        """Show ``params`` in the form."""
        self.surface_combo.setCurrentText(params.surface.method)
        self.interpolation_spin.setValue(params.volume.interpolation)
        self.smoothing_combo.setCurrentText(params.smoothing.method)
        self.decimation_combo.setCurrentText(params.low.method)
        self.high_spin.setValue(params.high.tolerance_mm)
        self.low_spin.setValue(params.low.tolerance_mm)
        self._smoothing_base = params.smoothing
        self._passes = params.low.passes

    # -- running --------------------------------------------------------------
    def start_reconstruction(self, muscles: list[str]):
        """Reconstruct ``muscles`` in a worker; returns the :class:`app.worker.Task`."""
        if self.task is not None:
            return self.task
        muscles = [m for m in muscles if m]
        task = None
        with error_dialog(self, "Cannot reconstruct"):
            if not muscles:
                raise MuscleBenchError("no muscle to reconstruct: outline one first")
            params = self.params()
            source = self.source_combo.currentText()
            truth = self.truth if source == SOURCE_TRUTH else None
            for bar in self.stage_bars:
                bar.setRange(0, 100)
                bar.setValue(0)
            self._stage_seen = []
            self.progress.setValue(0)
            self.warnings_label.clear()
            task = run_task(reconstruct_muscles, self.document.study, muscles, source, params, truth, parent=self)
            task.progress.connect(self._on_task_progress)
            task.finished.connect(self._on_task_finished)
            task.failed.connect(self._on_task_failed)
            task.cancelledDone.connect(self._on_task_cancelled)
            self.task = task
            self._set_running(True)
            self.progress_label.setText(f"reconstructing {', '.join(muscles)} from {source} ...")
        return task

    def cancel(self) -> None:
        """Ask the running reconstruction to stop; no file of it is kept."""
        if self.task is not None:
            self.task.cancel()
            self.progress_label.setText("cancelling ...")

    def _set_running(self, running: bool) -> None:
        self.reconstruct_button.setEnabled(not running)
        self.reconstruct_all_button.setEnabled(not running)
        self.cancel_button.setEnabled(running)

    def _on_task_progress(self, stage: str, fraction: float) -> None:
        name = stage.rsplit(": ", 1)[-1]
        self.progress.setValue(int(round(1000 * fraction)))
        self.progress_label.setText(stage)
        if name in STAGES:
            row = STAGES.index(name)
            if self._stage_seen and self._stage_seen[-1] != name and STAGES.index(self._stage_seen[-1]) > row:
                for bar in self.stage_bars:
                    bar.setRange(0, 100)
                    bar.setValue(0)
            for r in range(row):
                self.stage_bars[r].setRange(0, 100)
                self.stage_bars[r].setValue(100)
            self.stage_bars[row].setRange(0, 0)
            self._stage_seen.append(name)
        elif name == "writing":
            for bar in self.stage_bars:
                bar.setRange(0, 100)
                bar.setValue(100)

    def _on_task_finished(self, result) -> None:
        self.task = None
        self._set_running(False)
        self.last_result = result
        self.progress.setValue(1000)
        for bar in self.stage_bars:
            bar.setRange(0, 100)
            bar.setValue(100)
        self.progress_label.setText(f"done: {', '.join(m for m, _r, _p in result)}")
        for muscle, _rec, _paths in result:
            self.document.meshesChanged.emit(muscle)
        muscle, rec, paths = result[-1]
        self._fill_stage_table(rec.stages)
        self.warnings_label.setText("<br>".join(f"⚠ {w}" for w in rec.warnings))
        if self.muscle_combo.findText(muscle) >= 0:
            self.muscle_combo.setCurrentIndex(self.muscle_combo.findText(muscle))
        self.show_meshes(muscle, rec.meshes)
        self.document.message.emit(f"{muscle}: meshes written to {paths['low'].parent}")

    def _on_task_failed(self, exc) -> None:
        self.task = None
        self._set_running(False)
        self.progress_label.setText("failed")
        show_error(self, "Reconstruction failed", exc)

    def _on_task_cancelled(self) -> None:
        self.task = None
        self._set_running(False)
        self.progress.setValue(0)
        for bar in self.stage_bars:
            bar.setRange(0, 100)
        self.progress_label.setText("cancelled: no files written")
        self.document.message.emit("reconstruction cancelled: no files written")

    def _fill_stage_table(self, stages) -> None:
        for stage in stages:
            if stage.name not in STAGES:
                continue
            row = STAGES.index(stage.name)
            values = (f"{stage.seconds:.2f}", str(stage.vertices), str(stage.triangles), f"{stage.volume_mm3:.0f}")
            for col, text in enumerate(values, start=2):
                item = QTableWidgetItem(text)
                item.setTextAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
                self.stage_table.setItem(row, col, item)

    # -- display -------------------------------------------------------------
    def _on_muscle_chosen(self) -> None:
        muscle = self.current_muscle()
        if not muscle:
            return
        with error_dialog(self, "Cannot show the muscle"):
            self.load_saved_meshes(muscle)

    def load_saved_meshes(self, muscle: str) -> None:
        """Show the meshes of ``muscle`` already in the study, with their stage
        reports, and its outline rings."""
        from pipeline.io.meshes import read_vtp

        paths = mesh_paths(self.document.study.meshes_dir, muscle)
        meshes, stages = {}, []
        for name in MESH_NAMES:
            if paths[name].is_file():
                meshes[name], meta = read_vtp(paths[name])
                stages = meta.get("stages", stages)
        for row in range(len(STAGES)):
            for col in range(2, 6):
                self.stage_table.setItem(row, col, QTableWidgetItem(""))
        if stages:
            from pipeline.surface.reconstruct import Stage

            self._fill_stage_table(
                [Stage(**{k: s[k] for k in ("name", "seconds", "vertices", "triangles", "volume_mm3")}) for s in stages]
            )
        self.show_meshes(muscle, meshes)

    def show_meshes(self, muscle: str, meshes: dict) -> None:
        """Show ``meshes`` (name -> PolyData) of ``muscle``: the low one on top,
        the others a toggle away; the outline rings and the true surface too."""
        for name in MESH_NAMES:
            self.view.remove_layer(name)
        for name in MESH_NAMES:
            if name in meshes:
                self.view.set_mesh(name, meshes[name], visible=False, **LAYER_STYLE[name])
        shown = next((n for n in ("low", "high", "smoothed", "raw") if n in meshes), None)
        source = self.source_combo.currentText()
        try:
            rings = outline_rings_world(self.document.study, muscle, source, self.truth)
        except MuscleBenchError:
            rings = []
        self.view.set_loops("rings", rings, color=RING_RGB, width=2)
        self.view.remove_layer("truth")
        if self.truth is not None and muscle in {m.name for m in self.truth.muscles} and meshes:
            self.view.set_mesh(
                "truth",
                self.truth.muscle(muscle).surface(resolution_mm=1.0),
                color=TRUTH_RGB,
                opacity=0.25,
                visible=False,
            )
        for name, box in self.layer_boxes.items():
            box.blockSignals(True)
            box.setEnabled(name in self.view.layers())
            box.setChecked(name == shown or (name == "rings" and name in self.view.layers()))
            box.blockSignals(False)
        if shown is not None:
            self.view.set_layer_visible(shown, True)
        if "rings" in self.view.layers():
            self.view.set_layer_visible("rings", True)
        self.view.reset_camera(view="anterior")
        if meshes:
            text = "; ".join(f"{n}: {m.n_points} vertices, {m.n_cells} triangles" for n, m in meshes.items())
            self.mesh_info.setText(f"<b>{muscle}</b> — {text}; {len(rings)} outline rings")
        else:
            self.mesh_info.setText(f"<b>{muscle}</b>: not reconstructed yet ({len(rings)} outline rings)")

    def _on_layer_toggled(self, name: str, on: bool) -> None:
        if name in self.view.layers():
            self.view.set_layer_visible(name, on)

    def _on_document_muscle_changed(self, muscle: str) -> None:
        if self.muscle_combo.findText(muscle) >= 0 and muscle != self.current_muscle():
            self.set_muscle(muscle)

    def close_workspace(self) -> None:
        """Cancel a running reconstruction and close the 3D view."""
        if self.task is not None:
            self.task.cancel()
            self.task.done.wait(30)
        self.view.close()

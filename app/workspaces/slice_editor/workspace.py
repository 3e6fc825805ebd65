"""The slice editor: outline muscles in the three steps of the thesis (2.2.5).

1. **Reference.** The catalogue of the thesis' Tables 1.1 and 1.2, the
   user's notes and reference images per muscle, the strip of superior and
   inferior neighbour slices, and the muscle's outline on the previous and
   next slices as a faint overlay.
2. **Rough outline.** Click a seed: the rough outline appears at once; the
   threshold sliders re-run it live (debounced, off the GUI thread). A
   click with the Tendon colour tool (K) on the light tendon samples its
   colour (:func:`pipeline.outline.threshold.sample_tendon_colour`); the sample is
   kept per muscle in ``study.json`` (``thresholds["tendon"][muscle]``) and
   passed to every later rough outline and propagation of that muscle, so
   the outline carries on into the tendinous ends instead of stopping where
   the dark muscle does.
3. **Refine.** Drag vertices, lasso add and subtract, paint and erase with
   the brush, cut, mark tendon (lasso or lightness), erase islands, fill
   holes, smooth, simplify; propagate to the next or previous slice and
   interpolate between edited ones, with a per-slice report of each run.

Slices are numbered from 1 for the user (slider, strip, report table,
status bar); the pipeline's 0-based indices are converted here, including
in the pipeline's report messages (:func:`one_based_message`).

Every edit is a pipeline function's result pushed as an
:class:`~app.outline_commands.OutlineEditCommand` on the document's one
undo stack, which saves ``outlines/<muscle>.json`` at once. Bad input (a
seed outside the image or on a rejected pixel, a threshold that accepts
everything, a self-intersecting lasso, an empty result) is reported in the
status bar and leaves the outline unchanged.

Notes live in ``notes/<muscle>.json`` and reference images are copied into
``references/<muscle>/`` of the study, so a study folder carries its user's
own anatomy references (the program ships none: atlases are copyrighted).
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QMenu, QWidget

from app.document import StudyDocument
from app.outline_commands import OutlineStore
from app.shortcuts import SHORTCUTS, shortcut
from app.workspaces.slice_editor.browser import SlicesWorkspace
from app.workspaces.slice_editor.controller import SliceEditorController
from app.workspaces.slice_editor.layout import build_layout
from app.workspaces.slice_editor.messages import study_muscles
from app.workspaces.slice_editor.outline_jobs import OutlineJobs


class SliceEditorWorkspace(SliceEditorController, OutlineJobs, SlicesWorkspace):
    """Outline muscles slice by slice (see the module docstring).

    The widgets come from :func:`~app.workspaces.slice_editor.layout.build_layout`;
    the actions from the controller and job mixins.
    """

    title = "Outline"
    statusText = Signal(str)

    def __init__(self, document: StudyDocument, parent: QWidget | None = None):
        super().__init__(document, parent)
        study = document.study
        self.store = OutlineStore(document, self)
        self.seeds: dict[tuple[str, int], tuple[float, float]] = {}
        #: The colour of each muscle's last seed: propagation's fallback where a slice is nearly all tendon.
        self.seed_references: dict[str, object] = {}
        self.tool = "seed"
        self._rough_generation = 0
        self._rough_task = None
        self._long_task = None
        self._pending_cut: np.ndarray | None = None
        self.messages: list[str] = []
        #: Each muscle's last propagation or interpolation report: (title, per-slice reports).
        self.reports: dict[str, tuple[str, list[dict]]] = {}

        build_layout(self)

        # -- wiring -----------------------------------------------------
        self.view.pixelClicked.connect(self._on_view_pixel_clicked)
        self.outline_item.dragFinished.connect(self._on_outline_drag_finished)
        self.outline_item.vertexInsertRequested.connect(self._on_outline_vertex_insert)
        self.outline_item.vertexDeleteRequested.connect(self._on_outline_vertex_delete)
        self.stroke.strokeFinished.connect(self._on_stroke_finished)
        self.threshold_panel.thresholdChanged.connect(self._on_threshold_changed)
        self.threshold_panel.tendonClearRequested.connect(self.clear_tendon_colour)
        self.catalogue.muscleSelected.connect(document.set_muscle)
        self.catalogue.notesEdited.connect(self._on_catalogue_notes_edited)
        self.catalogue.referenceImagesAdded.connect(self._on_catalogue_images_added)
        self.strip.sliceClicked.connect(document.set_slice)
        self.cancel_button.clicked.connect(self._on_cancel_clicked)
        document.muscleChanged.connect(self._on_document_muscle_changed)
        document.outlinesChanged.connect(self._on_document_outlines_changed)
        document.message.connect(self.messages.append)
        self.brush_radius.valueChanged.connect(self._on_brush_radius_changed)
        self.tendon_lightness_button.clicked.connect(lambda: self.mark_tendon_by_lightness())
        self.refine_panel.report_box.sliceActivated.connect(document.set_slice)

        if not document.current_muscle:
            names = study_muscles(study) or self.catalogue.muscle_names()
            if names:
                document.set_muscle(names[0])
        self._on_document_muscle_changed(document.current_muscle)
        self.set_step(0)
        self.set_tool("seed")

    def _make_action(self, name: str, text: str, slot, *, checkable: bool = False) -> QAction:
        action = QAction(text, self)
        action.setObjectName(name)
        action.setShortcut(shortcut(name))
        action.setShortcutContext(Qt.ShortcutContext.WidgetWithChildrenShortcut)
        description = next(d for n, _, _, d in SHORTCUTS if n == name)
        action.setToolTip(f"{description} ({action.shortcut().toString(QKeySequence.SequenceFormat.NativeText)})")
        action.setStatusTip(description)
        action.setCheckable(checkable)
        action.triggered.connect(slot)
        self.addAction(action)
        return action

    def show_reports(self, title: str, reports: list[dict], muscle: str | None = None) -> None:
        """Keep a propagation's or interpolation's per-slice reports for ``muscle`` (the current one by
        default) and list them (slice, status, area, message) while it is the current muscle."""
        muscle = self.muscle if muscle is None else muscle
        self.reports[muscle] = (title, reports)
        if muscle == self.muscle:
            self.refine_panel.report_box.show_reports(title, reports)

    def menus(self) -> list[QMenu]:
        menu = QMenu("&Outline", self)
        for action in self.tool_actions.values():
            menu.addAction(action)
        menu.addSeparator()
        for action in self.op_actions.values():
            menu.addAction(action)
        return [menu]

    def close_workspace(self) -> None:
        """Save the notes being typed and stop background work (the study is changing)."""
        self.catalogue.flush_notes()
        for task in (self._rough_task, self._long_task):
            if task is not None:
                task.cancel()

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

import inspect
import json
import re
from importlib import resources

import numpy as np
from PySide6.QtCore import QRectF, Qt, Signal
from PySide6.QtGui import QAction, QActionGroup, QBrush, QColor, QKeySequence, QPen
from PySide6.QtWidgets import (
    QAbstractItemView,
    QButtonGroup,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGraphicsEllipseItem,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QMenu,
    QProgressBar,
    QPushButton,
    QSlider,
    QSplitter,
    QStackedWidget,
    QTableWidget,
    QTableWidgetItem,
    QToolBar,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from app.document import StudyDocument
from app.outline_commands import OutlineStore, push_edits
from app.shortcuts import SHORTCUTS, shortcut, show_shortcuts
from app.worker import run_task
from app.workspaces.slices import SlicesWorkspace
from pipeline.errors import MuscleBenchError
from pipeline.io.outlines import OutlineEdit, SliceOutline, list_outlined_muscles
from pipeline.outline import refine
from pipeline.outline.annotations import (
    add_reference_images,
    load_notes,
    load_tendon_colour,
    muscle_lightness,
    reference_images,
    save_notes,
    save_tendon_colour,
)
from pipeline.outline.propagate import interpolate_outlines, propagate_muscle
from pipeline.outline.rough import RoughOutlineParams, rough_outline
from pipeline.outline.threshold import (
    TendonColour,
    sample_tendon_colour,
    study_threshold,
    threshold_to_dict,
)
from widgets.lasso_tool import StrokeItem
from widgets.muscle_catalogue import MuscleCatalogueWidget
from widgets.outline_items import STATUS_COLOURS, OutlineItem, muscle_colour
from widgets.slice_strip import SliceStripWidget
from widgets.threshold_panel import ThresholdPanel

#: Tools: name -> (button text, stroke mode of the StrokeItem or None).
TOOLS = {
    "seed": ("Seed", None),
    "tendon_colour": ("Tendon colour", None),
    "vertex": ("Vertices", None),
    "lasso_add": ("Lasso +", "lasso"),
    "lasso_subtract": ("Lasso −", "lasso"),
    "brush": ("Brush", "brush"),
    "brush_erase": ("Brush −", "brush"),
    "cut": ("Cut", "cut"),
    "tendon": ("Tendon", "lasso"),
}

STEPS = ("1  Reference", "2  Rough outline", "3  Refine")
#: The tendon lightness slider's start (CIE L*): :func:`pipeline.outline.refine.mark_tendon_lightness`'s default.
TENDON_LIGHTNESS = inspect.signature(refine.mark_tendon_lightness).parameters["min_lightness"].default
#: How much lighter (CIE L*) than the muscle a tendon colour sample must be.
TENDON_CONTRAST = 10.0
CURRENT_COLOUR = QColor(60, 230, 90)
NEIGHBOUR_COLOURS = (QColor(120, 200, 255), QColor(255, 170, 90))


_SLICE_NUMBER = re.compile(r"\b(slices?|between|from) (\d+)(?:( and | to | or )(\d+))?\b")


def one_based_message(message: str) -> str:
    """A pipeline message with its 0-based slice numbers counted from 1, as the editor shows them.

    Rewrites "slice N", "slices N and M", "between N and M", "from N to M"
    ("slice 3: interpolated between 2 and 5" -> "slice 4: interpolated
    between 3 and 6").
    """

    def shift(m: re.Match) -> str:
        second = f"{m.group(3)}{int(m.group(4)) + 1}" if m.group(4) else ""
        return f"{m.group(1)} {int(m.group(2)) + 1}{second}"

    return _SLICE_NUMBER.sub(shift, message)


def load_catalogue() -> list[dict]:
    """The thesis' Tables 1.1 and 1.2 from ``resources/muscles.json`` ([] when absent)."""
    try:
        text = resources.files("resources").joinpath("muscles.json").read_text(encoding="utf-8")
    except (FileNotFoundError, OSError):
        return []
    obj = json.loads(text)
    entries = obj.get("muscles", []) if isinstance(obj, dict) else obj
    out = []
    for e in entries:
        if isinstance(e, dict) and e.get("name"):
            table = str(e.get("table", ""))
            modelled = e.get("modelled", table == "1.1")
            out.append(
                {
                    "name": e["name"],
                    "origin": _text(e.get("origin", "")),
                    "insertion": _text(e.get("insertion", "")),
                    "modelled": bool(modelled),
                    "table": table,
                }
            )
    return out


def _text(value) -> str:
    return ", ".join(map(str, value)) if isinstance(value, (list, tuple)) else str(value)


def study_muscles(study) -> list[str]:
    """Muscles the study knows: its outline files and, for a phantom, its truth."""
    names = set(list_outlined_muscles(study))
    if study.synthetic and (study.root / "truth").is_dir():
        from pipeline.phantom.generate import load_truth

        try:
            names |= {m.name for m in load_truth(study).muscles}
        except (MuscleBenchError, OSError, ValueError):
            pass
    return sorted(names)


def _rough_task(image, seed, params, tendon, *, progress, cancelled):
    progress("rough outline", 0.0)
    return rough_outline(image, seed, params=params, tendon=tendon)


def _propagate_task(study, outlines, start, stop, threshold, others, tendon, reference, *, progress, cancelled):
    progress("propagate", 0.0)
    return propagate_muscle(
        study, outlines, start=start, stop=stop, threshold=threshold, others=others, tendon=tendon, reference=reference
    )


def _interpolate_task(outlines, shape, pixel_mm, *, progress, cancelled):
    progress("interpolate", 0.0)
    return interpolate_outlines(outlines, shape, pixel_mm=pixel_mm)


EMPTY = SliceOutline(regions=[])


class SliceEditorWorkspace(SlicesWorkspace):
    """Outline muscles slice by slice (see the module docstring)."""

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
        self._help_action: QAction | None = None
        self.messages: list[str] = []

        # -- scene items ------------------------------------------------
        scene = self.view.scene()
        self.outline_item = OutlineItem(colour=CURRENT_COLOUR)
        self.neighbour_items = [OutlineItem(colour=c, faint=True) for c in NEIGHBOUR_COLOURS]
        self.other_items: list[OutlineItem] = []
        self.stroke = StrokeItem(study.shape)
        self.seed_marker = QGraphicsEllipseItem(QRectF(-3, -3, 6, 6))
        self.seed_marker.setPen(QPen(QColor(255, 255, 0), 0))
        self.seed_marker.setBrush(QBrush(QColor(255, 60, 60)))
        self.seed_marker.setZValue(20)
        self.seed_marker.setFlag(QGraphicsEllipseItem.GraphicsItemFlag.ItemIgnoresTransformations)
        self.seed_marker.setVisible(False)
        for item in (self.outline_item, *self.neighbour_items, self.stroke, self.seed_marker):
            scene.addItem(item)

        # -- panels -----------------------------------------------------
        self.catalogue = MuscleCatalogueWidget(load_catalogue(), self)
        self.catalogue.set_study_muscles(study_muscles(study))
        self.threshold_panel = ThresholdPanel(study_threshold(study), self)
        self.refine_panel = self._build_refine_panel()
        self.side = QStackedWidget(self)
        for page in (self.catalogue, self._wrap_threshold_panel(), self.refine_panel):
            self.side.addWidget(page)
        self.side.setMinimumWidth(300)
        self.strip = SliceStripWidget(study.image, study.n_slices, radius=3, parent=self)
        self.toolbar = self._build_toolbar()
        self.progress = QProgressBar(self)
        self.cancel_button = QPushButton("Cancel", self)
        progress_row = QHBoxLayout()
        progress_row.addWidget(self.progress, 1)
        progress_row.addWidget(self.cancel_button)
        self.progress.setVisible(False)
        self.cancel_button.setVisible(False)

        layout: QVBoxLayout = self.layout()
        layout.removeWidget(self.view)
        self.splitter = QSplitter(Qt.Orientation.Horizontal, self)
        self.splitter.addWidget(self.side)
        self.splitter.addWidget(self.view)
        self.splitter.setStretchFactor(1, 1)
        self.splitter.setSizes([360, 1000])
        layout.insertWidget(0, self.toolbar)
        layout.insertWidget(1, self.splitter, 1)
        layout.addLayout(progress_row)
        layout.addWidget(self.strip)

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

        if not document.current_muscle:
            names = study_muscles(study) or self.catalogue.muscle_names()
            if names:
                document.set_muscle(names[0])
        self._on_document_muscle_changed(document.current_muscle)
        self.set_step(0)
        self.set_tool("seed")
        self._install_help_action()

    # -- construction ---------------------------------------------------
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

    def _build_toolbar(self) -> QWidget:
        bar = QToolBar("Outline steps", self)
        self.step_buttons = QButtonGroup(self)
        for i, text in enumerate(STEPS):
            button = QToolButton(bar)
            button.setText(f"Step {text}")
            button.setCheckable(True)
            self.step_buttons.addButton(button, i)
            bar.addWidget(button)
        self.step_buttons.idClicked.connect(self.set_step)
        bar.addSeparator()
        bar.addWidget(QLabel(" Muscle ", bar))
        self.muscle_box = QComboBox(bar)
        self.muscle_box.setMinimumWidth(180)
        self.muscle_box.setEditable(False)
        self.muscle_box.addItems(self.catalogue.muscle_names())
        self.muscle_box.activated.connect(lambda i: self.document.set_muscle(self.muscle_box.itemText(i)))
        bar.addWidget(self.muscle_box)
        bar.addSeparator()
        self.show_all_box = QCheckBox("All muscles", bar)
        self.show_all_box.setToolTip("Show every muscle's outline on this slice, each in its colour (A)")
        self.show_all_box.toggled.connect(self._refresh_overlays)
        self._make_action("show_all", "All muscles", lambda: self.show_all_box.toggle())
        bar.addWidget(self.show_all_box)
        tools = QToolBar("Outline tools", self)
        self.tool_group = QActionGroup(self)
        self.tool_group.setExclusive(True)
        self.tool_actions: dict[str, QAction] = {}
        for name, (text, _) in TOOLS.items():
            action = self._make_action(name, text, lambda _=False, n=name: self.set_tool(n), checkable=True)
            self.tool_group.addAction(action)
            self.tool_actions[name] = action
            tools.addAction(action)
        tools.addSeparator()
        self.op_actions: dict[str, QAction] = {}
        for name, text, slot in (
            ("propagate_backward", "◀ Propagate", lambda: self.propagate(-1)),
            ("propagate_forward", "Propagate ▶", lambda: self.propagate(1)),
            ("interpolate", "Interpolate", self.interpolate),
            ("erase_islands", "Erase islands", lambda: self.apply_refinement("erase_islands")),
            ("fill_holes", "Fill holes", lambda: self.apply_refinement("fill_holes")),
            ("smooth", "Smooth", lambda: self.apply_refinement("smooth")),
            ("simplify", "Simplify", lambda: self.apply_refinement("simplify")),
            ("delete_outline", "Delete", self.delete_outline),
        ):
            action = self._make_action(name, text, slot)
            self.op_actions[name] = action
            tools.addAction(action)
        self.tools_bar = tools
        box = QWidget(self)
        rows = QVBoxLayout(box)
        rows.setContentsMargins(0, 0, 0, 0)
        rows.setSpacing(0)
        rows.addWidget(bar)
        rows.addWidget(tools)
        return box

    def _wrap_threshold_panel(self) -> QWidget:
        page = QWidget(self)
        box = QVBoxLayout(page)
        box.setContentsMargins(4, 4, 4, 4)
        hint = QLabel(
            "Click inside the muscle (seed tool, S). The ray runs anterior (up) to the first "
            "pixel outside the threshold and follows the border from there. Moving a slider "
            "re-runs the outline from the same seed. Where the muscle has a light tendon, click "
            "it once with the Tendon colour tool (K): outlines then take it in.",
            page,
        )
        hint.setWordWrap(True)
        box.addWidget(hint)
        box.addWidget(self.threshold_panel, 1)
        return page

    def _build_refine_panel(self) -> QWidget:
        page = QWidget(self)
        form = QFormLayout(page)
        self.smooth_radius = QDoubleSpinBox(page)
        self.smooth_radius.setRange(0.3, 10.0)
        self.smooth_radius.setValue(1.5)
        self.smooth_radius.setSuffix(" px")
        self.simplify_tolerance = QDoubleSpinBox(page)
        self.simplify_tolerance.setRange(0.0, 10.0)
        self.simplify_tolerance.setValue(0.7)
        self.simplify_tolerance.setSuffix(" px")
        self.brush_radius = QDoubleSpinBox(page)
        self.brush_radius.setRange(0.5, 60.0)
        self.brush_radius.setSingleStep(0.5)
        self.brush_radius.setValue(self.stroke.brush_radius)
        self.brush_radius.setSuffix(" px")
        self.brush_radius.setToolTip("Radius of the brush (B paints, Shift+B erases)")
        self.brush_radius.valueChanged.connect(self._on_brush_radius_changed)
        self.outline_info = QLabel(page)
        self.outline_info.setWordWrap(True)
        legend = QLabel(
            " ".join(f"<span style='color:{c.name()}'>■</span> {s}" for s, c in STATUS_COLOURS.items() if s != "truth"),
            page,
        )
        hint = QLabel(
            "Vertices (V): drag a handle, double-click an edge to insert, Ctrl+click to delete. "
            "Lasso (L, Shift+L): draw around an area. Brush (B, Shift+B): paint or erase along "
            "the stroke. Cut (C): draw across the join; the seed's side is kept (without a seed "
            "on this slice, click the side to keep). Tendon (T): draw around the tendon part. "
            "] and [ propagate, I interpolates.",
            page,
        )
        hint.setWordWrap(True)
        form.addRow(hint)
        form.addRow("Brush radius", self.brush_radius)
        form.addRow("Smoothing", self.smooth_radius)
        form.addRow("Simplify tolerance", self.simplify_tolerance)
        form.addRow(self._build_tendon_box(page))
        form.addRow("This slice", self.outline_info)
        form.addRow("Status", legend)
        form.addRow(self._build_report_box(page))
        return page

    def _build_tendon_box(self, parent: QWidget) -> QWidget:
        box = QGroupBox("Tendon", parent)
        rows = QFormLayout(box)
        self.tendon_lightness = QSlider(Qt.Orientation.Horizontal, box)
        self.tendon_lightness.setRange(5, 95)
        self.tendon_lightness.setValue(round(TENDON_LIGHTNESS))
        self.tendon_lightness_label = QLabel(box)
        self.tendon_lightness_label.setMinimumWidth(48)
        self.tendon_lightness.valueChanged.connect(lambda v: self.tendon_lightness_label.setText(f"L* ≥ {v}"))
        self.tendon_lightness_label.setText(f"L* ≥ {self.tendon_lightness.value()}")
        slider_row = QHBoxLayout()
        slider_row.addWidget(self.tendon_lightness, 1)
        slider_row.addWidget(self.tendon_lightness_label)
        self.tendon_lightness_button = QPushButton("Mark tendon by lightness", box)
        self.tendon_lightness_button.setToolTip(
            "Mark as tendon the pixels inside this slice's outline at least "
            "as light as the slider (CIE L*); lasso with T to adjust"
        )
        self.tendon_lightness_button.clicked.connect(lambda: self.mark_tendon_by_lightness())
        rows.addRow("Lightness", slider_row)
        rows.addRow(self.tendon_lightness_button)
        return box

    def _build_report_box(self, parent: QWidget) -> QWidget:
        box = QGroupBox("Last propagation / interpolation", parent)
        rows = QVBoxLayout(box)
        self.report_title = QLabel("nothing run yet", box)
        self.report_table = QTableWidget(0, 4, box)
        self.report_table.setHorizontalHeaderLabels(["Slice", "Status", "Area mm²", "Message"])
        self.report_table.verticalHeader().setVisible(False)
        self.report_table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.report_table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        header = self.report_table.horizontalHeader()
        for col in range(3):
            header.setSectionResizeMode(col, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(3, QHeaderView.ResizeMode.Stretch)
        self.report_table.setMinimumHeight(140)
        self.report_table.cellDoubleClicked.connect(self._on_report_table_double_clicked)
        rows.addWidget(self.report_title)
        rows.addWidget(self.report_table)
        return box

    def show_reports(self, title: str, reports: list[dict]) -> None:
        """List a propagation's or interpolation's per-slice reports (slice, status, area, message)."""
        self.report_title.setText(title)
        self.report_table.setRowCount(len(reports))
        for row, report in enumerate(reports):
            message = report["message"]
            prefix = f"slice {report['slice']}: "
            if message.startswith(prefix):  # the slice column says it already
                message = message[len(prefix) :]
            message = one_based_message(message)
            values = (str(report["slice"] + 1), report["status"], f"{report['area_mm2']:.1f}", message)
            for col, value in enumerate(values):
                item = QTableWidgetItem(value)
                item.setData(Qt.ItemDataRole.UserRole, int(report["slice"]))
                if col == 1:
                    colour = STATUS_COLOURS.get(report["status"])
                    if colour is not None:
                        item.setForeground(QBrush(colour))
                if col == 3:
                    item.setToolTip(value)
                self.report_table.setItem(row, col, item)

    def _on_report_table_double_clicked(self, row: int, col: int) -> None:
        item = self.report_table.item(row, 0)
        if item is not None:
            self.document.set_slice(int(item.data(Qt.ItemDataRole.UserRole)))

    def _on_brush_radius_changed(self, value: float) -> None:
        self.stroke.brush_radius = float(value)
        self.stroke.update()

    def _install_help_action(self) -> None:
        help_menu = getattr(self.window(), "help_menu", None)
        if help_menu is None:
            return
        self._help_action = QAction("&Keyboard shortcuts", self.window())
        self._help_action.setShortcut(QKeySequence("F1"))
        self._help_action.triggered.connect(lambda: show_shortcuts(self.window()))
        help_menu.insertAction(help_menu.actions()[0] if help_menu.actions() else None, self._help_action)

    def menus(self) -> list[QMenu]:
        menu = QMenu("&Outline", self)
        for action in self.tool_actions.values():
            menu.addAction(action)
        menu.addSeparator()
        for action in self.op_actions.values():
            menu.addAction(action)
        return [menu]

    def close_workspace(self) -> None:
        """Stop background work and take the Help entry away (the study is changing)."""
        self.catalogue.flush_notes()
        for task in (self._rough_task, self._long_task):
            if task is not None:
                task.cancel()
        if self._help_action is not None:
            help_menu = getattr(self.window(), "help_menu", None)
            if help_menu is not None:
                help_menu.removeAction(self._help_action)
            self._help_action = None

    # -- state ------------------------------------------------------------
    @property
    def muscle(self) -> str:
        return self.document.current_muscle

    def current_outline(self, k: int | None = None) -> SliceOutline | None:
        """The current muscle's outline on slice ``k`` (the current slice by default)."""
        if not self.muscle:
            return None
        k = self.document.current_slice if k is None else k
        return self.store.get(self.muscle).slices.get(int(k))

    def set_step(self, step: int) -> None:
        """Show step ``step`` (0 reference, 1 rough outline, 2 refine) and pick its tool."""
        self.step_buttons.button(step).setChecked(True)
        self.side.setCurrentIndex(step)
        if step == 1:
            self.set_tool("seed")
        elif step == 2 and self.tool == "seed":
            self.set_tool("vertex")

    def set_tool(self, name: str) -> None:
        """Make ``name`` (a key of :data:`TOOLS`) the active tool."""
        if name not in TOOLS:
            raise MuscleBenchError(f"no tool {name!r}; tools are {', '.join(TOOLS)}")
        self.tool = name
        self.tool_actions[name].setChecked(True)
        self._pending_cut = None
        self.outline_item.set_editable(name == "vertex")
        colours = {
            "lasso_subtract": QColor(255, 90, 90),
            "brush_erase": QColor(255, 90, 90),
            "tendon": QColor(200, 200, 255),
            "cut": QColor(255, 255, 0),
        }
        self.stroke.set_mode(TOOLS[name][1], colours.get(name, QColor(120, 255, 120)))
        self.view.viewport().setCursor(Qt.CursorShape.CrossCursor if name != "vertex" else Qt.CursorShape.ArrowCursor)

    def _say(self, text: str) -> None:
        self.document.message.emit(text)

    # -- refresh ------------------------------------------------------------
    def _show_slice(self, k: int) -> None:
        super()._show_slice(k)
        if hasattr(self, "strip"):
            self._pending_cut = None
            self._refresh_overlays()

    def _on_document_muscle_changed(self, name: str) -> None:
        self.catalogue.select_muscle(name)
        if name and self.muscle_box.findText(name) < 0:
            self.muscle_box.addItem(name)
        self.muscle_box.setCurrentIndex(self.muscle_box.findText(name))
        if name:
            try:
                self.catalogue.set_notes(load_notes(self.document.study, name))
                self.catalogue.set_reference_images(reference_images(self.document.study, name))
            except MuscleBenchError as exc:
                self._say(str(exc))
        self._show_tendon_colour()
        self._refresh_overlays()

    def _on_document_outlines_changed(self, muscle: str) -> None:
        if muscle not in self.catalogue.muscle_names():
            self.catalogue.set_study_muscles([*study_muscles(self.document.study), muscle])
            self._sync_muscle_box()
        self._refresh_overlays()

    def _sync_muscle_box(self) -> None:
        self.muscle_box.blockSignals(True)
        self.muscle_box.clear()
        self.muscle_box.addItems(self.catalogue.muscle_names())
        self.muscle_box.setCurrentIndex(self.muscle_box.findText(self.muscle))
        self.muscle_box.blockSignals(False)

    def _refresh_overlays(self) -> None:
        k = self.document.current_slice
        try:
            outlines = self.store.get(self.muscle) if self.muscle else None
        except MuscleBenchError as exc:
            self._say(str(exc))
            outlines = None
        slices = outlines.slices if outlines is not None else {}
        self.outline_item.set_outline(slices.get(k))
        for item, kk in zip(self.neighbour_items, (k - 1, k + 1)):
            item.set_outline(slices.get(kk))
        self.strip.set_outlines(slices)
        self.strip.set_current(k)
        seed = self.seeds.get((self.muscle, k))
        self.seed_marker.setVisible(seed is not None)
        if seed is not None:
            self.seed_marker.setPos(seed[0] + 0.5, seed[1] + 0.5)
        self._refresh_other_muscles(k)
        current = slices.get(k)
        if current is None:
            self.outline_info.setText("no outline")
        else:
            mm2 = current.area_px * self.document.study.pixel_mm**2
            self.outline_info.setText(
                f"{current.status}, {len(current.regions)} part(s), {current.n_points} vertices, "
                f"{mm2:.1f} mm² ({current.tendon_area_px / max(current.area_px, 1e-9):.0%} tendon)"
                f"{', by ' + current.author if current.author else ''}"
            )

    def _refresh_other_muscles(self, k: int) -> None:
        for item in self.other_items:
            self.view.scene().removeItem(item)
        self.other_items = []
        if not self.show_all_box.isChecked():
            return
        names = sorted(set(list_outlined_muscles(self.document.study)) | {self.muscle} - {""})
        for name in names:
            if name == self.muscle:
                continue
            try:
                outline = self.store.get(name).slices.get(k)
            except MuscleBenchError as exc:
                self._say(str(exc))
                continue
            if outline is None:
                continue
            item = OutlineItem(outline, colour=muscle_colour(name, names))
            item.setToolTip(name)
            self.view.scene().addItem(item)
            self.other_items.append(item)

    # -- editing ------------------------------------------------------------
    def commit(self, k: int, after: SliceOutline | None, label: str, *, merge_key=None) -> bool:
        """Push the current muscle's new outline ``after`` on slice ``k``; False (and a message) on error."""
        if not self.muscle:
            self._say("Choose a muscle first (Step 1, the catalogue).")
            return False
        try:
            before = self.current_outline(k)
            push_edits(
                self.document, self.store, [OutlineEdit(self.muscle, int(k), before, after, label)], merge_key=merge_key
            )
        except MuscleBenchError as exc:
            self._say(str(exc))
            self._refresh_overlays()
            return False
        return True

    def _refine(self, label: str, fn, *args, **kwargs) -> bool:
        """Apply the pipeline refinement ``fn(outline, *args, **kwargs)`` to this slice's outline."""
        k = self.document.current_slice
        current = self.current_outline(k)
        try:
            after = fn(current if current is not None else EMPTY, *args, **kwargs)
        except MuscleBenchError as exc:
            self._say(f"{label}: {exc}")
            self._refresh_overlays()
            return False
        return self.commit(k, after, label)

    def apply_refinement(self, name: str) -> bool:
        """Erase islands, fill holes, smooth or simplify this slice's outline."""
        if name == "erase_islands":
            return self._refine("erase islands", refine.erase_islands)
        if name == "fill_holes":
            return self._refine("fill holes", refine.fill_holes)
        if name == "smooth":
            return self._refine("smooth", refine.smooth_outline, radius_px=self.smooth_radius.value())
        if name == "simplify":
            return self._refine("simplify", refine.simplify_outline, tolerance_px=self.simplify_tolerance.value())
        raise MuscleBenchError(f"no refinement {name!r}")

    def mark_tendon_by_lightness(self, min_lightness: float | None = None) -> bool:
        """Mark as tendon the pixels of this slice's outline with L* of at least ``min_lightness``
        (the slider's value by default); one undo step."""
        if min_lightness is None:
            min_lightness = float(self.tendon_lightness.value())
        k = self.document.current_slice
        if self.current_outline(k) is None:
            self._say(f"Slice {k + 1} has no outline of {self.muscle} to mark the tendon in.")
            return False
        return self._refine(
            "mark tendon (lightness)",
            refine.mark_tendon_lightness,
            self.document.study.image(k),
            min_lightness=min_lightness,
        )

    def delete_outline(self) -> bool:
        k = self.document.current_slice
        if self.current_outline(k) is None:
            self._say(f"Slice {k + 1} has no outline of {self.muscle} to delete.")
            return False
        return self.commit(k, None, "delete outline")

    # -- tendon colour ------------------------------------------------------
    def tendon_colour(self) -> TendonColour | None:
        """The current muscle's tendon colour sample (``None`` when it has none)."""
        if not self.muscle:
            return None
        return load_tendon_colour(self.document.study, self.muscle)[0]

    def _muscle_lightness(self, k: int) -> tuple[float | None, str]:
        """The current muscle's L* on slice ``k`` (its outline, else its seed), else on its nearest outlined slice."""
        study = self.document.study
        slices = self.store.get(self.muscle).slices
        light = muscle_lightness(study.image(k), slices.get(k), self.seeds.get((self.muscle, k)))
        if light is not None:
            return light, f"on slice {k + 1}"
        for kk in sorted(slices, key=lambda j: abs(j - k)):
            light = muscle_lightness(study.image(kk), slices[kk])
            if light is not None:
                return light, f"on slice {kk + 1}"
        return None, ""

    def sample_tendon(self, x: float, y: float) -> bool:
        """Sample the current muscle's tendon colour at ``(x, y)`` (outline coordinates) on this slice.

        The sample must be at least :data:`TENDON_CONTRAST` L* lighter than
        the muscle (its outline or seed on this slice, else its nearest
        outlined slice; with neither, lighter than the tendon lightness
        default); otherwise nothing changes and the status bar says why.
        The accepted sample is saved in ``study.json`` and, in Step 2 with
        a seed on this slice, the rough outline is re-run with it.
        """
        if not self.muscle:
            self._say("Choose a muscle first (Step 1, the catalogue).")
            return False
        study, k, muscle = self.document.study, self.document.current_slice, self.muscle
        try:
            prefilter = self.threshold_panel.threshold().prefilter
            tendon = sample_tendon_colour(study.image(k), (x, y), prefilter=prefilter)
            muscle_l, where = self._muscle_lightness(k)
        except MuscleBenchError as exc:
            self._say(f"Tendon colour: {exc}")
            return False
        light = tendon.mean_lab[0]
        if muscle_l is not None and light < muscle_l + TENDON_CONTRAST:
            self._say(
                f"Tendon colour: the click at ({x:.0f}, {y:.0f}) on slice {k + 1} has L* {light:.0f}, not "
                f"lighter than {muscle} (L* {muscle_l:.0f} {where}) by {TENDON_CONTRAST:g}; click the light "
                f"tendon. Nothing changed."
            )
            return False
        if muscle_l is None and light < TENDON_LIGHTNESS:
            self._say(
                f"Tendon colour: the click at ({x:.0f}, {y:.0f}) on slice {k + 1} has L* {light:.0f}, darker "
                f"than tendon (L* {TENDON_LIGHTNESS:g} or more); click the light tendon. Nothing changed."
            )
            return False
        place = {"slice": k, "x": int(round(x)), "y": int(round(y))}
        try:
            save_tendon_colour(study, muscle, tendon, place)
        except (MuscleBenchError, OSError) as exc:
            self._say(f"Cannot save the tendon colour in study.json: {exc}")
            return False
        self._show_tendon_colour()
        self._say(
            f"Tendon colour of {muscle} sampled on slice {k + 1} at ({place['x']}, {place['y']}): L* {light:.0f}"
            + (f" (the muscle {muscle_l:.0f})" if muscle_l is not None else "")
            + "; rough outlines and propagation now take it in."
        )
        seed = self.seeds.get((muscle, k))
        if seed is not None and self.side.currentIndex() == 1:
            self.place_seed(*seed)
        return True

    def clear_tendon_colour(self) -> bool:
        """Forget the current muscle's tendon colour (outlines already made keep their tendon)."""
        if not self.muscle or self.tendon_colour() is None:
            return False
        try:
            save_tendon_colour(self.document.study, self.muscle, None)
        except (MuscleBenchError, OSError) as exc:
            self._say(f"Cannot save study.json: {exc}")
            return False
        self._show_tendon_colour()
        self._say(f"Tendon colour of {self.muscle} cleared: outlines take the muscle colour only.")
        return True

    def _show_tendon_colour(self) -> None:
        try:
            tendon, place = load_tendon_colour(self.document.study, self.muscle) if self.muscle else (None, {})
        except MuscleBenchError as exc:
            self._say(str(exc))
            tendon, place = None, {}
        where = (
            f"clicked on slice {place['slice'] + 1} at ({place.get('x', '?')}, {place.get('y', '?')})"
            if "slice" in place
            else ""
        )
        self.threshold_panel.set_tendon_colour(tendon, where)

    # -- seed and rough outline ------------------------------------------
    def place_seed(self, x: float, y: float) -> None:
        """Outline the current muscle around seed ``(x, y)`` (outline coordinates) on this slice.

        The work runs off the GUI thread; the outline is pushed when it is
        done. Re-running from the same seed (a retuned threshold) merges
        into the same undo step.
        """
        if not self.muscle:
            self._say("Choose a muscle first (Step 1, the catalogue).")
            return
        study = self.document.study
        h, w = study.shape
        k = self.document.current_slice
        if not (-0.5 <= x < w - 0.5 and -0.5 <= y < h - 0.5):
            self._say(f"The seed ({x:.0f}, {y:.0f}) is outside the {w}x{h} image; click inside the muscle.")
            return
        try:
            params = RoughOutlineParams(threshold=self.threshold_panel.threshold())
            tendon = self.tendon_colour()
        except MuscleBenchError as exc:
            self._say(str(exc))
            return
        self.seed_marker.setPos(x + 0.5, y + 0.5)
        self.seed_marker.setVisible(True)
        self._rough_generation += 1
        generation, muscle = self._rough_generation, self.muscle
        task = run_task(_rough_task, study.image(k), (x, y), params, tendon, parent=self)
        task.finished.connect(lambda result: self._on_rough_finished(generation, muscle, k, (x, y), result))
        task.failed.connect(lambda exc: self._on_rough_failed(generation, muscle, k, exc))
        self._rough_task = task

    def _on_rough_finished(self, generation, muscle, k, seed, result) -> None:
        if generation != self._rough_generation or muscle != self.muscle:
            return
        self._rough_task = None
        self.seeds[(muscle, k)] = seed
        if result.reference is not None:
            self.seed_references[muscle] = result.reference
        if self.commit(k, result.outline, "rough outline", merge_key=(muscle, k, seed)):
            tendon = f", {result.outline.tendon_area_px:.0f} px of it tendon" if result.outline.tendon else ""
            self._say(
                f"Rough outline of {muscle} on slice {k + 1}: {result.outline.area_px:.0f} px{tendon}, "
                f"{result.outline.n_points} vertices"
            )
        self._refresh_overlays()

    def _on_rough_failed(self, generation, muscle, k, exc) -> None:
        if generation != self._rough_generation:
            return
        self._rough_task = None
        if (muscle, k) not in self.seeds:
            self.seed_marker.setVisible(False)
        self._say(f"Rough outline: {exc}" if isinstance(exc, ValueError) else f"Rough outline failed: {exc!r}")
        self._refresh_overlays()

    def _on_threshold_changed(self, threshold) -> None:
        study = self.document.study
        study.thresholds = {**(study.thresholds or {}), "outline": threshold_to_dict(threshold)}
        try:
            study.save()
        except OSError as exc:
            self._say(f"Cannot save the threshold in study.json: {exc}")
        seed = self.seeds.get((self.muscle, self.document.current_slice))
        if seed is not None and self.side.currentIndex() == 1:
            self.place_seed(*seed)

    # -- view events ----------------------------------------------------------
    def _on_view_pixel_clicked(self, col: float, row: float, button) -> None:
        if button != Qt.MouseButton.LeftButton or self.tool not in ("seed", "tendon_colour"):
            return
        self.threshold_panel.flush()
        if self.tool == "tendon_colour":
            self.sample_tendon(col - 0.5, row - 0.5)
        else:
            self.place_seed(col - 0.5, row - 0.5)

    def _vertex_edit(self, label: str, fn, region: int, ring: int, index: int, *xy) -> None:
        ref = refine.VertexRef(region, ring, index)
        current = self.current_outline()
        if current is None:
            return
        self._refine(label, lambda outline: fn(outline, ref, *xy))

    def _on_outline_drag_finished(self, region: int, ring: int, index: int, x: float, y: float) -> None:
        self._vertex_edit("move vertex", refine.move_vertex, region, ring, index, (x, y))

    def _on_outline_vertex_insert(self, region: int, ring: int, index: int, x: float, y: float) -> None:
        self._vertex_edit("insert vertex", refine.insert_vertex, region, ring, index, (x, y))

    def _on_outline_vertex_delete(self, region: int, ring: int, index: int) -> None:
        self._vertex_edit("delete vertex", refine.delete_vertex, region, ring, index)

    def _on_stroke_finished(self, mode: str, points: np.ndarray) -> None:
        self.apply_stroke(self.tool, points)

    def apply_stroke(self, tool: str, points) -> bool:
        """Apply a drawn stroke with ``tool`` (lasso_add, lasso_subtract, brush, brush_erase, cut, tendon)."""
        points = np.asarray(points, float).reshape(-1, 2)
        k = self.document.current_slice
        if tool in ("brush", "brush_erase"):
            erase = tool == "brush_erase"
            return self._refine(
                "brush erase" if erase else "brush",
                refine.paint_stroke,
                points,
                self.brush_radius.value(),
                self.document.study.shape,
                erase=erase,
            )
        if tool == "lasso_add":
            return self._refine("lasso add", refine.add_lasso, points)
        if tool == "lasso_subtract":
            return self._refine("lasso subtract", refine.subtract_lasso, points)
        if tool == "tendon":
            return self._refine("mark tendon", refine.mark_tendon_lasso, points)
        if tool == "cut":
            is_click = len(points) < 2 or np.ptp(points, axis=0).max() < 2.0
            if is_click and self._pending_cut is not None:
                line, self._pending_cut = self._pending_cut, None
                return self._refine("cut", refine.cut_outline, line, tuple(points[-1]))
            if is_click:
                self._say("Cut: draw a line across the join, beyond the outline at both ends.")
                return False
            seed = self.seeds.get((self.muscle, k))
            if seed is None:
                self._pending_cut = points
                self._say("Cut: now click the side to keep.")
                return False
            return self._refine("cut", refine.cut_outline, points, seed)
        raise MuscleBenchError(f"no stroke tool {tool!r}")

    # -- propagation and interpolation -------------------------------------
    def propagate(self, step: int) -> None:
        """Propagate this slice's outline to the slice ``step`` away (+1 inferior, -1 superior), then go there."""
        k = self.document.current_slice
        target = k + step
        if not 0 <= target < self.document.study.n_slices:
            self._say(f"There is no slice {target + 1} to propagate to.")
            return
        if self.current_outline(k) is None:
            self._say(f"Slice {k + 1} has no outline of {self.muscle} to propagate.")
            return
        try:
            threshold = self.threshold_panel.threshold()
            tendon = self.tendon_colour()
        except MuscleBenchError as exc:
            self._say(str(exc))
            return
        study = self.document.study
        others = [self.store.get(m) for m in list_outlined_muscles(study) if m != self.muscle]
        self._start_long_task(
            "propagate",
            _propagate_task,
            study,
            self.store.get(self.muscle),
            k,
            target,
            threshold,
            others,
            tendon,
            self.seed_references.get(self.muscle),
            go_to=target,
        )

    def interpolate(self) -> None:
        """Interpolate the current muscle on the slices between its outlined ones."""
        if not self.muscle:
            self._say("Choose a muscle first (Step 1, the catalogue).")
            return
        outlines = self.store.get(self.muscle)
        keys = [k for k, s in outlines.slices.items() if s.status != "interpolated"]
        if len(keys) < 2:
            self._say(f"Interpolating {self.muscle} needs outlines on at least two slices; it has {len(keys)}.")
            return
        study = self.document.study
        self._start_long_task("interpolate", _interpolate_task, outlines, study.shape, study.pixel_mm)

    def _start_long_task(self, label: str, fn, *args, go_to: int | None = None) -> None:
        if self._long_task is not None:
            self._say("Still working on the previous request; wait or cancel it.")
            return
        muscle = self.muscle
        before = self.store.get(muscle)
        task = run_task(fn, *args, parent=self)
        task.progress.connect(
            lambda stage, f: (self.progress.setFormat(f"{label}: {stage} %p%"), self.progress.setValue(int(100 * f)))
        )
        task.finished.connect(lambda result: self._on_long_finished(label, muscle, before, result, go_to))
        task.failed.connect(lambda exc: self._on_long_ended(f"{label}: {one_based_message(str(exc))}"))
        task.cancelledDone.connect(lambda: self._on_long_ended(f"{label}: cancelled; nothing changed"))
        self._long_task = task
        self.progress.setRange(0, 100)
        self.progress.setValue(0)
        self.progress.setFormat(f"{label}: %p%")
        self.progress.setVisible(True)
        self.cancel_button.setVisible(True)

    def _on_long_ended(self, text: str) -> None:
        self._long_task = None
        self.progress.setVisible(False)
        self.cancel_button.setVisible(False)
        self._say(text)

    def _on_long_finished(self, label: str, muscle: str, before, result, go_to: int | None) -> None:
        outlines, reports = result
        report = one_based_message(reports[-1]["message"]) if reports else ""
        self.show_reports(f"{label} {muscle}: {len(reports)} slice(s)", reports)
        edits = []
        for k in sorted(set(before.slices) | set(outlines.slices)):
            old, new = before.slices.get(k), outlines.slices.get(k)
            if not (old is None and new is None) and not (old is not None and new is not None and old == new):
                edits.append(OutlineEdit(muscle, k, old, new, label))
        self._long_task = None
        self.progress.setVisible(False)
        self.cancel_button.setVisible(False)
        if not edits:
            self._say(f"{label}: nothing changed" + (f" ({report})" if report else ""))
            if go_to is not None and go_to in outlines.slices:
                self.document.set_slice(go_to)
            return
        try:
            push_edits(self.document, self.store, edits, label=f"{label} {muscle} ({len(edits)} slices)")
        except MuscleBenchError as exc:
            self._say(f"{label}: {exc}")
            return
        self._say(f"{label}: {len(edits)} slice(s) of {muscle} changed" + (f"; {report}" if report else ""))
        if go_to is not None and go_to in outlines.slices:
            self.document.set_slice(go_to)

    def _on_cancel_clicked(self) -> None:
        if self._long_task is not None:
            self._long_task.cancel()

    # -- notes and references -------------------------------------------------
    def _on_catalogue_notes_edited(self, muscle: str, text: str) -> None:
        try:
            save_notes(self.document.study, muscle, text)
        except (MuscleBenchError, OSError) as exc:
            self._say(f"Cannot save the notes on {muscle}: {exc}")

    def _on_catalogue_images_added(self, muscle: str, paths: list) -> None:
        try:
            add_reference_images(self.document.study, muscle, paths)
        except (MuscleBenchError, OSError) as exc:
            self._say(f"Cannot attach the reference images: {exc}")
        if muscle == self.muscle:
            self.catalogue.set_reference_images(reference_images(self.document.study, muscle))

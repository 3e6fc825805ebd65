"""The slice editor's actions on outlines: state, overlays, refinements,
strokes, the tendon colour, notes and references.

:class:`SliceEditorController` is mixed into
:class:`~app.workspaces.slice_editor.workspace.SliceEditorWorkspace`. Every
edit is one pipeline function's result pushed as an
:class:`~app.outline_commands.OutlineEditCommand` on the document's undo
stack; bad input is reported in the status bar and changes nothing.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt
from PySide6.QtGui import QColor

from app.errors import one_based_slices
from app.outline_commands import push_edits
from app.workspaces.slice_editor.messages import study_muscles
from app.workspaces.slice_editor.toolbar import TOOLS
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
from pipeline.outline.tendon import TENDON_CONTRAST, TENDON_LIGHTNESS, judge_tendon_sample
from pipeline.outline.threshold import TendonColour, sample_tendon_colour
from widgets.outline_items import OutlineItem, muscle_colour

EMPTY = SliceOutline(regions=[])


class SliceEditorController:
    """Outline editing actions of the slice editor."""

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

    # -- refresh ---------------------------------------------------------------
    def _show_slice(self, k: int) -> None:
        super()._show_slice(k)
        if hasattr(self, "strip"):
            self._pending_cut = None
            self._refresh_overlays()

    def _on_document_muscle_changed(self, name: str) -> None:
        self.catalogue.select_muscle(name)
        title, reports = self.reports.get(name, (f"nothing run on {name} yet" if name else "nothing run yet", []))
        self.refine_panel.report_box.show_reports(title, reports)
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
        seed = self.live_seed(k)
        self.seed_marker.setVisible(seed is not None or self._rough_task is not None)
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

    def live_seed(self, k: int | None = None) -> tuple[float, float] | None:
        """The current muscle's seed on slice ``k`` while the slice has its outline (undoing the outline ends it)."""
        k = self.document.current_slice if k is None else k
        if self.current_outline(k) is None:
            return None
        return self.seeds.get((self.muscle, k))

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

    # -- editing ---------------------------------------------------------------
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
            self._say(one_based_slices(str(exc)))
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
            self._say(f"{label}: {one_based_slices(str(exc))}")
            self._refresh_overlays()
            return False
        return self.commit(k, after, label)

    def apply_refinement(self, name: str) -> bool:
        """Apply the registered refinement ``name`` to this slice's outline (nothing, and a message, without one).

        The refinements are :data:`pipeline.outline.refine.REFINEMENTS`.
        """
        tool = refine.REFINEMENTS[name]
        k = self.document.current_slice
        if self.current_outline(k) is None:
            self._say(f"Slice {k + 1} has no outline of {self.muscle}: nothing to {tool.label.lower()}.")
            return False
        setting = {"smooth": self.smooth_radius, "simplify": self.simplify_tolerance}.get(name)
        return self._refine(tool.label.lower(), tool, None if setting is None else setting.value())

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

    def _on_brush_radius_changed(self, value: float) -> None:
        self.stroke.brush_radius = float(value)
        self.stroke.update()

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
            seed = self.live_seed(k)
            if seed is None:
                self._pending_cut = points
                self._say("Cut: now click the side to keep.")
                return False
            return self._refine("cut", refine.cut_outline, points, seed)
        raise MuscleBenchError(f"no stroke tool {tool!r}")

    # -- tendon colour ---------------------------------------------------------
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
        verdict = judge_tendon_sample(light, muscle_l)
        if verdict == "not lighter than the muscle":
            self._say(
                f"Tendon colour: the click at ({x:.0f}, {y:.0f}) on slice {k + 1} has L* {light:.0f}, not "
                f"lighter than {muscle} (L* {muscle_l:.0f} {where}) by {TENDON_CONTRAST:g}; click the light "
                f"tendon. Nothing changed."
            )
            return False
        if verdict == "darker than tendon":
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
        seed = self.live_seed(k)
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

    # -- notes and references --------------------------------------------------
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

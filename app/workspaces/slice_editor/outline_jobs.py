"""The slice editor's worker actions: the rough outline from a seed (re-run
live as the threshold changes), propagation and interpolation, each one
pipeline call in a worker with progress and Cancel.

:class:`OutlineJobs` is mixed into
:class:`~app.workspaces.slice_editor.workspace.SliceEditorWorkspace`.
"""

from __future__ import annotations

from PySide6.QtCore import Qt

from app.outline_commands import push_edits
from app.worker import run_task
from app.workspaces.slice_editor.jobs import interpolate_task, propagate_task, rough_task
from app.workspaces.slice_editor.messages import one_based_message
from pipeline.errors import MuscleBenchError
from pipeline.io.outlines import OutlineEdit, SliceOutline, list_outlined_muscles
from pipeline.outline.raster import rasterize
from pipeline.outline.rough import RoughOutlineParams
from pipeline.outline.threshold import threshold_to_dict

#: A re-run from the same seed whose outline's area changes by more than this factor is refused.
JUMP = 10.0


def rerun_refusal(before: SliceOutline, after: SliceOutline, seed, shape) -> str:
    """Why a re-run's outline ``after`` should not replace ``before`` silently, or "" when it may."""
    mask = rasterize(after, shape)
    c, r = int(round(seed[0])), int(round(seed[1]))
    if not (0 <= r < shape[0] and 0 <= c < shape[1]) or not mask[r, c]:
        return f"the outline ({after.area_px:.0f} px) no longer goes around the seed ({c}, {r})"
    ratio = after.area_px / max(before.area_px, 1e-9)
    if ratio > JUMP or ratio < 1 / JUMP:
        return f"the outline would jump from {before.area_px:.0f} px to {after.area_px:.0f} px"
    return ""


class OutlineJobs:
    """Seeds, rough outlines, propagation and interpolation of the slice editor."""

    # -- seed and rough outline ------------------------------------------
    def place_seed(self, x: float, y: float, *, rerun: bool = False) -> None:
        """Outline the current muscle around seed ``(x, y)`` (outline coordinates) on this slice.

        The work runs off the GUI thread; the outline is pushed when it is
        done. Re-running from the same seed (``rerun``: a retuned
        threshold) merges into the same undo step, and keeps the outline
        there when the new one would not go around the seed or would jump
        to another size (:data:`JUMP`): the threshold then lets the muscle
        run into its surroundings, or lets it shrink to a scrap.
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
        task = run_task(rough_task, study.image(k), (x, y), params, tendon, parent=self)
        task.finished.connect(lambda result: self._on_rough_finished(generation, muscle, k, (x, y), result, rerun))
        task.failed.connect(lambda exc: self._on_rough_failed(generation, muscle, k, exc))
        self._rough_task = task

    def _on_rough_finished(self, generation, muscle, k, seed, result, rerun: bool = False) -> None:
        if generation != self._rough_generation or muscle != self.muscle:
            return
        self._rough_task = None
        before = self.current_outline(k)
        if rerun and before is not None:
            refusal = rerun_refusal(before, result.outline, seed, self.document.study.shape)
            if refusal:
                self._say(
                    f"Rough outline of {muscle} on slice {k + 1}: at this threshold {refusal}; the outline "
                    "there is kept. Click the seed again to take the new one."
                )
                self._refresh_overlays()
                return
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
        seed = self.live_seed()
        if seed is not None and self.side.currentIndex() == 1:
            self.place_seed(*seed, rerun=True)

    def _on_view_pixel_clicked(self, col: float, row: float, button) -> None:
        if button != Qt.MouseButton.LeftButton or self.tool not in ("seed", "tendon_colour"):
            return
        self.threshold_panel.flush()
        if self.tool == "tendon_colour":
            self.sample_tendon(col - 0.5, row - 0.5)
        else:
            self.place_seed(col - 0.5, row - 0.5)

    # -- propagation and interpolation -----------------------------------------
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
            propagate_task,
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
        self._start_long_task("interpolate", interpolate_task, outlines, study.shape, study.pixel_mm)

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
        self.show_reports(f"{label} {muscle}: {len(reports)} slice(s)", reports, muscle)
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

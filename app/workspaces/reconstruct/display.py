"""The surface workspace's 3D view: a muscle's saved or new meshes, its
outline rings at their slice heights and, for a phantom, its true surface.

:class:`ReconstructDisplay` is mixed into
:class:`~app.workspaces.reconstruct.workspace.ReconstructWorkspace`.
"""

from __future__ import annotations

from app.errors import error_dialog
from app.workspaces.reconstruct.sources import SOURCE_OUTLINES, meshes_out_of_date, outline_rings_world
from pipeline.errors import MuscleBenchError
from pipeline.surface.reconstruct import MESH_NAMES, mesh_paths

LAYER_STYLE = {
    "raw": dict(color=(0.90, 0.38, 0.28)),
    "smoothed": dict(color=(0.80, 0.22, 0.18)),
    "high": dict(color=(0.80, 0.22, 0.18), show_edges=True),
    "low": dict(color=(0.80, 0.22, 0.18), show_edges=True),
}
RING_RGB = (0.2, 0.9, 1.0)
TRUTH_RGB = (0.9, 0.9, 0.95)


class ReconstructDisplay:
    """The meshes and rings shown in the surface workspace."""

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
        meshes, stages = {}, {}
        for name in MESH_NAMES:
            if paths[name].is_file():
                meshes[name], meta = read_vtp(paths[name])
                # each file carries the stages that made it (low's skip high): together, the whole chain
                stages.update({s["name"]: s for s in meta.get("stages", [])})
        self.stage_table.clear_reports()
        if stages:
            from pipeline.surface.reconstruct import Stage

            self.stage_table.fill(
                [
                    Stage(**{k: s[k] for k in ("name", "seconds", "vertices", "triangles", "volume_mm3")})
                    for s in stages.values()
                ]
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
            self._mesh_text = f"<b>{muscle}</b> — {text}; {len(rings)} outline rings"
        else:
            self._mesh_text = f"<b>{muscle}</b>: not reconstructed yet ({len(rings)} outline rings)"
        self.show_staleness()

    def show_staleness(self) -> None:
        """Say in the mesh line whether the current muscle's stored meshes are older than its outlines."""
        muscle = self.current_muscle()
        stale = (
            bool(muscle)
            and self.source_combo.currentText() == SOURCE_OUTLINES
            and meshes_out_of_date(self.document.study, muscle)
        )
        self.out_of_date = stale
        warning = (
            "<br><span style='color:#e0a030'>⚠ out of date: the outlines changed after these meshes were "
            "built; reconstruct to bring them up to date</span>"
            if stale
            else ""
        )
        self.mesh_info.setText(getattr(self, "_mesh_text", "") + warning)

    def _on_document_outlines_changed(self, muscle: str) -> None:
        self.refresh_muscles()
        if muscle == self.current_muscle():
            self.show_staleness()

    def _on_layer_toggled(self, name: str, on: bool) -> None:
        if name in self.view.layers():
            self.view.set_layer_visible(name, on)

    def _on_document_muscle_changed(self, muscle: str) -> None:
        if self.muscle_combo.findText(muscle) >= 0 and muscle != self.current_muscle():
            self.set_muscle(muscle)

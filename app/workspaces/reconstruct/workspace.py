"""The surface workspace: reconstruct a muscle's
raw, smoothed, high- and low-resolution meshes from its outlines (or, in a
phantom study, from the phantom's true labels) in a worker thread, and show
them in 3D with the outlines as rings at their slice heights.

Every computation is :func:`pipeline.surface.reconstruct.reconstruct` and
:func:`pipeline.surface.reconstruct.write_reconstruction`; this module binds their
parameters to a form, runs them with progress and Cancel, and draws the result.
"""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import QWidget

from app.document import StudyDocument
from app.workspaces.reconstruct.batch import BatchController
from app.workspaces.reconstruct.controller import ReconstructController
from app.workspaces.reconstruct.display import ReconstructDisplay
from app.workspaces.reconstruct.layout import build_layout


class ReconstructWorkspace(BatchController, ReconstructController, ReconstructDisplay, QWidget):
    """Reconstruct muscles and look at their surfaces.

    The widgets come from :func:`~app.workspaces.reconstruct.layout.build_layout`;
    the actions from the controller, batch and display mixins.
    """

    title = "Surface"
    statusText = Signal(str)

    def __init__(self, document: StudyDocument, parent: QWidget | None = None):
        super().__init__(parent)
        self.document = document
        self.task = None
        self.last_result: list = []
        self._truth = None
        self._truth_loaded = False
        self.out_of_date = False

        build_layout(self)

        self.reconstruct_button.clicked.connect(lambda: self.start_reconstruction([self.current_muscle()]))
        self.reconstruct_all_button.clicked.connect(self.reconstruct_all)
        self.cancel_button.clicked.connect(self.cancel)
        self.muscle_combo.activated.connect(lambda _i: self._on_muscle_chosen())
        self.source_combo.activated.connect(lambda _i: self._on_muscle_chosen())
        for name, box in self.layer_boxes.items():
            box.toggled.connect(lambda on, n=name: self._on_layer_toggled(n, on))
        document.outlinesChanged.connect(self._on_document_outlines_changed)
        document.muscleChanged.connect(self._on_document_muscle_changed)

        self.refresh_muscles()
        self._on_muscle_chosen()

    def close_workspace(self) -> None:
        """Cancel a running reconstruction and close the 3D view."""
        if self.task is not None:
            self.task.cancel()
            self.task.done.wait(30)
        self.view.close()

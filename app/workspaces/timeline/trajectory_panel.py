"""The timeline's trajectory panel: a form of any registered trajectory type
(:class:`widgets.keyframe_editor.TrajectoryForm`) and whom it is for."""

from __future__ import annotations

from PySide6.QtWidgets import QComboBox, QFormLayout, QGroupBox, QHBoxLayout, QLabel, QPushButton

from pipeline.model.trajectory import TrajectoryChoice
from widgets.keyframe_editor import TrajectoryForm

ALL_MUSCLES = "All muscles"
#: Where a trajectory spec may wrap: after each separator (a spec has no spaces).
_BREAK_AFTER = str.maketrans({sep: sep + "\u200b" for sep in ":,;"})


class TrajectoryPanel(QGroupBox):
    """A trajectory of a registered type, for all muscles or one."""

    def __init__(self, parent=None):
        super().__init__("Trajectory", parent)
        self.target_box = QComboBox(self)
        self.trajectory_form = TrajectoryForm(self)
        self.apply_button = QPushButton("Apply trajectory", self)
        self.edit_keys_button = QPushButton("Edit keyframes", self)
        self.trajectory_label = QLabel(self)
        self.trajectory_label.setWordWrap(True)
        tf = QFormLayout(self)
        tf.addRow("For", self.target_box)
        tf.addRow(self.trajectory_form)
        row = QHBoxLayout()
        row.addWidget(self.apply_button)
        row.addWidget(self.edit_keys_button)
        tf.addRow(row)
        tf.addRow(self.trajectory_label)

    def set_targets(self, names) -> None:
        """Offer "all muscles" and each of ``names`` as the trajectory's target."""
        self.target_box.blockSignals(True)
        self.target_box.clear()
        self.target_box.addItem(ALL_MUSCLES)
        self.target_box.addItems(list(names))
        self.target_box.blockSignals(False)

    def show_trajectory(self, target: str | None, spec: str) -> None:
        """Say which trajectory plays for ``target`` (None: all muscles); a
        long spec wraps at its separators instead of running out of the panel."""
        text = f"{target or 'all'}: {spec}"
        self.trajectory_label.setText(text.translate(_BREAK_AFTER))
        self.trajectory_label.setToolTip(text)

    def target(self) -> str | None:
        """The muscle the trajectory is for, None for all."""
        target = self.target_box.currentText()
        return None if target == ALL_MUSCLES else target

    def choice(self) -> TrajectoryChoice:
        """The trajectory the form describes, to be built per muscle about its own rest ends."""
        return self.trajectory_form.choice()

"""The rough outline's colour threshold as a form: kind, sliders, pre-filter.

Three kinds, as :mod:`pipeline.outline.threshold` defines them: the CIE Lab distance
from the seed's colour (the default), a box fitted to the seed's
neighbourhood, and the thesis' fixed RGB box (0 to 50 on each channel).
Moving a slider emits ``thresholdChanged(threshold)`` after a short pause
(debounced), so a live preview recomputes once the hand rests rather than
on every pixel of slider travel. The panel builds the threshold dataclass;
its validation and every default (a kind's sliders start at its dataclass'
defaults) are the pipeline's.

Below the sliders, the muscle's tendon colour sample (a
:class:`~pipeline.outline.threshold.TendonColour` the user clicked on the light
tendon) is shown as a swatch with its CIE Lab values and a Clear button;
the panel only shows it and emits ``tendonClearRequested`` (the workspace
owns the sample and its file).
"""

from __future__ import annotations

import cv2
import numpy as np
from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtWidgets import (
    QComboBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSlider,
    QStackedWidget,
    QVBoxLayout,
    QWidget,
)

from pipeline.errors import MuscleBenchError
from pipeline.outline.threshold import (
    DEFAULT_THRESHOLD,
    PREFILTERS,
    LabThreshold,
    NeighbourhoodBoxThreshold,
    RGBBoxThreshold,
    TendonColour,
    Threshold,
)

#: Combo-box entries: (label, kind).
KINDS = [
    ("Lab colour distance", LabThreshold.kind),
    ("Neighbourhood box", NeighbourhoodBoxThreshold.kind),
    ("Thesis RGB box", RGBBoxThreshold.kind),
]

DEBOUNCE_MS = 180


def lab_to_rgb8(lab) -> tuple[int, int, int]:
    """The sRGB colour (0..255 per channel) of one CIE Lab triple, for a swatch."""
    rgb = cv2.cvtColor(np.asarray(lab, np.float32).reshape(1, 1, 3), cv2.COLOR_Lab2RGB).reshape(3)
    return tuple(int(v) for v in np.clip(np.round(rgb * 255.0), 0, 255))


class _LabelledSlider(QWidget):
    """A slider with its value shown; ``scale`` turns slider steps into values."""

    def __init__(
        self,
        lo: float,
        hi: float,
        value: float,
        *,
        scale: float = 1.0,
        fmt: str = "{:g}",
        parent: QWidget | None = None,
    ):
        super().__init__(parent)
        self.scale, self.fmt = scale, fmt
        self.slider = QSlider(Qt.Orientation.Horizontal, self)
        self.slider.setRange(round(lo / scale), round(hi / scale))
        self.label = QLabel(self)
        self.label.setMinimumWidth(40)
        self.label.setAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
        layout = QHBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.slider, 1)
        layout.addWidget(self.label)
        self.slider.valueChanged.connect(self._show)
        self.set_value(value)

    def value(self) -> float:
        return self.slider.value() * self.scale

    def set_value(self, value: float) -> None:
        self.slider.setValue(round(value / self.scale))
        self._show()

    def _show(self) -> None:
        self.label.setText(self.fmt.format(self.value()))


class ThresholdPanel(QWidget):
    """Choose and tune the rough outline's threshold.

    Signals
    -------
    thresholdChanged(threshold)
        The new :data:`~pipeline.outline.threshold.Threshold`, debounced by
        :data:`DEBOUNCE_MS`.
    tendonClearRequested()
        The user pressed the tendon colour's Clear button.
    """

    thresholdChanged = Signal(object)
    tendonClearRequested = Signal()

    def __init__(self, threshold: Threshold = DEFAULT_THRESHOLD, parent: QWidget | None = None):
        super().__init__(parent)
        self.kind_box = QComboBox(self)
        for label, kind in KINDS:
            self.kind_box.addItem(label, kind)
        self.prefilter_box = QComboBox(self)
        for name in PREFILTERS:
            self.prefilter_box.addItem(name, name)
        self.pages = QStackedWidget(self)

        lab = QWidget(self)
        form = QFormLayout(lab)
        lab_default, box_default, rgb_default = LabThreshold(), NeighbourhoodBoxThreshold(), RGBBoxThreshold()
        self.lab_distance = _LabelledSlider(1, 80, lab_default.distance, scale=0.5, fmt="{:.1f} ΔE", parent=lab)
        self.lab_radius = _LabelledSlider(1, 25, lab_default.radius, fmt="{:.0f} px", parent=lab)
        form.addRow("Distance", self.lab_distance)
        form.addRow("Seed patch", self.lab_radius)
        self.pages.addWidget(lab)

        box = QWidget(self)
        form = QFormLayout(box)
        self.box_k = _LabelledSlider(0.5, 10, box_default.k, scale=0.1, fmt="{:.1f} σ", parent=box)
        self.box_radius = _LabelledSlider(1, 25, box_default.radius, fmt="{:.0f} px", parent=box)
        form.addRow("Width", self.box_k)
        form.addRow("Seed patch", self.box_radius)
        self.pages.addWidget(box)

        rgb = QWidget(self)
        form = QFormLayout(rgb)
        self.rgb_lo = [_LabelledSlider(0, 255, v, fmt="{:.0f}", parent=rgb) for v in rgb_default.lo]
        self.rgb_hi = [_LabelledSlider(0, 255, v, fmt="{:.0f}", parent=rgb) for v in rgb_default.hi]
        for name, lo, hi in zip("RGB", self.rgb_lo, self.rgb_hi):
            form.addRow(f"{name} from", lo)
            form.addRow(f"{name} to", hi)
        self.pages.addWidget(rgb)

        self.error_label = QLabel(self)
        self.error_label.setStyleSheet("color: #e05050")
        self.error_label.setWordWrap(True)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        top = QFormLayout()
        top.addRow("Threshold", self.kind_box)
        top.addRow("Pre-filter", self.prefilter_box)
        layout.addLayout(top)
        layout.addWidget(self.pages)
        layout.addWidget(self.error_label)
        layout.addWidget(self._build_tendon_box())
        layout.addStretch(1)

        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.setInterval(DEBOUNCE_MS)
        self._timer.timeout.connect(self._emit)
        self._last: Threshold | None = None
        self.set_threshold(threshold)
        self.kind_box.currentIndexChanged.connect(self._on_kind_changed)
        self.prefilter_box.currentIndexChanged.connect(self._timer.start)
        for s in (self.lab_distance, self.lab_radius, self.box_k, self.box_radius, *self.rgb_lo, *self.rgb_hi):
            s.slider.valueChanged.connect(self._timer.start)

    def _build_tendon_box(self) -> QGroupBox:
        box = QGroupBox("Tendon colour", self)
        self.tendon_swatch = QLabel(box)
        self.tendon_swatch.setFixedSize(36, 24)
        self.tendon_label = QLabel(box)
        self.tendon_label.setWordWrap(True)
        self.tendon_clear_button = QPushButton("Clear", box)
        self.tendon_clear_button.setToolTip("Forget this muscle's tendon colour: outlines take the muscle colour only")
        self.tendon_clear_button.clicked.connect(self.tendonClearRequested)
        row = QHBoxLayout(box)
        row.addWidget(self.tendon_swatch)
        row.addWidget(self.tendon_label, 1)
        row.addWidget(self.tendon_clear_button)
        self.set_tendon_colour(None)
        return box

    def set_tendon_colour(self, tendon: TendonColour | None, where: str = "") -> None:
        """Show the muscle's tendon colour sample (``None``: no sample), ``where`` it was taken."""
        self.tendon = tendon
        self.tendon_swatch.setVisible(tendon is not None)
        self.tendon_clear_button.setEnabled(tendon is not None)
        if tendon is None:
            self.tendon_swatch.setStyleSheet("")
            self.tendon_label.setText(
                "none: with the Tendon colour tool (K), click the light tendon so the outline takes it in"
            )
            return
        r, g, b = lab_to_rgb8(tendon.mean_lab)
        self.tendon_swatch.setStyleSheet(f"background-color: rgb({r}, {g}, {b}); border: 1px solid #808080")
        L, a, bb = tendon.mean_lab
        self.tendon_label.setText(
            f"L* {L:.0f}, a* {a:.0f}, b* {bb:.0f}, within {tendon.distance:g} ΔE" + (f"<br>{where}" if where else "")
        )

    # -- values -----------------------------------------------------------
    def threshold(self) -> Threshold:
        """The threshold the form describes; raises MuscleBenchError when invalid (lo above hi)."""
        kind = self.kind_box.currentData()
        prefilter = self.prefilter_box.currentData()
        if kind == LabThreshold.kind:
            return LabThreshold(
                distance=self.lab_distance.value(), radius=int(self.lab_radius.value()), prefilter=prefilter
            )
        if kind == NeighbourhoodBoxThreshold.kind:
            return NeighbourhoodBoxThreshold(
                k=round(self.box_k.value(), 3), radius=int(self.box_radius.value()), prefilter=prefilter
            )
        return RGBBoxThreshold(
            lo=tuple(int(s.value()) for s in self.rgb_lo),
            hi=tuple(int(s.value()) for s in self.rgb_hi),
            prefilter=prefilter,
        )

    def set_threshold(self, threshold: Threshold) -> None:
        """Show ``threshold`` in the form (emits nothing)."""
        widgets = [
            self.kind_box,
            self.prefilter_box,
            self.lab_distance.slider,
            self.lab_radius.slider,
            self.box_k.slider,
            self.box_radius.slider,
            *(s.slider for s in self.rgb_lo + self.rgb_hi),
        ]
        for w in widgets:
            w.blockSignals(True)
        try:
            self.kind_box.setCurrentIndex([k for _, k in KINDS].index(threshold.kind))
            self.pages.setCurrentIndex(self.kind_box.currentIndex())
            self.prefilter_box.setCurrentIndex(list(PREFILTERS).index(threshold.prefilter))
            if isinstance(threshold, LabThreshold):
                self.lab_distance.set_value(threshold.distance)
                self.lab_radius.set_value(threshold.radius)
            elif isinstance(threshold, NeighbourhoodBoxThreshold):
                self.box_k.set_value(threshold.k)
                self.box_radius.set_value(threshold.radius)
            else:
                for s, v in zip(self.rgb_lo, threshold.lo):
                    s.set_value(v)
                for s, v in zip(self.rgb_hi, threshold.hi):
                    s.set_value(v)
        finally:
            for w in widgets:
                w.blockSignals(False)
        for s in (self.lab_distance, self.lab_radius, self.box_k, self.box_radius, *self.rgb_lo, *self.rgb_hi):
            s._show()
        self._last = threshold
        self.error_label.clear()

    def flush(self) -> None:
        """Emit a pending change now (for a seed click that should not wait)."""
        if self._timer.isActive():
            self._timer.stop()
            self._emit()

    # -- slots ------------------------------------------------------------
    def _on_kind_changed(self, index: int) -> None:
        self.pages.setCurrentIndex(index)
        self._timer.start()

    def _emit(self) -> None:
        try:
            threshold = self.threshold()
        except MuscleBenchError as exc:
            self.error_label.setText(str(exc))
            return
        self.error_label.clear()
        if threshold != self._last:
            self._last = threshold
            self.thresholdChanged.emit(threshold)

"""The rough outline's colour threshold as a form: kind, sliders, pre-filter.

One page of sliders per registered threshold method
(:data:`~pipeline.outline.thresholds.THRESHOLD_METHODS`), built from the
method's parameters, so a method registered in the pipeline appears here with
no change to the panel. Moving a slider emits ``thresholdChanged(threshold)`` after a short pause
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
from pipeline.outline.colour import PREFILTERS
from pipeline.outline.threshold import DEFAULT_THRESHOLD, THRESHOLD_METHODS, TendonColour, Threshold
from pipeline.outline.thresholds import Param, ThresholdMethod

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
        self.prefilter_box = QComboBox(self)
        for name in PREFILTERS:
            self.prefilter_box.addItem(name, name)
        self.pages = QStackedWidget(self)
        #: ``sliders[kind][param]``: the sliders of each method's parameters (three for an RGB triple).
        self.sliders: dict[str, dict[str, list[_LabelledSlider]]] = {}
        self.methods: list[ThresholdMethod] = THRESHOLD_METHODS.values()
        for method in self.methods:
            self.kind_box.addItem(method.label, method.kind)
            self.pages.addWidget(self._build_page(method))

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
        for s in self._all_sliders():
            s.slider.valueChanged.connect(self._timer.start)

    def _build_page(self, method: ThresholdMethod) -> QWidget:
        page = QWidget(self)
        form = QFormLayout(page)
        default = method.cls()
        self.sliders[method.kind] = {}
        for param in method.params:
            values = getattr(default, param.name)
            values = list(values) if param.channels > 1 else [values]
            fmt = ("{:.0f}" if param.integer else "{:.1f}") + (f" {param.unit}" if param.unit else "")
            sliders = [_LabelledSlider(param.lo, param.hi, v, scale=param.step, fmt=fmt, parent=page) for v in values]
            self.sliders[method.kind][param.name] = sliders
            if param.channels > 1:
                for channel, slider in zip("RGB", sliders):
                    form.addRow(f"{channel} {param.label}", slider)
            else:
                form.addRow(param.label, sliders[0])
        return page

    def slider(self, kind: str, name: str, channel: int = 0) -> _LabelledSlider:
        """The slider of parameter ``name`` of method ``kind`` (``channel`` of a triple)."""
        return self.sliders[kind][name][channel]

    def _all_sliders(self) -> list[_LabelledSlider]:
        return [s for page in self.sliders.values() for group in page.values() for s in group]

    def _param_value(self, param: Param, sliders: list[_LabelledSlider]):
        values = [param.value(s.value()) for s in sliders]
        return tuple(values) if param.channels > 1 else values[0]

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
        method = THRESHOLD_METHODS[self.kind_box.currentData()]
        sliders = self.sliders[method.kind]
        values = {p.name: self._param_value(p, sliders[p.name]) for p in method.params}
        return method.cls(**values, prefilter=self.prefilter_box.currentData())

    def set_threshold(self, threshold: Threshold) -> None:
        """Show ``threshold`` in the form (emits nothing)."""
        widgets = [self.kind_box, self.prefilter_box, *(s.slider for s in self._all_sliders())]
        for w in widgets:
            w.blockSignals(True)
        try:
            method = THRESHOLD_METHODS[threshold.kind]
            self.kind_box.setCurrentIndex(self.kind_box.findData(method.kind))
            self.pages.setCurrentIndex(self.kind_box.currentIndex())
            self.prefilter_box.setCurrentIndex(list(PREFILTERS).index(threshold.prefilter))
            for param in method.params:
                value = getattr(threshold, param.name)
                for slider, v in zip(self.sliders[method.kind][param.name], value if param.channels > 1 else [value]):
                    slider.set_value(v)
        finally:
            for w in widgets:
                w.blockSignals(False)
        for s in self._all_sliders():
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

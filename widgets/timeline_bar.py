"""A timeline bar: the clock of a playback, with its controls.

The bar owns the playback clock. While playing, a precise timer advances the
playhead by the wall-clock time elapsed times the speed, at the timeline's
nominal frame rate, and emits :attr:`TimelineBar.frameChanged` when the
frame index changes (frames are dropped, never slowed, when drawing takes
longer than a frame). The slot connected to it draws the frame
synchronously, so the rate of ``frameChanged`` during playback is the rate of
drawn frames: the bar measures it and shows it as frames per second.

The timer is single-shot and restarted after each tick for the moment the
clock reaches the next frame (at once, with a zero timeout, when drawing is
behind), not on a fixed beat: there is no idle tick and no wait between a
frame that is due and its drawing, and since a zero-timeout timer still comes
after the events already queued, every other timer of the program (other
views, probes, the plots' redraw) gets its turn between two frames.

The bar shows state and reports intent; it never draws or computes a frame
itself.
"""

from __future__ import annotations

import math
import time
from collections import deque

from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QHBoxLayout,
    QLabel,
    QSlider,
    QStyle,
    QToolButton,
    QWidget,
)

#: Speeds offered, as multiples of the nominal frame rate.
SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)
#: Longest wait between two ticks while playing, ms (a tick is scheduled for
#: when the next frame is due; this bounds it at slow speeds).
MAX_TICK_MS = 50
#: Window over which the drawn frame rate is measured, s.
FPS_WINDOW_S = 1.0


class TimelineBar(QWidget):
    """Play/pause, step, scrub, loop and speed for ``n_frames`` frames.

    Signals
    -------
    frameChanged(int)
        The playhead moved to this frame (playing, stepping or scrubbing).
    playingChanged(bool)
        Playback started or stopped.
    """

    frameChanged = Signal(int)
    playingChanged = Signal(bool)

    def __init__(self, parent: QWidget | None = None, *, n_frames: int = 2, nominal_fps: float = 30.0):
        super().__init__(parent)
        self._n_frames = 2
        self._nominal_fps = 30.0
        self._frame = 0
        self._position = 0.0
        self._last_tick = 0.0
        self._drawn: deque[float] = deque()
        self._playing = False
        self._measured_fps = 0.0

        style = self.style()
        self.play_button = self._tool_button(
            style.standardIcon(QStyle.StandardPixmap.SP_MediaPlay), "Play / pause (Space)"
        )
        self.play_button.setCheckable(True)
        self.back_button = self._tool_button(
            style.standardIcon(QStyle.StandardPixmap.SP_MediaSeekBackward), "Step back one frame"
        )
        self.forward_button = self._tool_button(
            style.standardIcon(QStyle.StandardPixmap.SP_MediaSeekForward), "Step forward one frame"
        )
        self.slider = QSlider(Qt.Orientation.Horizontal, self)
        self.slider.setToolTip("Scrub")
        self.loop_box = QCheckBox("Loop", self)
        self.loop_box.setChecked(True)
        self.speed_box = QComboBox(self)
        self.speed_box.setToolTip("Playback speed")
        for speed in SPEEDS:
            self.speed_box.addItem(f"{speed:g}x", speed)
        self.speed_box.setCurrentIndex(SPEEDS.index(1.0))
        self.time_label = QLabel(self)
        self.time_label.setMinimumWidth(190)
        self.fps_label = QLabel("- fps", self)
        self.fps_label.setMinimumWidth(70)
        self.fps_label.setToolTip("Frames drawn per second, measured over the last second of playback")
        self.warning_label = QLabel(self)
        self.warning_label.setStyleSheet("color: #d08000;")

        layout = QHBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        for w in (self.back_button, self.play_button, self.forward_button):
            layout.addWidget(w)
        layout.addWidget(self.slider, 1)
        layout.addWidget(self.time_label)
        layout.addWidget(self.fps_label)
        layout.addWidget(self.loop_box)
        layout.addWidget(self.speed_box)
        layout.addWidget(self.warning_label)

        self._timer = QTimer(self)
        self._timer.setTimerType(Qt.TimerType.PreciseTimer)
        self._timer.setSingleShot(True)
        self._timer.setInterval(0)
        self._timer.timeout.connect(self._on_timer_timeout)
        self.play_button.toggled.connect(self._on_play_toggled)
        self.back_button.clicked.connect(lambda: self.step(-1))
        self.forward_button.clicked.connect(lambda: self.step(1))
        self.slider.valueChanged.connect(self._on_slider_value_changed)
        self.set_timeline(n_frames, nominal_fps)

    def _tool_button(self, icon, tip: str) -> QToolButton:
        button = QToolButton(self)
        button.setIcon(icon)
        button.setToolTip(tip)
        button.setAutoRaise(True)
        return button

    # -- state --------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return self._n_frames

    @property
    def nominal_fps(self) -> float:
        """Frames per second of the timeline at speed 1."""
        return self._nominal_fps

    @property
    def frame(self) -> int:
        """The frame under the playhead."""
        return self._frame

    @property
    def time_s(self) -> float:
        """The playhead's time, s (frame / nominal rate)."""
        return self._frame / self._nominal_fps

    @property
    def duration_s(self) -> float:
        """Time of the last frame, s."""
        return (self._n_frames - 1) / self._nominal_fps

    @property
    def playing(self) -> bool:
        return self._playing

    @property
    def speed(self) -> float:
        return float(self.speed_box.currentData())

    @property
    def loop(self) -> bool:
        return self.loop_box.isChecked()

    @property
    def measured_fps(self) -> float:
        """Frames drawn per second over the last second of playback (0 before)."""
        return self._measured_fps

    def frame_after(self, seconds: float) -> int | None:
        """The frame the playing clock will have reached ``seconds`` from now
        (wrapped when looping; None past the end, or when paused): what a
        player can prepare while it draws the current frame."""
        if not self._playing:
            return None
        position = self._position + (time.perf_counter() - self._last_tick + seconds) * self.speed * self._nominal_fps
        frame = int(position)
        if frame >= self._n_frames:
            return frame % self._n_frames if self.loop else None
        return frame

    def set_timeline(self, n_frames: int, nominal_fps: float | None = None) -> None:
        """Set the number of frames (>= 2) and the nominal rate (> 0); keeps the
        playhead when it still fits."""
        if int(n_frames) < 2:
            raise ValueError(f"timeline: expected at least 2 frames, got {n_frames!r}")
        if nominal_fps is not None:
            if not nominal_fps > 0:
                raise ValueError(f"timeline: expected a positive frame rate, got {nominal_fps!r}")
            self._nominal_fps = float(nominal_fps)
        self._n_frames = int(n_frames)
        self.slider.blockSignals(True)
        self.slider.setRange(0, self._n_frames - 1)
        self.slider.setPageStep(max(1, self._n_frames // 10))
        self.slider.blockSignals(False)
        self._frame = min(self._frame, self._n_frames - 1)
        self._position = float(self._frame)
        self._show_frame()

    def set_speed(self, speed: float) -> None:
        """Choose one of :data:`SPEEDS`."""
        if speed not in SPEEDS:
            raise ValueError(f"timeline: expected a speed in {SPEEDS}, got {speed!r}")
        self.speed_box.setCurrentIndex(SPEEDS.index(speed))

    def set_warning(self, text: str) -> None:
        """Show (or clear, with "") a warning about the current frame."""
        if text != self.warning_label.text():
            self.warning_label.setText(text)
            self.warning_label.setToolTip(text)

    # -- actions ------------------------------------------------------------
    def play(self) -> None:
        self.play_button.setChecked(True)

    def pause(self) -> None:
        self.play_button.setChecked(False)

    def toggle(self) -> None:
        self.play_button.toggle()

    def step(self, frames: int) -> None:
        """Move the playhead by ``frames`` (pauses playback; wraps when looping)."""
        self.pause()
        target = self._frame + int(frames)
        target = target % self._n_frames if self.loop else max(0, min(target, self._n_frames - 1))
        self.seek(target)

    def seek(self, frame: int) -> None:
        """Put the playhead on ``frame`` (clamped) and emit ``frameChanged``."""
        frame = max(0, min(int(frame), self._n_frames - 1))
        self._position = float(frame)
        self._set_frame(frame)

    # -- internals ----------------------------------------------------------
    def _set_frame(self, frame: int) -> None:
        changed = frame != self._frame
        self._frame = frame
        self._show_frame()
        if changed or not self.playing:
            self.frameChanged.emit(frame)

    def _show_frame(self) -> None:
        self.slider.blockSignals(True)
        self.slider.setValue(self._frame)
        self.slider.blockSignals(False)
        self.time_label.setText(
            f"t {self.time_s:6.2f} / {self.duration_s:.2f} s   frame {self._frame + 1} / {self._n_frames}"
        )

    def _on_play_toggled(self, playing: bool) -> None:
        style = self.style()
        icon = QStyle.StandardPixmap.SP_MediaPause if playing else QStyle.StandardPixmap.SP_MediaPlay
        self.play_button.setIcon(style.standardIcon(icon))
        if playing == self._playing:
            return
        self._playing = playing
        if playing:
            if self._frame >= self._n_frames - 1 and not self.loop:
                self._position = 0.0
                self._set_frame(0)
            self._drawn.clear()
            self._last_tick = time.perf_counter()
            self._timer.start(0)
        else:
            self._timer.stop()
        self.playingChanged.emit(playing)

    def _on_timer_timeout(self) -> None:
        now = time.perf_counter()
        self._position += (now - self._last_tick) * self.speed * self._nominal_fps
        self._last_tick = now
        frame = int(self._position)
        if frame >= self._n_frames:
            if self.loop:
                self._position %= self._n_frames
                frame = int(self._position)
            else:
                self._position = float(self._n_frames - 1)
                self._set_frame(self._n_frames - 1)
                self.pause()
                return
        if frame != self._frame:
            self._set_frame(frame)
            self._count_drawn(time.perf_counter())
        if self._playing:
            self._timer.start(self._ms_to_next_frame())

    def _ms_to_next_frame(self) -> int:
        """Milliseconds until the clock reaches the next frame (0 when it is
        already due), at most :data:`MAX_TICK_MS`."""
        rate = self.speed * self._nominal_fps
        due = (math.floor(self._position) + 1.0 - self._position) / rate - (time.perf_counter() - self._last_tick)
        return int(math.ceil(min(max(due, 0.0) * 1000.0, MAX_TICK_MS)))

    def _count_drawn(self, now: float) -> None:
        self._drawn.append(now)
        while self._drawn and now - self._drawn[0] > FPS_WINDOW_S:
            self._drawn.popleft()
        if len(self._drawn) >= 2:
            span = self._drawn[-1] - self._drawn[0]
            self._measured_fps = (len(self._drawn) - 1) / span if span > 0 else 0.0
            self.fps_label.setText(f"{self._measured_fps:5.1f} fps")

    def _on_slider_value_changed(self, value: int) -> None:
        self.seek(value)

    def keyPressEvent(self, event) -> None:
        if event.key() == Qt.Key.Key_Space:
            self.toggle()
            event.accept()
            return
        super().keyPressEvent(event)

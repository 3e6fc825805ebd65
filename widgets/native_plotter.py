"""A pyvista plotter drawn by VTK straight into its own native window.

:class:`pyvistaqt.QtInteractor` is a ``QOpenGLWidget``: VTK renders into a
framebuffer object, the frame is blitted into the widget's framebuffer, and Qt
then composes the whole top-level window through OpenGL on every repaint.
Under software OpenGL (Mesa llvmpipe, as on Xvfb) that composition costs
about as much as drawing a simple scene: in an 800x600 view of a bare
1500x760 window the 31-muscle library played at 20 frames per second through
it and at 33 through this widget at 40x40, at 43 against 73 at 15x15; in the
timeline workspace, where the frame itself costs more, at 24 against 26 and
42 against 51 (one-off scripts, same machine, one after the other). And one
such widget anywhere in a window, even in a hidden tab, makes every repaint
of that window cost about 11 ms of CPU instead of 1.

:class:`NativePlotter` is VTK's own ``QVTKRenderWindowInteractor`` in its
``QWidget`` form (a native child window handed to VTK's X11 OpenGL render
window, which swaps its buffers to the screen itself) with pyvista's
:class:`~pyvista.plotting.BasePlotter` mixed in, as ``QtInteractor`` mixes it
into its own widget, so the pyvista API (``add_mesh``, ``add_actor``,
``screenshot``, cameras, lights) is the same. It has no drag-and-drop and
no ``render_signal``: call :meth:`render` from the GUI thread. It needs a
platform whose windows VTK can draw into (X11, Windows, macOS; not Wayland).
"""

from __future__ import annotations

import contextlib

import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (registers the OpenGL render window the factory makes)
from PySide6.QtWidgets import QWidget
from pyvista import global_theme
from pyvista.plotting import BasePlotter
from pyvista.plotting.render_window_interactor import RenderWindowInteractor
from vtkmodules.qt.QVTKRenderWindowInteractor import QVTKRenderWindowInteractor

#: pyvista 0.50 made ``render_window`` settable (``ren_win`` before).
_RENDER_WINDOW_SETTABLE = BasePlotter.render_window.fset is not None


@contextlib.contextmanager
def _no_base_plotter_init():
    """Make ``BasePlotter.__init__`` a no-op while the Qt base initialises:
    PySide continues the cooperative ``super()`` chain past the Qt classes
    and would call it with no arguments; it is then called once, explicitly."""
    init = BasePlotter.__init__
    BasePlotter.__init__ = lambda *args, **kwargs: None
    try:
        yield
    finally:
        BasePlotter.__init__ = init


class NativePlotter(QVTKRenderWindowInteractor, BasePlotter):
    """pyvista's plotting API on a native-window VTK widget.

    Parameters
    ----------
    parent : QWidget, optional
    multi_samples : int, optional, keyword-only
        Multisample anti-aliasing samples (None: pyvista's theme); 0 for
        views that redraw every frame, as each sample costs about a frame
        under software OpenGL.
    """

    def __init__(self, parent: QWidget | None = None, *, multi_samples: int | None = None):
        with _no_base_plotter_init():
            QVTKRenderWindowInteractor.__init__(self, parent)
        BasePlotter.__init__(self)
        self.interactor = self
        window = self.GetRenderWindow()
        if _RENDER_WINDOW_SETTABLE:
            self.render_window = window
        else:
            self.ren_win = window
        window.SetMultiSamples(int(global_theme.multi_samples if multi_samples is None else multi_samples))
        for renderer in self.renderers:
            renderer.view_isometric()
            window.AddRenderer(renderer)
        self.iren = RenderWindowInteractor(self, interactor=window.GetInteractor())
        self.iren.interactor.RemoveObservers("MouseMoveEvent")
        self.iren.initialize()
        self.enable_trackball_style()
        self._first_time = False

    def render(self) -> None:
        """Draw the scene now (once the widget has a window to draw in)."""
        if not self._closed and self.isVisible():
            BasePlotter.render(self)

    def close(self) -> None:
        """Release the render window and the interactor; the widget stays a
        plain QWidget (Qt still owns it)."""
        if getattr(self, "_closed", True):
            return
        BasePlotter.close(self)
        with contextlib.suppress(AttributeError, RuntimeError):
            self.Finalize()

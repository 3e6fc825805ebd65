"""The slicing plane the user drags and turns over a :class:`MeshView`.

Wraps VTK's implicit plane widget (``plotter.add_plane_widget``): drag its
centre to move the plane, drag the normal arrow to turn it, drag the plane
itself to push it along its normal. Every change, by hand or by
:meth:`PlaneWidget.set_plane` (snapping, stepping, tests), is reported as
``planeMoved(origin, normal)`` with ``origin`` and unit ``normal`` as
``(3,)`` arrays in mm.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject, Signal

from pipeline.errors import MuscleBenchError

PLANE_RGB = (0.25, 0.55, 1.0)


def _vector(values, what: str) -> np.ndarray:
    v = np.asarray(values, float).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise MuscleBenchError(
            f"plane widget: expected a finite 3-vector for the {what}, got {np.asarray(values).tolist()}"
        )
    return v


class PlaneWidget(QObject):
    """An interactive plane on a :class:`widgets.mesh_view.MeshView`.

    Parameters
    ----------
    view : MeshView
        The view to draw on.
    bounds : (6,) sequence of float
        Box the widget is placed in (xmin, xmax, ymin, ymax, zmin, zmax), mm:
        usually the mesh's bounds.
    origin, normal : (3,) array_like, keyword-only
        Initial plane; default the box's centre and +z.
    factor : float, keyword-only
        How much larger than ``bounds`` the widget's box is.
    """

    planeMoved = Signal(object, object)

    def __init__(
        self, view, bounds, *, origin=None, normal=(0.0, 0.0, 1.0), factor: float = 1.15, parent: QObject | None = None
    ):
        super().__init__(parent)
        self.view = view
        b = np.asarray(bounds, float).reshape(-1)
        if b.shape != (6,) or not np.all(np.isfinite(b)) or np.any(b[1::2] < b[0::2]):
            raise MuscleBenchError(
                f"plane widget: expected bounds (xmin, xmax, ymin, ymax, zmin, zmax), got {b.tolist()}"
            )
        self.bounds = tuple(float(v) for v in b)
        centre = 0.5 * (b[0::2] + b[1::2])
        self._origin = centre if origin is None else _vector(origin, "origin")
        self._normal = self._unit(normal)
        self._widget = view.plotter.add_plane_widget(
            self._on_vtk_moved,
            normal=tuple(self._normal),
            origin=tuple(self._origin),
            bounds=self.bounds,
            factor=factor,
            color=PLANE_RGB,
            implicit=True,
            outline_translation=False,
            test_callback=False,
            interaction_event="always",
            outline_opacity=0.15,
        )
        self._widget.GetPlaneProperty().SetOpacity(0.35)
        self._widget.GetPlaneProperty().SetColor(*PLANE_RGB)
        self._widget.SetDrawPlane(True)

    @staticmethod
    def _unit(normal) -> np.ndarray:
        n = _vector(normal, "normal")
        length = np.linalg.norm(n)
        if length == 0.0:
            raise MuscleBenchError("plane widget: expected a non-zero normal, got (0, 0, 0)")
        return n / length

    @property
    def origin(self) -> np.ndarray:
        """(3,) a point of the plane, mm."""
        return self._origin.copy()

    @property
    def normal(self) -> np.ndarray:
        """(3,) the plane's unit normal."""
        return self._normal.copy()

    def set_plane(self, origin, normal, *, emit: bool = True) -> None:
        """Move the plane to ``origin`` with ``normal`` (as if the user dragged it).

        The origin is kept inside the widget's box (VTK keeps it there too).
        """
        o = _vector(origin, "origin")
        n = self._unit(normal)
        self._origin, self._normal = o, n
        self._widget.SetNormal(*n)
        self._widget.SetOrigin(*o)
        self._origin = np.asarray(self._widget.GetOrigin(), float)
        self.view.schedule_render()
        if emit:
            self.planeMoved.emit(self.origin, self.normal)

    def set_visible(self, visible: bool) -> None:
        """Show or hide the widget (a hidden widget ignores the mouse)."""
        if visible:
            self._widget.On()
        else:
            self._widget.Off()
        self.view.render()

    def is_visible(self) -> bool:
        return bool(self._widget.GetEnabled())

    def _on_vtk_moved(self, normal, origin) -> None:
        self._normal = self._unit(normal)
        self._origin = _vector(origin, "origin")
        self.planeMoved.emit(self.origin, self.normal)

    def remove(self) -> None:
        """Take the widget off the view."""
        self._widget.Off()
        self.view.plotter.clear_plane_widgets()

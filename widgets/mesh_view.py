"""A 3D view of muscle meshes, rings and lines, embedded in a Qt layout.

:class:`MeshView` wraps a :class:`widgets.native_plotter.NativePlotter` (or
a :class:`pyvistaqt.QtInteractor` where VTK cannot draw into a native
window) and shows named *layers*: a surface (``set_mesh``), a set of closed
loops or open polylines (``set_loops``, ``set_polyline``). A layer is
replaced by showing another one under the same name, hidden or shown with
:meth:`MeshView.set_layer_visible` and removed with
:meth:`MeshView.remove_layer`. The view never changes a study; workspaces
feed it what to draw.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pyvista as pv
from PySide6.QtCore import QTimer, Signal
from PySide6.QtGui import QGuiApplication
from PySide6.QtWidgets import QVBoxLayout, QWidget

from pipeline.errors import MuscleBenchError
from widgets.native_plotter import NativePlotter

#: Display colour of muscle (a lightened thesis Table 4.1 diffuse red, so the
#: shading shows on screen).
MUSCLE_RGB = (0.80, 0.22, 0.18)
#: Display colour of tendon (thesis Table 4.1 diffuse).
TENDON_RGB = (0.65, 0.65, 0.75)
BACKGROUND_TOP = (0.20, 0.21, 0.24)
BACKGROUND_BOTTOM = (0.07, 0.07, 0.09)


def loops_polydata(loops: Sequence[np.ndarray], *, closed: bool = True) -> pv.PolyData:
    """One :class:`pyvista.PolyData` of polylines, one line cell per loop.

    Parameters
    ----------
    loops : sequence of (N, 3) array_like
        Ordered points of each loop (N >= 2), mm.
    closed : bool, keyword-only
        Join each loop's last point back to its first.

    Returns
    -------
    pyvista.PolyData
        Points of all loops; cell data ``"loop"`` numbers the loops.
    """
    arrays = [np.asarray(loop, float).reshape(-1, 3) for loop in loops]
    arrays = [a for a in arrays if len(a) >= 2]
    if not arrays:
        return pv.PolyData()
    points = np.vstack(arrays)
    cells, start = [], 0
    for a in arrays:
        ids = np.arange(start, start + len(a))
        if closed:
            ids = np.r_[ids, start]
        cells.append(np.r_[len(ids), ids])
        start += len(a)
    poly = pv.PolyData(points, lines=np.concatenate(cells))
    poly.cell_data["loop"] = np.arange(len(arrays))
    return poly


#: Qt platforms whose windows VTK can draw into itself (see ``MeshView``).
NATIVE_PLATFORMS = ("xcb", "windows", "cocoa")

#: Lightings a view offers: VTK's five-light kit, or one headlight.
LIGHTINGS = ("light kit", "headlight")


class MeshView(QWidget):
    """A pyvistaqt 3D view with named layers.

    Parameters
    ----------
    parent : QWidget, optional
    lighting : {"light kit", "headlight"}, keyword-only
        Five lights, or one at the camera: every light is a loop over each
        drawn pixel in VTK's shader, which under software OpenGL is a
        measurable share of a frame of a large scene.
    native_window : bool, optional, keyword-only
        Draw with :class:`widgets.native_plotter.NativePlotter`: VTK renders
        into its own native window and swaps it to the screen. pyvistaqt's
        widget (``False``) renders into a framebuffer that Qt then composes
        with the whole top-level window through OpenGL on every repaint of
        anything in that window, even while the view sits in a hidden tab:
        under software OpenGL a label's repaint costs 11 ms of CPU instead of
        1, and a frame of the 31-muscle library about as much again as
        drawing it. Default (None): native where Qt runs on X11 (``xcb``),
        Windows or macOS; pyvistaqt elsewhere (Wayland), where VTK cannot
        draw into a Qt window itself.
    gradient_background : bool, keyword-only
        A dark vertical gradient behind the scene, else its darker colour
        alone (the gradient is one more pass over every pixel per frame).
    multi_samples : int, optional, keyword-only
        Multisample anti-aliasing samples (None: pyvista's theme); 0 for
        views that redraw every frame, since under software OpenGL each
        sample costs about as much as a whole frame.

    Signals
    -------
    layersChanged()
        A layer was shown, hidden, added or removed (for toggles to follow).
    """

    layersChanged = Signal()

    def __init__(
        self,
        parent: QWidget | None = None,
        *,
        lighting: str = "light kit",
        native_window: bool | None = None,
        gradient_background: bool = True,
        multi_samples: int | None = None,
    ):
        super().__init__(parent)
        if lighting not in LIGHTINGS:
            raise MuscleBenchError(f"mesh view: expected lighting one of {LIGHTINGS}, got {lighting!r}")
        if native_window is None:
            native_window = QGuiApplication.platformName() in NATIVE_PLATFORMS
        if native_window:
            self.plotter = NativePlotter(self, multi_samples=multi_samples)
        else:
            from pyvistaqt import QtInteractor  # only where VTK cannot draw into a native window

            self.plotter = QtInteractor(self, auto_update=False, multi_samples=multi_samples)
        self.plotter.set_background(BACKGROUND_BOTTOM, top=BACKGROUND_TOP if gradient_background else None)
        if lighting == "light kit":
            self.plotter.enable_lightkit()
        else:
            self.plotter.remove_all_lights()
            self.plotter.add_light(pv.Light(light_type="headlight"))
        self.plotter.add_axes(interactive=False, line_width=2, color="white")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.plotter.interactor)
        self._actors: dict[str, object] = {}
        self._data: dict[str, pv.DataSet] = {}
        self._closed = False
        self._render_timer = QTimer(self)
        self._render_timer.setSingleShot(True)
        self._render_timer.setInterval(0)
        self._render_timer.timeout.connect(self.render)

    # -- layers -----------------------------------------------------------
    def set_mesh(
        self,
        name: str,
        mesh: pv.DataSet,
        *,
        color=MUSCLE_RGB,
        opacity: float = 1.0,
        rgb_array: str | None = None,
        visible: bool = True,
        show_edges: bool = False,
        pickable: bool = True,
        smooth_shading: bool = True,
    ) -> None:
        """Show ``mesh`` as the surface layer ``name`` (replacing any before).

        Parameters
        ----------
        name : str
            The layer's name.
        mesh : pyvista.DataSet
            A surface in world mm.
        color : colour, keyword-only
            Uniform colour (ignored with ``rgb_array``).
        opacity : float, keyword-only
            0 (invisible) to 1 (opaque).
        rgb_array : str, optional, keyword-only
            Name of a uint8 (N, 3) point-data array to colour the vertices by
            (``pose_mesh``'s ``"RGB"``).
        visible, show_edges, pickable, smooth_shading : bool, keyword-only
        """
        if mesh is None or mesh.n_points == 0:
            raise MuscleBenchError(f"mesh view: layer {name!r} has no points to show")
        kwargs = dict(
            name=name,
            opacity=float(opacity),
            show_edges=show_edges,
            pickable=pickable,
            smooth_shading=smooth_shading,
            specular=0.35,
            specular_power=30.0,
            reset_camera=False,
            edge_color=(0.35, 0.1, 0.1),
        )
        if rgb_array is not None:
            kwargs.update(scalars=rgb_array, rgb=True)
        else:
            kwargs.update(color=color)
        self._add(name, mesh, visible, **kwargs)

    def set_loops(
        self,
        name: str,
        loops: Sequence[np.ndarray],
        *,
        color=(0.2, 0.9, 0.3),
        width: float = 3.0,
        closed: bool = True,
        colors: Sequence | None = None,
        visible: bool = True,
    ) -> None:
        """Show ``loops`` (each an ordered (N, 3) array, mm) as the line layer ``name``.

        ``colors`` gives one colour per loop (RGB 0 to 1), else all are ``color``.
        An empty list removes the layer.
        """
        poly = loops_polydata(loops, closed=closed)
        if poly.n_points == 0:
            self.remove_layer(name)
            return
        kwargs = dict(
            name=name, line_width=width, render_lines_as_tubes=True, pickable=False, reset_camera=False, lighting=False
        )
        if colors is not None:
            rgb = np.asarray(colors, float).reshape(-1, 3)
            if len(rgb) != poly.n_cells:
                raise MuscleBenchError(f"mesh view: expected {poly.n_cells} loop colours, got {len(rgb)}")
            poly.cell_data["colour"] = np.round(np.clip(rgb, 0, 1) * 255).astype(np.uint8)
            kwargs.update(scalars="colour", rgb=True)
        else:
            kwargs.update(color=color)
        self._add(name, poly, visible, **kwargs)

    def set_polyline(
        self, name: str, points: np.ndarray, *, color=(1.0, 0.85, 0.1), width: float = 4.0, visible: bool = True
    ) -> None:
        """Show an open polyline through ``points`` ((N, 3), mm); fewer than 2 removes it."""
        pts = np.asarray(points, float).reshape(-1, 3)
        if len(pts) < 2:
            self.remove_layer(name)
            return
        self.set_loops(name, [pts], color=color, width=width, closed=False, visible=visible)

    def set_points(
        self, name: str, points: np.ndarray, *, color=(1.0, 1.0, 1.0), size: float = 10.0, visible: bool = True
    ) -> None:
        """Show ``points`` ((N, 3), mm) as spheres; none removes the layer."""
        pts = np.asarray(points, float).reshape(-1, 3)
        if len(pts) == 0:
            self.remove_layer(name)
            return
        self._add(
            name,
            pv.PolyData(pts),
            visible,
            name=name,
            color=color,
            point_size=size,
            render_points_as_spheres=True,
            pickable=False,
            reset_camera=False,
            lighting=False,
        )

    def _add(self, layer: str, data: pv.DataSet, visible: bool, **kwargs) -> None:
        actor = self.plotter.add_mesh(data, render=False, **kwargs)
        actor.SetVisibility(bool(visible))
        new = layer not in self._actors
        self._actors[layer] = actor
        self._data[layer] = data
        self.schedule_render()
        if new:
            self.layersChanged.emit()

    def remove_layer(self, name: str) -> None:
        """Remove layer ``name`` (nothing happens if there is none)."""
        if name in self._actors:
            self.plotter.remove_actor(self._actors.pop(name), render=False)
            self.schedule_render()
            self._data.pop(name, None)
            self.layersChanged.emit()

    def set_layer_visible(self, name: str, visible: bool) -> None:
        """Show or hide layer ``name``."""
        if name not in self._actors:
            raise MuscleBenchError(f"mesh view: no layer named {name!r} (have {', '.join(self._actors) or 'none'})")
        self._actors[name].SetVisibility(bool(visible))
        self.schedule_render()
        self.layersChanged.emit()

    def layer_visible(self, name: str) -> bool:
        """Whether layer ``name`` exists and is shown."""
        return name in self._actors and bool(self._actors[name].GetVisibility())

    def layers(self) -> list[str]:
        """Names of the layers, in the order they were first added."""
        return list(self._actors)

    def layer_data(self, name: str) -> pv.DataSet:
        """The data shown as layer ``name``."""
        return self._data[name]

    def actor(self, name: str):
        """The VTK actor of layer ``name`` (for tests and advanced styling)."""
        return self._actors[name]

    def visible_bounds(self) -> tuple[float, ...] | None:
        """(xmin, xmax, ymin, ymax, zmin, zmax) of the visible layers, mm, or None."""
        shown = [self._data[n].bounds for n in self._actors if self.layer_visible(n)]
        if not shown:
            return None
        b = np.array(shown, float)
        return tuple(float(v) for v in np.ravel(np.column_stack([b[:, 0::2].min(0), b[:, 1::2].max(0)])))

    # -- camera and output -------------------------------------------------
    def reset_camera(self, *, view: str | None = None) -> None:
        """Fit the visible layers; ``view`` ``"anterior"`` looks from the front
        (the image's top, smaller y) with superior (larger z) up."""
        bounds = self.visible_bounds()
        if view == "anterior" and bounds is not None:
            centre = np.array([(bounds[0] + bounds[1]) / 2, (bounds[2] + bounds[3]) / 2, (bounds[4] + bounds[5]) / 2])
            self.plotter.camera_position = [tuple(centre - (0, 1, 0)), tuple(centre), (0, 0, 1)]
        if bounds is not None:
            self.plotter.reset_camera(bounds=bounds)
        else:
            self.plotter.reset_camera()
        self.plotter.render()

    def render(self) -> None:
        """Draw the scene now."""
        self._render_timer.stop()
        if not self._closed:
            self.plotter.render()

    def schedule_render(self) -> None:
        """Draw the scene once control returns to the event loop (many layer
        changes in a row cost one render)."""
        if not self._closed:
            self._render_timer.start()

    def screenshot(self) -> np.ndarray:
        """The rendered view as an (H, W, 3) uint8 array."""
        self.render()
        return np.asarray(self.plotter.screenshot(return_img=True))[..., :3].copy()

    def close(self) -> bool:
        """Close the VTK interactor (stops its render timer); the widget closes too."""
        if not self._closed:
            self._closed = True
            self._render_timer.stop()
            self.plotter.close()
        return super().close()

"""The slice-plane workspace: place planes across a muscle's mesh and export its ``.points``."""

from app.workspaces.slicer.guide import LineGuide, main_axis
from app.workspaces.slicer.meshes import MESH_PREFERENCE, find_muscle_meshes
from app.workspaces.slicer.slices_panel import AUTO_SLICE_AXES
from app.workspaces.slicer.workspace import SlicerWorkspace

__all__ = ["AUTO_SLICE_AXES", "MESH_PREFERENCE", "LineGuide", "SlicerWorkspace", "find_muscle_meshes", "main_axis"]

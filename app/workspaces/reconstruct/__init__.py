"""The surface workspace: reconstruct a muscle's meshes and look at them in 3D."""

from app.workspaces.reconstruct.sources import (
    SOURCE_OUTLINES,
    SOURCE_TRUTH,
    muscle_mask_stack,
    outline_rings_world,
    reconstruct_muscles,
)
from app.workspaces.reconstruct.stages_panel import STAGES
from app.workspaces.reconstruct.workspace import ReconstructWorkspace

__all__ = [
    "SOURCE_OUTLINES",
    "SOURCE_TRUTH",
    "STAGES",
    "ReconstructWorkspace",
    "muscle_mask_stack",
    "outline_rings_world",
    "reconstruct_muscles",
]

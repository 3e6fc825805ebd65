"""A local frame of the pixel grid around an outline, where area edits run as masks.

An edit rasterises the outline into the frame (so no image size is needed),
changes the mask and traces it back, so every result is a valid set of
non-overlapping polygons with status ``"edited"`` and the current author and
time; the checks of a drawn polygon live here too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.geometry import ring_signed_area, self_intersection
from pipeline.io.outlines import Region, SliceOutline, default_author, now_stamp
from pipeline.outline.raster import rasterize_regions, rasterize_rings, regions_from_mask


@dataclass(frozen=True)
class Frame:
    """A window of the pixel grid: origin ``(x0, y0)`` and ``shape (h, w)``."""

    x0: int
    y0: int
    shape: tuple

    @classmethod
    def around(cls, *point_sets: np.ndarray, margin: int = 3) -> "Frame":
        pts = np.concatenate([np.asarray(p, float).reshape(-1, 2) for p in point_sets if len(p)])
        lo = np.floor(pts.min(axis=0)).astype(int) - margin
        hi = np.ceil(pts.max(axis=0)).astype(int) + margin
        return cls(int(lo[0]), int(lo[1]), (int(hi[1] - lo[1] + 1), int(hi[0] - lo[0] + 1)))

    @property
    def offset(self) -> np.ndarray:
        return np.array([self.x0, self.y0], float)

    def rasterize(self, regions) -> np.ndarray:
        shifted = [shift_region(r, -self.offset) for r in regions]
        return rasterize_regions(shifted, self.shape)

    def rasterize_polygon(self, polygon: np.ndarray) -> np.ndarray:
        return rasterize_rings([np.asarray(polygon, float) - self.offset], self.shape)

    def regions(self, mask: np.ndarray) -> list[Region]:
        return [shift_region(r, self.offset) for r in regions_from_mask(mask)]

    def local_rc(self, xy) -> tuple[int, int]:
        x, y = xy
        return int(round(y)) - self.y0, int(round(x)) - self.x0


def shift_region(region: Region, delta: np.ndarray) -> Region:
    """``region`` moved by ``delta`` ``(dx, dy)``."""
    return Region(region.outer + delta, [h + delta for h in region.holes])


def outline_points(outline: SliceOutline) -> np.ndarray:
    """``(N, 2)``: the outer rings' vertices of the outline and of its tendon."""
    rings = [r.outer for r in outline.regions] + [r.outer for r in outline.tendon]
    return np.concatenate(rings) if rings else np.zeros((0, 2))


def frame_for(outline: SliceOutline, *extra: np.ndarray, margin: int = 3) -> Frame:
    """The frame around the outline and any ``extra`` points (a lasso, a stroke), ``margin`` px wider."""
    sets = [outline_points(outline), *[np.asarray(e, float).reshape(-1, 2) for e in extra]]
    sets = [s for s in sets if len(s)]
    if not sets:
        raise MuscleBenchError("the outline is empty: nothing to edit")
    return Frame.around(*sets, margin=margin)


def edited_outline(
    outline: SliceOutline, regions: list[Region], tendon_mask: np.ndarray | None, frame: Frame, what: str
) -> SliceOutline:
    """The edited outline of ``regions`` with the tendon ``tendon_mask`` (in ``frame``) kept inside them.

    Raises when ``what`` (the edit, for the message) would leave nothing.
    """
    if not regions:
        raise MuscleBenchError(f"{what} would leave the outline empty; the outline is unchanged")
    tendon = []
    if tendon_mask is not None and tendon_mask.any():
        tendon = frame.regions(tendon_mask & frame.rasterize(regions))
    return SliceOutline(regions=regions, tendon=tendon, status="edited", author=default_author(), time=now_stamp())


def replace_mask(outline: SliceOutline, mask: np.ndarray, frame: Frame, what: str) -> SliceOutline:
    """The outline whose filled area is ``mask`` (in ``frame``), tendon kept inside it."""
    tendon = frame.rasterize(outline.tendon) if outline.tendon else None
    if tendon is not None:
        tendon &= mask
    return edited_outline(outline, frame.regions(mask), tendon, frame, what)


def check_polygon(polygon, what: str = "lasso") -> np.ndarray:
    """Return ``polygon`` as ``(N, 2)`` floats if it is a simple polygon, else raise."""
    p = np.asarray(polygon, float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise MuscleBenchError(f"{what}: expected (N, 2) points (x, y), got shape {p.shape}")
    if len(p) > 1 and np.array_equal(p[0], p[-1]):
        p = p[:-1]
    if len(p) < 3:
        raise MuscleBenchError(f"{what}: needs at least 3 points, got {len(p)}")
    if not np.all(np.isfinite(p)):
        raise MuscleBenchError(f"{what}: expected finite coordinates, got NaN or infinity")
    crossing = self_intersection(p)
    if crossing is not None:
        i, j = crossing
        raise MuscleBenchError(
            f"{what}: the polygon crosses itself (edge {i} crosses edge {j}); draw it without crossing"
        )
    if abs(ring_signed_area(p)) < 1e-9:
        raise MuscleBenchError(f"{what}: the polygon encloses no area")
    return p

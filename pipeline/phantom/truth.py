"""A phantom's ground truth: its muscles with their exact shapes, areas, volumes,
centrelines and surfaces, written with the study and read back from its truth files
(:mod:`pipeline.io.truth`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy import ndimage

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.study import Study
from pipeline.io.truth import TISSUES, read_truth, write_truth
from pipeline.phantom.anatomy import Anatomy
from pipeline.phantom.shapes import FAR_MM, MuscleShape

#: Horizontal planes along a muscle whose cross-section centroids give its centreline.
CENTRELINE_LEVELS = 96
#: Degree of the least-squares polynomial in z through those centroids (see ``PhantomMuscle.centreline``).
CENTRELINE_DEGREE = 1


@dataclass
class PhantomMuscle:
    """One phantom muscle with its ground truth.

    Attributes
    ----------
    name, label : str, int
        Its name and its value in the label images.
    first_slice, last_slice : int
        The first and last slices where it has pixels.
    seed : dict
        ``{"slice": k, "x": col, "y": row}``, a pixel deep inside it.
    touches : list of str
        The muscles it shares border pixels with.
    volume_mm3 : float
        Its exact volume (integral of the analytic cross-section area).
    """

    name: str
    label: int
    first_slice: int
    last_slice: int
    seed: dict
    touches: list[str]
    volume_mm3: float
    colour: tuple[int, int, int]
    tendon_ends: list[str]
    anatomy: Anatomy = field(repr=False)
    index: int = field(repr=False)

    @property
    def shape(self) -> MuscleShape:
        return self.anatomy.muscles[self.index]

    @cached_property
    def centreline(self) -> np.ndarray:
        """(64, 3) world mm points of its line of action, origin (superior) first.

        The line of action is the smoothed path of the area centroids of the
        muscle's actual cross-sections, the ones clipped by the humerus, the
        fascia, the vessels and its neighbours, not the centre of its analytic
        shape: where a neighbour takes one side of the shape the muscle's mass
        steps sideways, and planes perpendicular to the shape's centre would
        tilt against the muscle itself.

        The horizontal cross-sections are integrated exactly as
        :meth:`Anatomy.area_mm2` does (polar rays about the shape's centre) on
        ``CENTRELINE_LEVELS`` planes evenly spread along the shape; the line
        spans the planes where the muscle has a cross-section (a clipped muscle
        may end before its shape does) and is the least-squares polynomial of
        degree ``CENTRELINE_DEGREE`` in ``z`` of their centroids, weighted by
        their areas. The degree is 1, a straight line through the muscle's
        mass: the phantom's shapes bend little, while the centroids of the
        small sections near the tips swing sideways with every clip, and a
        curve through them would tilt the reference planes near the tips,
        where a section's area changes most with a tilt. It is computed once
        per muscle.
        """
        m = self.shape
        s = (np.arange(CENTRELINE_LEVELS) + 0.5) / CENTRELINE_LEVELS
        z = m.z_top - s * m.length_mm
        sections = [self._section_moments(float(level)) for level in z]
        area = np.array([a for a, _ in sections])
        centroid = np.array([c for _, c in sections])
        present = np.flatnonzero(area > 0)
        if present.size < 4:
            raise MuscleBenchError(
                f"phantom muscle {self.name!r} has a cross-section on only {present.size} "
                f"of {CENTRELINE_LEVELS} planes: too few for a centreline"
            )
        top, bottom = z[present[0]], z[present[-1]]
        keep = slice(present[0], present[-1] + 1)
        u = (2.0 * z[keep] - top - bottom) / (top - bottom)
        weight = np.sqrt(area[keep] / area.max())
        basis = np.polynomial.legendre.legvander(u, CENTRELINE_DEGREE)
        coef = np.linalg.lstsq(basis * weight[:, None], centroid[keep] * weight[:, None], rcond=None)[0]
        line_u = np.linspace(1.0, -1.0, 64)
        xy = np.polynomial.legendre.legvander(line_u, CENTRELINE_DEGREE) @ coef
        return np.column_stack([xy, 0.5 * (top + bottom) + 0.5 * (top - bottom) * line_u])

    def _section_moments(self, z: float, *, angles: int = 192, steps: int = 64) -> tuple[float, np.ndarray]:
        """Area (mm^2) and area centroid (x, y) of the cross-section on plane ``z``
        (the shape's centre when the section is empty)."""
        mi = self.shape
        s = float(mi.s_at(z))
        c = mi.shape.centre_at(s)
        theta = (np.arange(angles) + 0.5) * (2 * np.pi / angles)
        r = mi.shape.radius(theta, s)
        t = (np.arange(steps) + 0.5) / steps
        rr = np.outer(r, t)
        x = c[0] + rr * np.cos(theta)[:, None]
        y = c[1] + rr * np.sin(theta)[:, None]
        weight = (self.anatomy.muscle_function(self.index, x, y, z) < 0) * t * (r**2)[:, None]
        total = float(weight.sum())
        if total <= 0:
            return 0.0, c
        return total * (2 * np.pi / angles) / steps, np.array([(weight * x).sum(), (weight * y).sum()]) / total

    def area_mm2(self, z: float) -> float:
        """Exact area (mm^2) of its cross-section on the plane ``z``."""
        return self.anatomy.area_mm2(self.index, z)

    def tendon_area_mm2(self, z: float) -> float:
        """Exact area (mm^2) of the tendon part of its cross-section on plane ``z``."""
        return self.anatomy.area_mm2(self.index, z, tendon=True)

    def contains(self, xyz) -> np.ndarray:
        """Whether world points ``(N, 3)`` lie inside the muscle."""
        xyz = np.asarray(xyz, float).reshape(-1, 3)
        out = np.zeros(len(xyz), bool)
        for z in np.unique(xyz[:, 2]):
            sel = xyz[:, 2] == z
            out[sel] = self.anatomy.muscle_function(self.index, xyz[sel, 0], xyz[sel, 1], float(z)) < 0
        return out

    def surface(self, *, resolution_mm: float = 0.4):
        """Its exact closed surface as a ``pyvista.PolyData`` in world mm.

        The zero level set of its implicit function sampled on a grid of
        ``resolution_mm`` (flying edges with linear interpolation of the
        function's values, so the surface lies within a small fraction of
        a voxel of the analytic one).
        """
        import pyvista as pv

        if not 0.05 <= resolution_mm <= 5.0:
            raise MuscleBenchError(f"surface resolution must be 0.05 to 5 mm, got {resolution_mm}")
        m = self.shape
        s = np.linspace(0.0, 1.0, 65)
        centres = m.shape.centre_at(s)
        reach = max(m.shape.max_radius(v) for v in s) + 2 * resolution_mm
        lo = centres.min(axis=0) - reach
        hi = centres.max(axis=0) + reach
        xs = np.arange(lo[0], hi[0] + resolution_mm, resolution_mm)
        ys = np.arange(lo[1], hi[1] + resolution_mm, resolution_mm)
        zs = np.arange(m.z_bottom - 2 * resolution_mm, m.z_top + 2 * resolution_mm, resolution_mm)
        x, y = np.meshgrid(xs, ys)
        values = np.empty((len(zs), len(ys), len(xs)), np.float32)
        for k, z in enumerate(zs):
            values[k] = np.clip(self.anatomy.muscle_function(self.index, x, y, float(z)), -FAR_MM, FAR_MM)
        grid = pv.ImageData(
            dimensions=(len(xs), len(ys), len(zs)), spacing=(resolution_mm,) * 3, origin=(xs[0], ys[0], zs[0])
        )
        grid.point_data["f"] = values.ravel()
        mesh = (
            grid.contour([0.0], scalars="f", method="flying_edges")
            .triangulate()
            .clean(polys_to_lines=False, lines_to_points=False)
        )
        mesh.field_data["muscle"] = np.array([self.name])
        mesh.field_data["synthetic"] = np.array([1])
        return mesh


@dataclass
class PhantomTruth:
    """The ground truth of a phantom study (see the module docstring)."""

    labels: np.ndarray
    tendon: np.ndarray
    tissue: np.ndarray
    muscles: list[PhantomMuscle]
    anatomy: Anatomy
    seed: int

    def label_of(self, muscle: str) -> int:
        """The label value of ``muscle`` in :attr:`labels`."""
        return self.muscle(muscle).label

    def muscle(self, name: str) -> PhantomMuscle:
        for m in self.muscles:
            if m.name == name:
                return m
        raise MuscleBenchError(f"no muscle {name!r} in the phantom (it has {', '.join(m.name for m in self.muscles)})")


def _touch_pairs(labels: np.ndarray) -> set[tuple[int, int]]:
    """Label pairs that are 4-neighbours somewhere in the stack."""
    pairs = set()
    for a, b in ((labels[:, :-1], labels[:, 1:]), (labels[:, :, :-1], labels[:, :, 1:])):
        sel = (a != b) & (a > 0) & (b > 0)
        for p, q in set(zip(a[sel].tolist(), b[sel].tolist())):
            pairs.add((min(p, q), max(p, q)))
    return pairs


def _seed_pixel(labels: np.ndarray, tendon: np.ndarray, label: int, k0: int, k1: int) -> dict:
    """The pixel farthest from the muscle's border (and from its tendon) on its
    middle slice, or on the slice where that distance is largest when the
    middle one is thin."""
    middle = (k0 + k1) // 2
    best: tuple[float, int, int, int] | None = None
    for k in [middle, *range(k0, k1 + 1)]:
        dist = ndimage.distance_transform_edt(np.pad((labels[k] == label) & ~tendon[k], 1))[1:-1, 1:-1]
        row, col = np.unravel_index(int(np.argmax(dist)), dist.shape)
        if best is None or dist[row, col] > best[0] + (0 if k == middle else 2.0):
            best = (float(dist[row, col]), k, int(col), int(row))
        if k == middle and best[0] >= 8:
            break
    assert best is not None  # the loop ran at least once
    return {"slice": best[1], "x": best[2], "y": best[3]}


def write_phantom_truth(
    study: Study, anatomy: Anatomy, labels: np.ndarray, tendon: np.ndarray, tissue: np.ndarray, *, seed: int
) -> None:
    """Write the truth files of a phantom ``study`` built from ``anatomy`` with ``seed``."""
    pairs = _touch_pairs(labels)
    by_label = {m.label: m.name for m in anatomy.muscles}
    entries = []
    for i, m in enumerate(anatomy.muscles):
        present = np.flatnonzero((labels == m.label).any(axis=(1, 2)))
        if present.size == 0:
            raise MuscleBenchError(f"phantom muscle {m.name!r} covers no pixel at this size; use a larger --size")
        k0, k1 = int(present[0]), int(present[-1])
        touches = sorted(by_label[q if p == m.label else p] for p, q in pairs if m.label in (p, q))
        entries.append(
            {
                "name": m.name,
                "label": m.label,
                "colour": list(m.colour),
                "first_slice": k0,
                "last_slice": k1,
                "seed": _seed_pixel(labels, tendon, m.label, k0, k1),
                "touches": touches,
                "volume_mm3": round(anatomy.volume_mm3(i), 3),
                "tendon_ends": m.tendon_ends,
            }
        )
    write_truth(
        study,
        labels=labels,
        tendon=tendon,
        tissue=tissue,
        description={
            "synthetic": True,
            "note": "ground truth of a synthetic phantom; labels.npz holds labels, tendon and tissue (codes below)",
            "seed": seed,
            "slices": int(labels.shape[0]),
            "size": int(labels.shape[1]),
            "tissues": TISSUES,
            "muscles": entries,
            "anatomy": anatomy.to_json(),
        },
    )


def load_truth(study: Study) -> PhantomTruth:
    """Read the ground truth of a phantom ``study``.

    Raises
    ------
    FormatError
        When the study has no phantom truth (it is not a phantom) or its
        truth files are damaged.
    """
    files = read_truth(study)
    obj = files.description
    try:
        anatomy = Anatomy.from_json(obj["anatomy"])
        muscles = [
            PhantomMuscle(
                name=e["name"],
                label=int(e["label"]),
                first_slice=int(e["first_slice"]),
                last_slice=int(e["last_slice"]),
                seed=dict(e["seed"]),
                touches=list(e["touches"]),
                volume_mm3=float(e["volume_mm3"]),
                colour=tuple(e["colour"]),
                tendon_ends=list(e.get("tendon_ends", [])),
                anatomy=anatomy,
                index=anatomy.muscle_index(e["name"]),
            )
            for e in obj["muscles"]
        ]
    except (KeyError, TypeError, ValueError) as exc:
        raise FormatError(
            files.path, None, f"expected a complete phantom description, got a problem with {exc}"
        ) from None
    return PhantomTruth(
        labels=files.labels,
        tendon=files.tendon,
        tissue=files.tissue,
        muscles=muscles,
        anatomy=anatomy,
        seed=int(obj.get("seed", 0)),
    )

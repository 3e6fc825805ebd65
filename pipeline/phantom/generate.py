"""The synthetic phantom study: a transverse stack through an upper arm with its ground truth.

SPEC section 9. The phantom stands in for a Visible Human stack on a machine
with no data, and it knows the right answer, so every tool's accuracy is
measured rather than guessed. It is named as synthetic everywhere: the study
is called ``"Synthetic phantom (seed N)"`` and has ``synthetic: true``.

The anatomy is analytic. Every structure (the arm's skin outline, the
fat layer, the humerus, six muscles, eight vessels) is a *polar shape*: a
centre that drifts along the stack, an ellipse and a few harmonics of the
angle, all varying smoothly along its length; a muscle's size also follows a
spindle profile ``s**a * (1 - s)**b`` that closes it at both ends. A point
belongs to muscle *i* when its implicit function (below) is negative::

    f_i = max(g_i,                                 inside the muscle's own shape
              gap_bone - g_bone,                   off the humerus
              g_compartment + gap_fascia,          under the deep fascia
              max_v (gap_vessel - g_v),            outside every vessel
              max_j min(gap_ij - g_j, (g_i - g_j + gap_ij) / 2))   and not given to j

where ``g = rho - r(theta)`` is each shape's radial distance in mm. Where two
muscles' shapes overlap, the point goes to the one it lies deeper in, with a
gap of connective tissue between them, except for the pair that *touch*
(``gap_ij = 0``) which share their border exactly. The labels are this
function sampled at pixel centres; the exact surface is its zero level set
(:meth:`PhantomMuscle.surface`); the areas and volumes are its integrals
(:meth:`PhantomMuscle.area_mm2`, ``volume_mm3``). The tendon part of a
cross-section is the inner part ``rho / r(theta) < tau(s)`` near a tendinous
end, growing to the whole cross-section at the tip.

The same limb is built at any resolution: the field of view (264 mm) and the
stack's length (156 mm) are fixed, so the defaults (400 px, 40 slices) give
0.66 mm pixels and 4 mm between slices, as in a Visible Human stack shrunk
the thesis' way. Everything derives from the seed, so the same seed gives
byte-identical files.

Truth files, in the study's ``truth/`` folder:

``labels.npz``
    ``labels`` (K, H, W) uint8, 0 = not muscle, muscle *i* has its ``label``;
    ``tendon`` (K, H, W) bool, the tendon part of any muscle; ``tissue``
    (K, H, W) uint8, the tissue of every pixel (codes in :data:`TISSUES`).
``muscles.json``
    The muscles (name, label, colour, first and last slice, seed pixel,
    the muscles each touches, volume, tendinous ends) and the complete
    analytic description from which :func:`load_truth` rebuilds the shapes.

The recipe (names, sizes, colours) is ``resources/phantom_recipe.json``.
"""

from __future__ import annotations

import io
import zipfile
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import cv2
import numpy as np
from scipy import ndimage

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.atomic import atomic_write_bytes, atomic_write_json
from pipeline.io.study import Study
from pipeline.io.validate import load_json, load_npz_arrays

TRUTH_FORMAT = "musclebench-phantom-truth"
TRUTH_VERSION = 1
LABELS_FILE = "labels.npz"
MUSCLES_FILE = "muscles.json"

#: Tissue codes of ``PhantomTruth.tissue``.
TISSUES = {
    "gelatin": 0,
    "skin": 1,
    "fat": 2,
    "connective": 3,
    "cortex": 4,
    "marrow": 5,
    "vessel": 6,
    "muscle": 7,
    "tendon": 8,
    "fascia": 9,
}

#: A distance (mm) that is outside everything.
FAR_MM = 1.0e3

MIN_SLICES, MAX_SLICES = 4, 400
MIN_SIZE, MAX_SIZE = 64, 2048

#: Horizontal planes along a muscle whose cross-section centroids give its centreline.
CENTRELINE_LEVELS = 96
#: Degree of the least-squares polynomial in z through those centroids (see ``PhantomMuscle.centreline``).
CENTRELINE_DEGREE = 1


@dataclass(frozen=True)
class PhantomParams:
    """How big a phantom to make.

    Parameters
    ----------
    seed : int
        Seed of every random choice; the same seed gives identical files.
    slices : int
        Number of transverse slices (4 to 400) over the fixed 156 mm.
    size : int
        Width and height of each slice in pixels (64 to 2048) over the fixed
        264 mm field of view.
    """

    seed: int = 0
    slices: int = 40
    size: int = 400

    def __post_init__(self) -> None:
        for label, value in (("seed", self.seed), ("slices", self.slices), ("size", self.size)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise MuscleBenchError(f"phantom {label} must be an integer, got {value!r}")
        if self.seed < 0:
            raise MuscleBenchError(f"phantom seed must be 0 or more, got {self.seed}")
        if not MIN_SLICES <= self.slices <= MAX_SLICES:
            raise MuscleBenchError(f"phantom slices must be {MIN_SLICES} to {MAX_SLICES}, got {self.slices}")
        if not MIN_SIZE <= self.size <= MAX_SIZE:
            raise MuscleBenchError(f"phantom size must be {MIN_SIZE} to {MAX_SIZE} pixels, got {self.size}")


# ---------------------------------------------------------------------------
# Analytic shapes
# ---------------------------------------------------------------------------
def _harmonic_sum(cos_t, sin_t, orders, a, b):
    """``sum_n a_n cos(n t) + b_n sin(n t)`` from ``cos t`` and ``sin t``."""
    total = np.zeros(np.shape(cos_t))
    if len(orders) == 0:
        return total
    unit = cos_t + 1j * sin_t
    power = np.ones(np.shape(cos_t), complex)
    wanted = {int(n): (an, bn) for n, an, bn in zip(orders, a, b)}
    for n in range(1, max(wanted) + 1):
        power = power * unit
        if n in wanted:
            an, bn = wanted[n]
            total += an * power.real + bn * power.imag
    return total


@dataclass(frozen=True)
class PolarShape:
    """A closed curve ``r(theta)`` about a centre, varying along a parameter ``s``.

    Every figure is linear in ``s`` between its values at ``s = 0`` and
    ``s = 1``; the centre adds ``4 s (1 - s) * bend``. With a ``profile``
    ``(a, b)`` the size is also scaled by ``s**a (1 - s)**b`` (normalised to
    peak 1), a spindle closed at both ends; without one it is constant.

    Attributes
    ----------
    centre : (2, 2) ndarray
        Centre (x, y) mm at s = 0 and s = 1.
    bend : (2,) ndarray
        Extra displacement at s = 0.5.
    axes : (2, 2) ndarray
        Ellipse semi-axes (along the shape's own x and y) at s = 0 and 1.
    angle : (2,) ndarray
        Rotation of the ellipse and harmonics (radians) at s = 0 and 1.
    harmonics : (H, 5) ndarray
        Rows ``n, a0, b0, a1, b1``: the radius is multiplied by
        ``1 + sum a_n cos(n t) + b_n sin(n t)`` with a, b linear in s.
    profile : tuple of float or None
        Spindle exponents ``(a, b)``.
    """

    centre: np.ndarray
    bend: np.ndarray
    axes: np.ndarray
    angle: np.ndarray
    harmonics: np.ndarray
    profile: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name, shape in (("centre", (2, 2)), ("bend", (2,)), ("axes", (2, 2)), ("angle", (2,))):
            value = np.asarray(getattr(self, name), float)
            if value.shape != shape or not np.all(np.isfinite(value)):
                raise MuscleBenchError(f"polar shape {name} must be {shape} finite numbers, got {value.tolist()}")
            object.__setattr__(self, name, value)
        h = np.asarray(self.harmonics, float).reshape(-1, 5)
        object.__setattr__(self, "harmonics", h)
        if np.any(self.axes <= 0):
            raise MuscleBenchError(f"polar shape axes must be positive, got {self.axes.tolist()}")
        if np.any(np.abs(h[:, 1:3]).sum(axis=0) >= 0.8) or np.any(np.abs(h[:, 3:5]).sum(axis=0) >= 0.8):
            raise MuscleBenchError("polar shape harmonics add up to 0.8 or more: the radius could vanish")
        if self.profile is not None:
            a, b = (float(v) for v in self.profile)
            if a <= 0 or b <= 0:
                raise MuscleBenchError(f"spindle profile exponents must be positive, got {self.profile}")
            object.__setattr__(self, "profile", (a, b))

    def centre_at(self, s):
        """Centre ``(..., 2)`` at ``s`` (scalar or array)."""
        s = np.asarray(s, float)[..., None]
        return (1 - s) * self.centre[0] + s * self.centre[1] + 4 * s * (1 - s) * self.bend

    def scale_at(self, s):
        """Spindle scale at ``s``: 1 without a profile, 0 outside ``[0, 1]``."""
        s = np.asarray(s, float)
        if self.profile is None:
            return np.ones_like(s)
        a, b = self.profile
        peak = (a / (a + b)) ** a * (b / (a + b)) ** b
        inside = np.clip(s, 0.0, 1.0)
        return np.where((s > 0) & (s < 1), inside**a * (1 - inside) ** b / peak, 0.0)

    def radius(self, theta, s: float):
        """Radius (mm) at world angles ``theta`` on cross-section ``s`` (scalar)."""
        theta = np.asarray(theta, float)
        return self.radius_along(np.cos(theta), np.sin(theta), s)

    def radius_along(self, cos_theta, sin_theta, s: float):
        """Radius (mm) along the world directions ``(cos, sin)`` on cross-section ``s``.

        Taking the direction rather than the angle spares the arctangent and
        the trigonometry of each harmonic (powers of ``cos t + i sin t``).
        """
        s = float(s)
        ax, ay = (1 - s) * self.axes[0] + s * self.axes[1]
        rot = (1 - s) * self.angle[0] + s * self.angle[1]
        cr, sr = np.cos(rot), np.sin(rot)
        c = cos_theta * cr + sin_theta * sr
        si = sin_theta * cr - cos_theta * sr
        r = ax * ay / np.sqrt((ay * c) ** 2 + (ax * si) ** 2)
        modulation = _harmonic_sum(
            c,
            si,
            self.harmonics[:, 0],
            (1 - s) * self.harmonics[:, 1] + s * self.harmonics[:, 3],
            (1 - s) * self.harmonics[:, 2] + s * self.harmonics[:, 4],
        )
        return r * (1 + modulation) * float(self.scale_at(s))

    def max_radius(self, s: float) -> float:
        """An upper bound of the radius on cross-section ``s``."""
        s = float(s)
        axes = (1 - s) * self.axes[0] + s * self.axes[1]
        h = self.harmonics
        bound = 1 + np.abs((1 - s) * h[:, 1] + s * h[:, 3]).sum() + np.abs((1 - s) * h[:, 2] + s * h[:, 4]).sum()
        return float(axes.max() * bound * self.scale_at(s))

    def polar(self, x, y, s: float):
        """Distance ``rho`` and world direction ``(cos, sin)`` of points from the centre at ``s``."""
        cx, cy = self.centre_at(float(s))
        dx, dy = np.asarray(x, float) - cx, np.asarray(y, float) - cy
        rho = np.hypot(dx, dy)
        safe = np.where(rho > 0, rho, 1.0)
        return rho, np.where(rho > 0, dx / safe, 1.0), dy / safe

    def distance(self, x, y, s: float):
        """Radial signed distance ``rho - r(theta)`` (mm): negative inside."""
        rho, c, si = self.polar(x, y, s)
        return rho - self.radius_along(c, si, s)

    def to_json(self) -> dict:
        return {
            "centre": self.centre.tolist(),
            "bend": self.bend.tolist(),
            "axes": self.axes.tolist(),
            "angle": self.angle.tolist(),
            "harmonics": self.harmonics.tolist(),
            "profile": list(self.profile) if self.profile is not None else None,
        }

    @classmethod
    def from_json(cls, obj: dict) -> "PolarShape":
        return cls(
            centre=obj["centre"],
            bend=obj["bend"],
            axes=obj["axes"],
            angle=obj["angle"],
            harmonics=obj["harmonics"],
            profile=tuple(obj["profile"]) if obj.get("profile") else None,
        )


@dataclass(frozen=True)
class MuscleShape:
    """One muscle: its polar shape between ``z_top`` and ``z_bottom`` (mm) and
    the fractions of its length that are tendon at each end."""

    name: str
    label: int
    shape: PolarShape
    z_top: float
    z_bottom: float
    tendon_superior: float = 0.0
    tendon_inferior: float = 0.0
    colour: tuple[int, int, int] = (62, 37, 27)

    def __post_init__(self) -> None:
        if not self.z_top > self.z_bottom:
            raise MuscleBenchError(f"muscle {self.name!r}: z_top {self.z_top} must be above z_bottom {self.z_bottom}")
        for end, value in (("superior", self.tendon_superior), ("inferior", self.tendon_inferior)):
            if not 0.0 <= value < 0.5:
                raise MuscleBenchError(f"muscle {self.name!r}: {end} tendon fraction must be 0 to 0.5, got {value}")

    @property
    def length_mm(self) -> float:
        return self.z_top - self.z_bottom

    def s_at(self, z) -> np.ndarray:
        """Position along the muscle, 0 at its superior end, 1 at its inferior end."""
        return (self.z_top - np.asarray(z, float)) / self.length_mm

    def raw_distance(self, x, y, z: float):
        """Radial signed distance to the muscle's own shape, closed by its end planes."""
        s = float(self.s_at(z))
        d = self.shape.distance(x, y, s)
        return np.maximum(d, max(z - self.z_top, self.z_bottom - z))

    def tendon_tau(self, z: float) -> float:
        """Relative radius ``tau`` inside which a cross-section is tendon."""
        s = float(self.s_at(z))
        taus = [0.0]
        for length, dist in ((self.tendon_superior, s), (self.tendon_inferior, 1.0 - s)):
            if length > 0:
                fraction = np.clip((length - dist) / (0.65 * length), 0.0, 1.0)
                taus.append(float(np.sqrt(fraction)))
        return max(taus)

    @property
    def tendon_ends(self) -> list[str]:
        return [end for end, v in (("superior", self.tendon_superior), ("inferior", self.tendon_inferior)) if v > 0]

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "label": self.label,
            "shape": self.shape.to_json(),
            "z_top": self.z_top,
            "z_bottom": self.z_bottom,
            "tendon_superior": self.tendon_superior,
            "tendon_inferior": self.tendon_inferior,
            "colour": list(self.colour),
        }

    @classmethod
    def from_json(cls, obj: dict) -> "MuscleShape":
        return cls(
            name=str(obj["name"]),
            label=int(obj["label"]),
            shape=PolarShape.from_json(obj["shape"]),
            z_top=float(obj["z_top"]),
            z_bottom=float(obj["z_bottom"]),
            tendon_superior=float(obj["tendon_superior"]),
            tendon_inferior=float(obj["tendon_inferior"]),
            colour=tuple(int(c) for c in obj["colour"]),
        )


@dataclass(frozen=True)
class Vessel:
    """A vessel: a round tube through the whole stack, dark inside the threshold."""

    name: str
    centre: np.ndarray  # (2, 2) at the top and bottom of the stack
    radius: tuple[float, float]
    colour: tuple[int, int, int]

    def distance(self, x, y, u: float):
        cx, cy = (1 - u) * np.asarray(self.centre[0]) + u * np.asarray(self.centre[1])
        r = (1 - u) * self.radius[0] + u * self.radius[1]
        return np.hypot(np.asarray(x, float) - cx, np.asarray(y, float) - cy) - r

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "centre": np.asarray(self.centre).tolist(),
            "radius": list(self.radius),
            "colour": list(self.colour),
        }

    @classmethod
    def from_json(cls, obj: dict) -> "Vessel":
        return cls(
            str(obj["name"]),
            np.asarray(obj["centre"], float),
            tuple(float(r) for r in obj["radius"]),
            tuple(int(c) for c in obj["colour"]),
        )


@dataclass(frozen=True)
class Anatomy:
    """The analytic limb: arm, fat layer, humerus, muscles and vessels (world mm).

    ``u`` runs along the stack from ``z = 0`` (u = 0) down to
    ``z = -length_mm`` (u = 1); arm, fat and humerus vary with ``u``, each
    muscle with its own ``s``.
    """

    length_mm: float
    arm: PolarShape
    skin_mm: float
    fat_mm: tuple[float, float]
    fat_harmonics: np.ndarray  # (H, 3): n, a, b
    humerus: PolarShape
    cortex_mm: float
    gap_bone_mm: float
    gap_fascia_mm: float
    gap_vessel_mm: float
    gap_muscle_mm: float
    muscles: tuple[MuscleShape, ...]
    vessels: tuple[Vessel, ...]
    touching: tuple[tuple[str, str, float, float], ...]  # names and the u range with a fascia line

    def u_at(self, z: float) -> float:
        return float(-z / self.length_mm)

    def arm_distance(self, x, y, z: float):
        """Radial signed distance to the skin surface."""
        return self.arm.distance(x, y, self.u_at(z))

    def compartment_distance(self, x, y, z: float):
        """Radial signed distance to the deep fascia under the fat layer."""
        u = self.u_at(z)
        rho, c, si = self.arm.polar(x, y, u)
        rot = (1 - u) * self.arm.angle[0] + u * self.arm.angle[1]
        cr, sr = np.cos(rot), np.sin(rot)
        h = self.fat_harmonics
        fat = ((1 - u) * self.fat_mm[0] + u * self.fat_mm[1]) * (
            1 + _harmonic_sum(c * cr + si * sr, si * cr - c * sr, h[:, 0], h[:, 1], h[:, 2])
        )
        return rho - (self.arm.radius_along(c, si, u) - fat)

    def bone_distance(self, x, y, z: float):
        return self.humerus.distance(x, y, self.u_at(z))

    def muscle_index(self, name: str) -> int:
        for i, m in enumerate(self.muscles):
            if m.name == name:
                return i
        raise MuscleBenchError(f"no muscle {name!r} in the phantom (it has {', '.join(m.name for m in self.muscles)})")

    def pair_gap(self, i: int, j: int) -> float:
        names = {self.muscles[i].name, self.muscles[j].name}
        return 0.0 if any(names == {a, b} for a, b, _, _ in self.touching) else self.gap_muscle_mm

    def _neighbours(self, i: int, z: float) -> list[int]:
        """Muscles whose shapes can reach muscle ``i`` on cross-section ``z``."""
        mi = self.muscles[i]
        si = float(mi.s_at(z))
        if not 0 < si < 1:
            return []
        ci, ri = mi.shape.centre_at(si), mi.shape.max_radius(si)
        out = []
        for j, mj in enumerate(self.muscles):
            sj = float(mj.s_at(z))
            if j == i or not 0 < sj < 1:
                continue
            if np.hypot(*(mj.shape.centre_at(sj) - ci)) < ri + mj.shape.max_radius(sj) + 2 * self.gap_muscle_mm:
                out.append(j)
        return out

    def muscle_function(self, i: int, x, y, z: float):
        """The implicit function ``f_i`` (mm, negative inside) at points on plane ``z``.

        See the module docstring for its definition.
        """
        mi = self.muscles[i]
        yy = np.asarray(y, float)
        gi = mi.raw_distance(x, yy, z)
        s = float(mi.s_at(z))
        if not 0 < s < 1:
            return gi
        u = self.u_at(z)
        centre, reach = mi.shape.centre_at(s), mi.shape.max_radius(s) + 2 * self.gap_muscle_mm
        f = gi
        bone_reach = self.humerus.max_radius(u) + self.gap_bone_mm
        if np.hypot(*(self.humerus.centre_at(u) - centre)) < reach + bone_reach:
            f = np.maximum(f, self.gap_bone_mm - self.bone_distance(x, yy, z))
        f = np.maximum(f, self.compartment_distance(x, yy, z) + self.gap_fascia_mm)
        for v in self.vessels:
            vc = (1 - u) * v.centre[0] + u * v.centre[1]
            if np.hypot(*(vc - centre)) < reach + max(v.radius) + self.gap_vessel_mm:
                f = np.maximum(f, self.gap_vessel_mm - v.distance(x, yy, u))
        for j in self._neighbours(i, z):
            gap = self.pair_gap(i, j)
            gj = self.muscles[j].raw_distance(x, yy, z)
            f = np.maximum(f, np.minimum(gap - gj, 0.5 * (gi - gj + gap)))
        return f

    def muscle_functions(self, x, y, z: float) -> np.ndarray:
        """``f_i`` of every muscle at the same points, ``(M, ...)``.

        Equal to :meth:`muscle_function` for each ``i``, but the bone, fascia
        and vessel terms and each muscle's own shape are evaluated once for
        all muscles, which is what rasterising a slice needs.
        """
        yy = np.asarray(y, float)
        raw = np.stack(
            [
                m.raw_distance(x, yy, z) if 0 < float(m.s_at(z)) < 1 else np.full(np.shape(yy), FAR_MM)
                for m in self.muscles
            ]
        )
        u = self.u_at(z)
        common = np.maximum(
            self.gap_bone_mm - self.bone_distance(x, yy, z), self.compartment_distance(x, yy, z) + self.gap_fascia_mm
        )
        for v in self.vessels:
            common = np.maximum(common, self.gap_vessel_mm - v.distance(x, yy, u))
        out = raw.copy()
        for i, mi in enumerate(self.muscles):
            if not 0 < float(mi.s_at(z)) < 1:
                continue
            f = np.maximum(raw[i], common)
            for j in self._neighbours(i, z):
                gap = self.pair_gap(i, j)
                f = np.maximum(f, np.minimum(gap - raw[j], 0.5 * (raw[i] - raw[j] + gap)))
            out[i] = f
        return out

    def tendon_mask(self, i: int, x, y, z: float, inside):
        """Which of the points ``inside`` muscle ``i`` are its tendon."""
        mi = self.muscles[i]
        tau = mi.tendon_tau(z)
        if tau <= 0:
            return np.zeros(np.shape(inside), bool)
        s = float(mi.s_at(z))
        rho, c, si = mi.shape.polar(x, y, s)
        return inside & (rho < tau * mi.shape.radius_along(c, si, s))

    def area_mm2(self, i: int, z: float, *, tendon: bool = False, angles: int = 512, steps: int = 192) -> float:
        """Area (mm^2) of muscle ``i``'s cross-section on plane ``z`` (or of its tendon part).

        Integrated in polar coordinates about the muscle's centre along
        ``angles`` rays, each sampled at ``steps`` midpoints up to its own
        radius (the section lies inside its own shape); the trapezoid rule
        over the periodic angle is exact for the unclipped shape.
        """
        mi = self.muscles[i]
        s = float(mi.s_at(z))
        if not 0 < s < 1:
            return 0.0
        theta = (np.arange(angles) + 0.5) * (2 * np.pi / angles)
        r = mi.shape.radius(theta, s)
        t = (np.arange(steps) + 0.5) / steps
        if tendon:
            t = t * mi.tendon_tau(z)
            if t[-1] <= 0:
                return 0.0
        c = mi.shape.centre_at(s)
        rr = np.outer(r, t)
        x = c[0] + rr * np.cos(theta)[:, None]
        y = c[1] + rr * np.sin(theta)[:, None]
        inside = self.muscle_function(i, x, y, z) < 0
        dt = (t[1] - t[0]) if steps > 1 else t[0] * 2
        return float(((inside * t).sum(axis=1) * r**2).sum() * dt * (2 * np.pi / angles))

    def volume_mm3(self, i: int, *, nodes: int = 40, tendon: bool = False) -> float:
        """Volume (mm^3) of muscle ``i``: Gauss-Legendre integral of its area along z."""
        mi = self.muscles[i]
        xg, wg = np.polynomial.legendre.leggauss(nodes)
        half = 0.5 * mi.length_mm
        zs = mi.z_bottom + half * (xg + 1)
        return float(sum(w * self.area_mm2(i, z, tendon=tendon, angles=160, steps=48) for z, w in zip(zs, wg)) * half)

    def to_json(self) -> dict:
        return {
            "length_mm": self.length_mm,
            "arm": self.arm.to_json(),
            "skin_mm": self.skin_mm,
            "fat_mm": list(self.fat_mm),
            "fat_harmonics": np.asarray(self.fat_harmonics).tolist(),
            "humerus": self.humerus.to_json(),
            "cortex_mm": self.cortex_mm,
            "gaps_mm": {
                "bone": self.gap_bone_mm,
                "fascia": self.gap_fascia_mm,
                "vessel": self.gap_vessel_mm,
                "muscle": self.gap_muscle_mm,
            },
            "muscles": [m.to_json() for m in self.muscles],
            "vessels": [v.to_json() for v in self.vessels],
            "touching": [{"pair": [a, b], "fascia_u": [u0, u1]} for a, b, u0, u1 in self.touching],
        }

    @classmethod
    def from_json(cls, obj: dict) -> "Anatomy":
        gaps = obj["gaps_mm"]
        return cls(
            length_mm=float(obj["length_mm"]),
            arm=PolarShape.from_json(obj["arm"]),
            skin_mm=float(obj["skin_mm"]),
            fat_mm=tuple(float(v) for v in obj["fat_mm"]),
            fat_harmonics=np.asarray(obj["fat_harmonics"], float).reshape(-1, 3),
            humerus=PolarShape.from_json(obj["humerus"]),
            cortex_mm=float(obj["cortex_mm"]),
            gap_bone_mm=float(gaps["bone"]),
            gap_fascia_mm=float(gaps["fascia"]),
            gap_vessel_mm=float(gaps["vessel"]),
            gap_muscle_mm=float(gaps["muscle"]),
            muscles=tuple(MuscleShape.from_json(m) for m in obj["muscles"]),
            vessels=tuple(Vessel.from_json(v) for v in obj["vessels"]),
            touching=tuple(
                (t["pair"][0], t["pair"][1], float(t["fascia_u"][0]), float(t["fascia_u"][1])) for t in obj["touching"]
            ),
        )


# ---------------------------------------------------------------------------
# From the recipe and a seed to an anatomy
# ---------------------------------------------------------------------------
def load_recipe() -> dict:
    """The phantom recipe shipped in ``resources/phantom_recipe.json``."""
    from resources import read_json

    return read_json("phantom_recipe.json")


def build_anatomy(recipe: dict, seed: int) -> Anatomy:
    """Turn the recipe into world-mm shapes, each figure jittered by the seed.

    The arm's centre is the middle of the field of view; ``u`` ranges of
    the muscles become z ranges over the recipe's stack length.
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 1997]))
    jit = recipe["jitter"]
    mid = np.full(2, 0.5 * float(recipe["field_mm"]))
    length = float(recipe["length_mm"])
    k = float(recipe.get("scale", 1.0))

    def move(points) -> np.ndarray:
        p = k * np.asarray(points, float)
        return p + mid + rng.normal(0.0, jit["centre_mm"], p.shape[-1:])

    def harmonics(rows) -> np.ndarray:
        h = np.asarray(rows, float).reshape(-1, 5)
        h[:, 1:] += rng.normal(0.0, jit["harmonic"], h[:, 1:].shape)
        return h

    def angle(deg) -> np.ndarray:
        return np.radians(np.asarray(deg, float) + rng.normal(0.0, jit["angle_deg"]))

    arm_r = recipe["arm"]
    arm = PolarShape(
        centre=move(arm_r["centre"]),
        bend=np.zeros(2),
        axes=k * np.asarray(arm_r["axes"], float),
        angle=angle(arm_r["angle_deg"]),
        harmonics=harmonics(arm_r["harmonics"]),
    )
    bone_r = recipe["humerus"]
    humerus = PolarShape(
        centre=move(bone_r["centre"]),
        bend=np.zeros(2),
        axes=k * np.asarray(bone_r["axes"], float),
        angle=angle(bone_r["angle_deg"]),
        harmonics=harmonics(bone_r["harmonics"]),
    )
    base = np.asarray(recipe["colours"]["muscle"], float)
    muscles = []
    for label, m in enumerate(recipe["muscles"], start=1):
        u0, u1 = np.clip(np.asarray(m["u"], float) + rng.normal(0.0, jit["u"], 2), 0.01, 0.99)
        scale = 1 + rng.normal(0.0, jit["radius_frac"])
        axes = k * np.asarray(m["axes"], float) * scale
        shape = PolarShape(
            centre=move(m["centre"]),
            bend=k * np.asarray(m["bend"], float),
            axes=np.stack([axes, axes * (1 + rng.normal(0.0, jit["radius_frac"], 2))]),
            angle=angle(m["angle_deg"]),
            harmonics=harmonics(m["harmonics"]),
            profile=tuple(m["profile"]),
        )
        colour = tuple(int(c) for c in np.clip(base + np.asarray(m["shade"], float), 0, 255))
        muscles.append(
            MuscleShape(
                name=m["name"],
                label=label,
                shape=shape,
                z_top=-u0 * length,
                z_bottom=-u1 * length,
                tendon_superior=float(m["tendon"]["superior"]),
                tendon_inferior=float(m["tendon"]["inferior"]),
                colour=colour,
            )
        )
    vessels = tuple(
        Vessel(
            v["name"],
            k * np.asarray(v["centre"], float) + mid + rng.normal(0.0, 0.5 * jit["centre_mm"], 2),
            tuple(k * float(r) for r in v["radius"]),
            tuple(int(c) for c in v["colour"]),
        )
        for v in recipe["vessels"]
    )
    gaps = recipe["gaps_mm"]
    return Anatomy(
        length_mm=length,
        arm=arm,
        skin_mm=float(arm_r["skin_mm"]),
        fat_mm=tuple(k * float(f) for f in arm_r["fat_mm"]),
        fat_harmonics=np.asarray(arm_r["fat_harmonics"], float).reshape(-1, 3),
        humerus=humerus,
        cortex_mm=k * float(bone_r["cortex_mm"]),
        gap_bone_mm=float(bone_r["gap_mm"]),
        gap_fascia_mm=float(gaps["fascia"]),
        gap_vessel_mm=float(gaps["vessel"]),
        gap_muscle_mm=float(gaps["muscle"]),
        muscles=tuple(muscles),
        vessels=vessels,
        touching=tuple(
            (t["pair"][0], t["pair"][1], float(t["fascia_u"][0]), float(t["fascia_u"][1])) for t in recipe["touching"]
        ),
    )


# ---------------------------------------------------------------------------
# Rasterising the truth and painting the slices
# ---------------------------------------------------------------------------
def _arm_box(anatomy: Anatomy, z: float, xs: np.ndarray, ys: np.ndarray) -> tuple[slice, slice]:
    """Rows and columns of the pixels the arm can cover on plane ``z``."""
    u = anatomy.u_at(z)
    (cx, cy), r = anatomy.arm.centre_at(u), anatomy.arm.max_radius(u) + 1.0
    c0, c1 = np.searchsorted(xs, [cx - r, cx + r])
    r0, r1 = np.searchsorted(ys, [cy - r, cy + r])
    return slice(int(r0), int(r1)), slice(int(c0), int(c1))


def rasterize_slice(
    anatomy: Anatomy, z: float, xs: np.ndarray, ys: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Truth of one slice: which pixel centres lie in which muscle, tendon and tissue.

    Parameters
    ----------
    anatomy : Anatomy
    z : float
        The slice's plane (world mm).
    xs, ys : (W,) and (H,) ndarray
        World x of the pixel columns and y of the rows (mm).

    Returns
    -------
    labels : (H, W) uint8
    tendon : (H, W) bool
    tissue : (H, W) uint8 with the codes of :data:`TISSUES`
    """
    shape = (len(ys), len(xs))
    labels = np.zeros(shape, np.uint8)
    tendon = np.zeros(shape, bool)
    tissue = np.full(shape, TISSUES["gelatin"], np.uint8)
    rows, cols = _arm_box(anatomy, z, xs, ys)
    x, y = np.meshgrid(xs[cols], ys[rows])
    t = tissue[rows, cols]
    arm = anatomy.arm_distance(x, y, z)
    t[arm < 0] = TISSUES["skin"]
    t[arm < -anatomy.skin_mm] = TISSUES["fat"]
    t[anatomy.compartment_distance(x, y, z) < 0] = TISSUES["connective"]
    bone = anatomy.bone_distance(x, y, z)
    t[bone < 0] = TISSUES["cortex"]
    t[bone < -anatomy.cortex_mm] = TISSUES["marrow"]
    functions = anatomy.muscle_functions(x, y, z)
    lab, ten = labels[rows, cols], tendon[rows, cols]
    for i, m in enumerate(anatomy.muscles):
        inside = functions[i] < 0
        if inside.any():
            lab[inside] = m.label
            ten |= anatomy.tendon_mask(i, x, y, z, inside)
    tissue[labels > 0] = TISSUES["muscle"]
    tissue[tendon] = TISSUES["tendon"]
    u = anatomy.u_at(z)
    for a, b, u0, u1 in anatomy.touching:
        if u0 <= u <= u1:
            la = labels == anatomy.muscles[anatomy.muscle_index(a)].label
            lb = labels == anatomy.muscles[anatomy.muscle_index(b)].label
            tissue[(la & ndimage.binary_dilation(lb)) | (lb & ndimage.binary_dilation(la))] = TISSUES["fascia"]
    free = (arm < -anatomy.skin_mm) & (labels[rows, cols] == 0) & (bone > 0)
    for v in anatomy.vessels:
        t[free & (v.distance(x, y, u) < 0)] = TISSUES["vessel"]
    return labels, tendon, tissue


def _unit_noise(rng: np.random.Generator, shape: tuple[int, int], sigma_px: float) -> np.ndarray:
    """Gaussian-blurred white noise scaled to unit standard deviation.

    Smooth noise (``sigma_px`` of 3 or more) is drawn on a coarser grid and
    enlarged, which looks the same and costs a fraction.
    """
    if sigma_px >= 3:
        step = max(1, int(sigma_px // 1.5))
        small = (max(2, shape[0] // step + 2), max(2, shape[1] // step + 2))
        n = cv2.GaussianBlur(
            rng.standard_normal(small, dtype=np.float32), (0, 0), sigma_px / step, borderType=cv2.BORDER_REFLECT
        )
        n = cv2.resize(n, (small[1] * step, small[0] * step), interpolation=cv2.INTER_CUBIC)[: shape[0], : shape[1]]
    else:
        n = rng.standard_normal(shape, dtype=np.float32)
        if sigma_px > 0:
            n = cv2.GaussianBlur(n, (0, 0), sigma_px, borderType=cv2.BORDER_REFLECT)
    return (n - n.mean()) / max(float(n.std()), 1e-6)


def _oriented_noise(
    rng: np.random.Generator, shape: tuple[int, int], angle: float, long_px: float, short_px: float
) -> np.ndarray:
    """Anisotropic noise streaked along ``angle`` (fibre texture), unit std."""
    half = int(np.ceil(3 * long_px))
    yy, xx = np.mgrid[-half : half + 1, -half : half + 1].astype(np.float32)
    along = xx * np.cos(angle) + yy * np.sin(angle)
    across = -xx * np.sin(angle) + yy * np.cos(angle)
    kernel = np.exp(-0.5 * ((along / long_px) ** 2 + (across / short_px) ** 2))
    n = cv2.filter2D(
        rng.standard_normal(shape, dtype=np.float32), -1, kernel / kernel.sum(), borderType=cv2.BORDER_REFLECT
    )
    return (n - n.mean()) / max(float(n.std()), 1e-6)


def _fat_lobules(rng: np.random.Generator, shape: tuple[int, int], spacing_px: float) -> tuple[np.ndarray, np.ndarray]:
    """Random fat lobules (a Voronoi diagram of random seeds).

    Returns the thin lines between lobules as a 0..1 weight and a tone of
    unit spread that is constant over each lobule.
    """
    count = max(4, int(shape[0] * shape[1] / spacing_px**2))
    rows, cols = rng.integers(0, shape[0], count), rng.integers(0, shape[1], count)
    seeds = np.ones(shape, bool)
    seeds[rows, cols] = False
    ids = np.zeros(shape, np.int64)
    ids[rows, cols] = np.arange(count)
    _, (ri, ci) = ndimage.distance_transform_edt(seeds, return_indices=True)
    lobule = ids[ri, ci]
    edge = np.zeros(shape, bool)
    edge[:-1] |= lobule[:-1] != lobule[1:]
    edge[:, :-1] |= lobule[:, :-1] != lobule[:, 1:]
    tone = rng.standard_normal(count).astype(np.float32)[lobule]
    return cv2.GaussianBlur(edge.astype(np.float32), (0, 0), 0.6), tone


def paint_slice(
    anatomy: Anatomy,
    colours: dict,
    labels: np.ndarray,
    tendon: np.ndarray,
    tissue: np.ndarray,
    *,
    z: float,
    xs: np.ndarray,
    ys: np.ndarray,
    pixel_mm: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """The RGB image of one slice, painted from its truth.

    Each tissue gets its colour with its own texture (gelatin swirls, fat
    lobules between darker septa, muscle fibre streaks with lighter
    perimysium, pale tendon blended in, a cream cortex around spotted
    marrow, dark vessels), then the whole slice a mild blur and noise.
    Returns an ``(H, W, 3) uint8`` array.
    """

    def col(name: str) -> np.ndarray:
        return np.asarray(colours[name], np.float32)

    shape = labels.shape
    mm = 1.0 / pixel_mm
    std = col("gelatin_std")
    img = (
        col("gelatin")
        + _unit_noise(rng, shape, 14.0 * mm)[..., None] * std * 0.5
        + _unit_noise(rng, shape, 0.8)[..., None] * std * 0.8
    )
    rows, cols = _arm_box(anatomy, z, xs, ys)
    crop = img[rows, cols]
    t, lab, ten = tissue[rows, cols], labels[rows, cols], tendon[rows, cols]
    cshape = t.shape
    grain = _unit_noise(rng, cshape, 0.6)[..., None]

    def put(name: str, value) -> None:
        mask = t == TISSUES[name]
        crop[mask] = value[mask] if np.ndim(value) == 3 else value

    lobule_px = 7.0 * mm
    septa, lobule_tone = _fat_lobules(rng, cshape, lobule_px)
    septa = septa[..., None]
    fat = (
        col("fat")
        + (0.5 * lobule_tone + 0.45 * _unit_noise(rng, cshape, 0.5 * lobule_px))[..., None] * col("fat_std")
        + grain * col("fat_std") * 0.3
    )
    put("fat", fat * (1 - 0.7 * septa) + col("fat_septum") * 0.7 * septa)
    put("connective", fat - col("fat") + col("connective"))
    put("skin", col("skin") + grain * 8.0)
    put("cortex", col("cortex") + _unit_noise(rng, cshape, 0.8)[..., None] * np.float32([9, 9, 7]))
    put("marrow", col("marrow") + _unit_noise(rng, cshape, 1.5 * mm)[..., None] * np.float32([18, 12, 9]))
    band = _unit_noise(rng, cshape, 0.9 * mm)
    perimysium = (np.clip(1 - np.abs(band) / 0.12, 0, 1) * np.clip(_unit_noise(rng, cshape, 3.0 * mm) + 0.4, 0, 1))[
        ..., None
    ]
    fine = rng.standard_normal(cshape + (1,), dtype=np.float32)
    tone = _unit_noise(rng, cshape, 5.0 * mm)[..., None]
    streaks = [_oriented_noise(rng, cshape, angle, 2.0, 0.6) for angle in (0.5, 2.1)]
    palette = np.zeros((256, 3), np.float32)
    for m in anatomy.muscles:
        palette[m.label] = m.colour
    inside = lab > 0
    streak = np.where(lab % 2 == 1, streaks[1], streaks[0])[inside][:, None]
    crop[inside] = (
        palette[lab[inside]]
        + streak * col("muscle_texture")
        + perimysium[inside] * col("perimysium")
        + fine[inside] * col("muscle_noise")
        + tone[inside] * col("muscle_tone")
    )
    if ten.any():
        soft = cv2.GaussianBlur(ten.astype(np.float32), (0, 0), 0.8)
        weight = np.where(lab > 0, np.clip(soft * 1.6 - 0.2, 0, 1), 0.0)[..., None]
        pale = col("tendon") + _unit_noise(rng, cshape, 1.0)[..., None] * np.float32([9, 9, 9])
        crop[:] = crop * (1 - weight) + pale * weight
    put("fascia", col("fascia") + grain * 6.0)
    vessel = t == TISSUES["vessel"]
    if vessel.any():
        r, c = np.nonzero(vessel)
        px, py, u = xs[cols][c], ys[rows][r], anatomy.u_at(z)
        nearest = np.argmin([v.distance(px, py, u) for v in anatomy.vessels], axis=0)
        palette = np.asarray([v.colour for v in anatomy.vessels], np.float32)
        crop[r, c] = palette[nearest] + grain[r, c] * 3.0
    sigma = float(colours["blur_sigma_px"])
    if sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), sigma)
    img += rng.standard_normal(img.shape, dtype=np.float32) * np.float32(colours["noise_std"])
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


# ---------------------------------------------------------------------------
# The study and its truth
# ---------------------------------------------------------------------------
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
        steps sideways (the deltoid's centroids lie up to 12 mm off its shape's
        centre), and planes perpendicular to the shape's centre would tilt
        against the muscle itself (by up to 18 degrees on the deltoid).

        The horizontal cross-sections are integrated exactly as
        :meth:`Anatomy.area_mm2` does (polar rays about the shape's centre) on
        ``CENTRELINE_LEVELS`` planes evenly spread along the shape; the line
        spans the planes where the muscle has a cross-section (a clipped muscle
        may end before its shape does) and is the least-squares polynomial of
        degree ``CENTRELINE_DEGREE`` in ``z`` of their centroids, weighted by
        their areas. The degree is 1, a straight line through the muscle's
        mass: the phantom's shapes bend by at most 8 degrees, while the
        centroids of the small sections near the tips swing sideways with
        every clip (by 30 to 75 degrees of slope), and a cubic or a smoothing
        spline through them tilted the reference planes near the tips by 30
        to 45 degrees, where a section's area changes by tens of percent per
        degree. It is computed once per muscle (about a second).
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

    def muscle(self, name: str) -> PhantomMuscle:
        for m in self.muscles:
            if m.name == name:
                return m
        raise MuscleBenchError(f"no muscle {name!r} in the phantom (it has {', '.join(m.name for m in self.muscles)})")


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """An ``.npz`` archive with fixed timestamps, so equal arrays give equal bytes."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, array in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(array), allow_pickle=False)
            zf.writestr(info, member.getvalue())
    return buf.getvalue()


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
    best = None
    for k in [middle, *range(k0, k1 + 1)]:
        dist = ndimage.distance_transform_edt(np.pad((labels[k] == label) & ~tendon[k], 1))[1:-1, 1:-1]
        row, col = np.unravel_index(int(np.argmax(dist)), dist.shape)
        if best is None or dist[row, col] > best[0] + (0 if k == middle else 2.0):
            best = (float(dist[row, col]), k, int(col), int(row))
        if k == middle and best[0] >= 8:
            break
    return {"slice": best[1], "x": best[2], "y": best[3]}


def make_phantom_study(root: str | Path, *, seed: int = 0, slices: int = 40, size: int = 400) -> Study:
    """Generate the phantom study in folder ``root`` and return it.

    Parameters
    ----------
    root : path
        The study folder (created; an existing study there is overwritten).
    seed : int
        Seed of the anatomy's variations, the textures and the noise.
    slices : int
        Number of slices over the 156 mm stack (default 40: 4 mm apart).
    size : int
        Slice width and height in pixels over 264 mm (default 400: 0.66 mm).

    Returns
    -------
    Study
        Named ``"Synthetic phantom (seed N)"``, ``synthetic=True``, with its
        truth in ``truth/`` (see the module docstring).

    Examples
    --------
    >>> study = make_phantom_study(tmp / "phantom", seed=1, slices=16, size=200)  # doctest: +SKIP
    >>> truth = load_truth(study)  # doctest: +SKIP
    """
    params = PhantomParams(seed=seed, slices=slices, size=size)
    recipe = load_recipe()
    anatomy = build_anatomy(recipe, params.seed)
    pixel_mm = float(recipe["field_mm"]) / params.size
    spacing_mm = anatomy.length_mm / (params.slices - 1)
    coords = np.arange(params.size) * pixel_mm
    z_mm = -np.arange(params.slices) * spacing_mm
    shape = (params.slices, params.size, params.size)
    labels = np.zeros(shape, np.uint8)
    tendon = np.zeros(shape, bool)
    tissue = np.zeros(shape, np.uint8)
    streams = np.random.SeedSequence([params.seed, 2005]).spawn(params.slices)
    images = []
    for k, z in enumerate(z_mm):
        labels[k], tendon[k], tissue[k] = rasterize_slice(anatomy, float(z), coords, coords)
        images.append(
            paint_slice(
                anatomy,
                recipe["colours"],
                labels[k],
                tendon[k],
                tissue[k],
                z=float(z),
                xs=coords,
                ys=coords,
                pixel_mm=pixel_mm,
                rng=np.random.default_rng(streams[k]),
            )
        )
    name = f"Synthetic phantom (seed {params.seed})"
    meta = {
        "phantom": {
            "seed": params.seed,
            "slices": params.slices,
            "size": params.size,
            "note": "synthetic: generated by pipeline.phantom.generate, not a real cryosection",
        }
    }
    study = Study.create(
        root, name, images, pixel_mm=pixel_mm, slice_spacing_mm=spacing_mm, z0_mm=0.0, synthetic=True, meta=meta
    )
    _write_truth(study, anatomy, labels, tendon, tissue, params)
    return study


def _write_truth(
    study: Study, anatomy: Anatomy, labels: np.ndarray, tendon: np.ndarray, tissue: np.ndarray, params: PhantomParams
) -> None:
    truth_dir = study.truth_dir
    atomic_write_bytes(truth_dir / LABELS_FILE, _npz_bytes({"labels": labels, "tendon": tendon, "tissue": tissue}))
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
    atomic_write_json(
        truth_dir / MUSCLES_FILE,
        {
            "format": TRUTH_FORMAT,
            "version": TRUTH_VERSION,
            "synthetic": True,
            "note": "ground truth of a synthetic phantom; labels.npz holds labels, tendon and tissue (codes below)",
            "seed": params.seed,
            "slices": params.slices,
            "size": params.size,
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
    folder = Path(study.root) / "truth"
    path = folder / MUSCLES_FILE
    if not path.is_file():
        raise FormatError(
            path, None, f"expected the truth of a phantom study, got no {MUSCLES_FILE} (is {study.name!r} a phantom?)"
        )
    obj = load_json(path, what="phantom truth file")
    if not isinstance(obj, dict) or obj.get("format") != TRUTH_FORMAT:
        raise FormatError(
            path, None, f"expected a {TRUTH_FORMAT} file, got {obj.get('format') if isinstance(obj, dict) else obj!r}"
        )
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
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise FormatError(path, None, f"expected a complete phantom description, got a problem with {exc}") from None
    labels_path = folder / LABELS_FILE
    arrays = load_npz_arrays(
        labels_path,
        ("labels", "tendon", "tissue"),
        shape=(study.n_slices, *study.shape),
        dtypes={"labels": ("uint8",), "tendon": ("bool", "uint8"), "tissue": ("uint8",)},
    )
    labels, tendon, tissue = arrays["labels"], arrays["tendon"].astype(bool), arrays["tissue"]
    return PhantomTruth(
        labels=labels, tendon=tendon, tissue=tissue, muscles=muscles, anatomy=anatomy, seed=int(obj.get("seed", 0))
    )


def phantom_summary(study: Study, truth: PhantomTruth) -> dict:
    """The JSON description ``musclebench phantom --json`` prints."""
    return {
        "study": str(Path(study.root).resolve()),
        "slices": study.n_slices,
        "muscles": [
            {
                "name": m.name,
                "first_slice": m.first_slice,
                "last_slice": m.last_slice,
                "seed": dict(m.seed),
                "touches": list(m.touches),
            }
            for m in truth.muscles
        ],
    }

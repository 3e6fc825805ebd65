"""The phantom's analytic shapes: polar shapes, muscle shapes along the stack, and vessels.

A *polar shape* is a centre that drifts along the stack, an ellipse and a few
harmonics of the angle, all varying smoothly along its length; its radial
distance ``g = rho - r(theta)`` in mm is negative inside. See
:mod:`pipeline.phantom.generate` for how the anatomy combines them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import MuscleBenchError

#: A distance (mm) that is outside everything.
FAR_MM = 1.0e3


def rgb(values) -> tuple[int, int, int]:
    """Three integers (a colour) from a recipe's or a file's list."""
    r, g, b = (int(v) for v in values)
    return r, g, b


def pair(values, scale: float = 1.0) -> tuple[float, float]:
    """Two numbers (a range, two radii) from a list, times ``scale``."""
    a, b = (scale * float(v) for v in values)
    return a, b


def harmonic_sum(cos_t, sin_t, orders, a, b):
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
        modulation = harmonic_sum(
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
            colour=rgb(obj["colour"]),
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
            pair(obj["radius"]),
            rgb(obj["colour"]),
        )

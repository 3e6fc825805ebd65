"""The phantom's anatomy: the arm, the humerus, the muscles and vessels, and
each muscle's implicit function (see :mod:`pipeline.phantom.generate`); built
from the recipe and a seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.phantom.shapes import FAR_MM, MuscleShape, PolarShape, Vessel, harmonic_sum, pair, rgb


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
            1 + harmonic_sum(c * cr + si * sr, si * cr - c * sr, h[:, 0], h[:, 1], h[:, 2])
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
            fat_mm=pair(obj["fat_mm"]),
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
        colour = rgb(np.clip(base + np.asarray(m["shade"], float), 0, 255))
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
            pair(v["radius"], k),
            rgb(v["colour"]),
        )
        for v in recipe["vessels"]
    )
    gaps = recipe["gaps_mm"]
    return Anatomy(
        length_mm=length,
        arm=arm,
        skin_mm=float(arm_r["skin_mm"]),
        fat_mm=pair(arm_r["fat_mm"], k),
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

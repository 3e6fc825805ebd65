"""Attach library muscles to a skeleton model's muscles.

The *map* says which OpenSim muscle each library muscle rides (by default
the one of the same name). The *registration* places each library muscle in
the model's space at a reference pose (the coordinates' defaults unless
given): a similarity (scale, rotation, translation) that puts the library
muscle's origin centroid on the start of the OpenSim path and its line of
action along the path's chord, scaled so the library's rest length becomes
OpenSim's path length (the insertion centroid then lands on the path's end
when the line follows the path). The rotation about that line is the
smallest one taking the library's line onto the chord, turned by an
optional roll. The scale (model mm per library mm) is reported, so a user
sees how far the library and the model disagree in size.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.errors import MuscleBenchError
from pipeline.io.points import Plane, PointsMuscle
from pipeline.model.rotations import rotation_between
from pipeline.model.wireframe import build_wireframe
from pipeline.skeleton.model import SkeletonModel, SkeletonPose


def parse_muscle_map(text: str | None) -> dict[str, str]:
    """``"LIB=OSIM,LIB2=OSIM2"`` as ``{library name: OpenSim muscle}``."""
    mapping: dict[str, str] = {}
    for item in (text or "").split(","):
        if not item.strip():
            continue
        lib, sep, osim = item.partition("=")
        if not sep or not lib.strip() or not osim.strip():
            raise MuscleBenchError(f"--map: expected LIBNAME=OSIMNAME pairs separated by commas, got {item.strip()!r}")
        if lib.strip() in mapping:
            raise MuscleBenchError(f"--map: expected each library muscle once, got {lib.strip()!r} twice")
        mapping[lib.strip()] = osim.strip()
    return mapping


def resolve_map(
    library: Sequence[str], model: SkeletonModel, mapping: Mapping[str, str] | None = None
) -> dict[str, str]:
    """Which OpenSim muscle each attached library muscle rides.

    The given pairs, then every other library muscle whose name is an
    OpenSim muscle. Library muscles that match nothing stay unattached.

    Raises
    ------
    MuscleBenchError
        A pair naming a muscle the library or the model does not have, two
        library muscles on one model muscle, or nothing attached at all.
    """
    mapping = dict(mapping or {})
    unknown_lib = sorted(set(mapping) - set(library))
    if unknown_lib:
        raise MuscleBenchError(f"--map: expected library muscles among {list(library)}, got {unknown_lib}")
    unknown_osim = sorted(set(mapping.values()) - set(model.muscles))
    if unknown_osim:
        raise MuscleBenchError(f"--map: expected {model.path} muscles among {list(model.muscles)}, got {unknown_osim}")
    out = {name: mapping[name] for name in library if name in mapping}
    taken = set(out.values())
    for name in library:
        if name not in out and name in model.muscles and name not in taken:
            out[name] = name
            taken.add(name)
    values = list(out.values())
    twice = sorted({v for v in values if values.count(v) > 1})
    if twice:
        raise MuscleBenchError(f"--map: expected one library muscle per OpenSim muscle, got {twice} more than once")
    if not out:
        raise MuscleBenchError(
            f"attach: no library muscle is named like a muscle of {model.path} ({', '.join(model.muscles)}); "
            "give --map LIBNAME=OSIMNAME,..."
        )
    return out


@dataclass(frozen=True, eq=False)
class Attachment:
    """One library muscle registered onto one OpenSim muscle.

    Attributes
    ----------
    library : str
        The library muscle's name.
    muscle : str
        The OpenSim muscle it rides.
    scale : float
        Model mm per library mm: OpenSim's path length at the reference
        pose over the library muscle's rest length.
    rotation : (3, 3) ndarray
        Library axes to ground axes.
    translation : (3,) ndarray
        mm: ``x_model = scale * rotation @ x_library + translation``.
    roll_deg : float
        The turn about the line of action added to the smallest rotation.
    registered : PointsMuscle
        The library muscle mapped into ground at the reference pose.
    reference : SkeletonPose
        The pose it was registered at.
    """

    library: str
    muscle: str
    scale: float
    rotation: np.ndarray
    translation: np.ndarray
    roll_deg: float
    registered: PointsMuscle
    reference: SkeletonPose

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Library points (mm) into ground at the reference pose (mm)."""
        return self.scale * np.asarray(points, float) @ self.rotation.T + self.translation


def transform_muscle(muscle: PointsMuscle, scale: float, rotation: np.ndarray, translation: np.ndarray) -> PointsMuscle:
    """A ``.points`` muscle moved by ``x -> scale * rotation @ x + translation``."""
    planes = []
    for p in muscle.planes:
        matrix = np.array(p.matrix, float)
        matrix[:3, :3] = scale * matrix[:3, :3] @ rotation.T
        planes.append(
            Plane(
                points=scale * np.asarray(p.points, float) @ rotation.T + translation,
                offset=scale * rotation @ np.asarray(p.offset, float) + translation,
                matrix=matrix,
                centroid=scale * rotation @ np.asarray(p.centroid, float) + translation,
                tendon=p.tendon,
            )
        )
    return PointsMuscle(name=muscle.name, planes=planes)


def attach(
    muscle: PointsMuscle,
    model: SkeletonModel,
    osim_muscle: str,
    *,
    reference: SkeletonPose | None = None,
    roll_deg: float = 0.0,
) -> Attachment:
    """Register ``muscle`` onto ``osim_muscle``'s path at ``reference``
    (default: the model at its default coordinates)."""
    if osim_muscle not in model.muscles:
        raise MuscleBenchError(
            f"attach: expected a muscle of {model.path} among {list(model.muscles)}, got {osim_muscle!r}"
        )
    reference = reference if reference is not None else model.pose()
    path = reference.paths[osim_muscle]
    wf = build_wireframe(muscle, lat=8, long=max(3, min(8, len(muscle.planes))))
    start, end = path.points[0], path.points[-1]
    chord = end - start
    if not np.linalg.norm(chord) > 1e-9:
        raise MuscleBenchError(f"attach {muscle.name!r}: OpenSim muscle {osim_muscle!r} starts and ends at one point")
    scale = path.length_mm / wf.rest_length_mm
    line = (wf.insertion - wf.origin) / wf.rest_length_mm
    chord_dir = chord / np.linalg.norm(chord)
    smallest = rotation_between(line[None], chord_dir[None])[0]
    rotation = Rotation.from_rotvec(np.radians(roll_deg) * chord_dir).as_matrix() @ smallest
    translation = start - scale * rotation @ wf.origin
    return Attachment(
        library=muscle.name,
        muscle=osim_muscle,
        scale=float(scale),
        rotation=rotation,
        translation=translation,
        roll_deg=float(roll_deg),
        registered=transform_muscle(muscle, scale, rotation, translation),
        reference=reference,
    )


def attach_library(
    muscles: Sequence[PointsMuscle],
    model: SkeletonModel,
    mapping: Mapping[str, str] | None = None,
    *,
    reference_values: Mapping[str, float] | None = None,
    roll_deg: Mapping[str, float] | None = None,
) -> list[Attachment]:
    """Attach every mapped library muscle (:func:`resolve_map`) at the
    reference pose, in library order."""
    resolved = resolve_map([m.name for m in muscles], model, mapping)
    reference = model.pose(reference_values or {})
    rolls = dict(roll_deg or {})
    return [
        attach(m, model, resolved[m.name], reference=reference, roll_deg=rolls.get(m.name, 0.0))
        for m in muscles
        if m.name in resolved
    ]

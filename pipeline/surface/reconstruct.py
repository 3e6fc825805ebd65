"""The reconstruction chain: a muscle's mask stack to its four meshes.

Stages (thesis sections 2.2.6, 2.2.7 and 3.2): the cropped
binary volume (:mod:`pipeline.surface.volume`), the raw closed surface
(:mod:`pipeline.surface.extract`), the smoothed surface (:mod:`pipeline.surface.smoothing`),
and the high- and low-resolution reductions of the smoothed surface
(:mod:`pipeline.surface.decimation`). :func:`reconstruct` runs them, timing and
measuring each; :func:`write_reconstruction` stores the meshes and the label
volume in the study's ``meshes/`` folder; :func:`evaluate_mesh` measures a
mesh against a true surface.

Two presets: :meth:`ReconstructParams.thesis` runs every stage exactly as the
thesis did (marching cubes, the patch fit on every vertex within the radius,
Schroeder decimation); the default is the chain that measures best on the
phantom, in accuracy and time (``musclebench bench reconstruct``): the
shape-based surface (flying edges on each slice's blurred signed distance,
which morphs between slices instead of leaving the 4 mm ridges, the distance
interpolated in z by a cubic spline on sub-slices where the slices are six or
more pixels apart), 3D Slicer's
windowed-sinc smoothing, and one quadric collapse sequence replayed to the
high- and low-resolution sets within the same tolerances (99% of the
smoothed vertices within them).

The chain, its parameters and its all-or-nothing write stay in one module
(a little over 500 lines): the parameters recorded in each mesh are the
chain's own.
"""

from __future__ import annotations

import dataclasses
import os
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyvista as pv

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.io.atomic import temporary_path
from pipeline.io.lock import check_writable, commit_renames, study_lock
from pipeline.io.meshes import (
    EXPORT_FORMATS,
    export_format_names,
    export_mesh,
    write_label_nrrd,
    write_seg_nrrd,
    write_vtp,
)
from pipeline.surface.decimation import DecimationParams, decimate_mesh
from pipeline.surface.extract import SurfaceParams, extract_surface
from pipeline.surface.mesh import LARGE_MESH_TRIANGLES, mesh_topology, mesh_volume, surface_distances
from pipeline.surface.quadric import PREREDUCED_SEARCH_STEPS, QuadricSequence, prereduce
from pipeline.surface.smoothing import SmoothingParams, smooth_mesh
from pipeline.surface.volume import MuscleVolume, VolumeParams, crop_mask_stack

#: The meshes of a reconstruction, in the order they are made.
MESH_NAMES = ("raw", "smoothed", "high", "low")

Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class ReconstructParams:
    """Parameters of every stage of :func:`reconstruct`.

    Attributes
    ----------
    volume : VolumeParams
    surface : SurfaceParams
    smoothing : SmoothingParams
    high : DecimationParams
        The high-resolution set (the thesis: 0.1 mm).
    low : DecimationParams
        The low-resolution set (the thesis: 0.25 mm).
    """

    volume: VolumeParams = VolumeParams()
    surface: SurfaceParams = SurfaceParams()
    smoothing: SmoothingParams = SmoothingParams(method="sinc")
    high: DecimationParams = DecimationParams(method="quadric", tolerance_mm=0.1, coverage=0.99, settle=0.75)
    low: DecimationParams = DecimationParams(method="quadric", tolerance_mm=0.25, coverage=0.99, settle=0.75)

    def __post_init__(self) -> None:
        for name, kind in (
            ("volume", VolumeParams),
            ("surface", SurfaceParams),
            ("smoothing", SmoothingParams),
            ("high", DecimationParams),
            ("low", DecimationParams),
        ):
            if not isinstance(getattr(self, name), kind):
                raise MuscleBenchError(f"ReconstructParams.{name} must be a {kind.__name__}")

    @classmethod
    def thesis(cls) -> "ReconstructParams":
        """Every stage exactly as the thesis ran it."""
        return cls(
            surface=SurfaceParams(method="mc"),
            smoothing=SmoothingParams(method="thesis", patch_points=None),
            high=DecimationParams(method="schroeder", tolerance_mm=0.1, passes=3),
            low=DecimationParams(method="schroeder", tolerance_mm=0.25, passes=3),
        )

    @classmethod
    def from_options(
        cls,
        *,
        surface: str | None = None,
        smooth: str | None = None,
        decimate: str | None = None,
        tolerance_mm: float | None = None,
        interpolation: int | None = None,
    ) -> "ReconstructParams":
        """The default chain with the CLI's choices replaced.

        ``tolerance_mm`` replaces the low-resolution tolerance; the
        high-resolution one stays 0.1 mm unless that would exceed it.
        """
        p = cls()
        changes: dict = {}
        if surface is not None:
            changes["surface"] = dataclasses.replace(p.surface, method=surface)
        if smooth is not None:
            changes["smoothing"] = dataclasses.replace(p.smoothing, method=smooth)
        if interpolation is not None:
            changes["volume"] = dataclasses.replace(p.volume, interpolation=interpolation)
        high, low = p.high, p.low
        if decimate is not None:
            high = dataclasses.replace(high, method=decimate)
            low = dataclasses.replace(low, method=decimate)
        if tolerance_mm is not None:
            low = dataclasses.replace(low, tolerance_mm=tolerance_mm)
            high = dataclasses.replace(high, tolerance_mm=min(high.tolerance_mm, tolerance_mm))
        changes["high"], changes["low"] = high, low
        return dataclasses.replace(p, **changes)

    def to_dict(self) -> dict:
        """Every parameter, as plain JSON values."""
        return dataclasses.asdict(self)


@dataclass
class Stage:
    """What one stage did: its time, the mesh's size and volume, its report."""

    name: str
    seconds: float
    vertices: int
    triangles: int
    volume_mm3: float
    report: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass
class Reconstruction:
    """The result of :func:`reconstruct`.

    Attributes
    ----------
    volume : MuscleVolume
        The cropped binary volume the surface was built on.
    meshes : dict of str to pyvista.PolyData
        ``raw``, ``smoothed``, ``high`` and ``low``, in world mm.
    stages : list of Stage
    warnings : list of str
        Accepted problems: a muscle cut by the border of the images, surface
        pieces dropped.
    params : ReconstructParams
    """

    volume: MuscleVolume
    meshes: dict[str, pv.PolyData]
    stages: list[Stage]
    warnings: list[str]
    params: ReconstructParams

    def metadata(self, mesh_name: str, **extra) -> dict:
        """The field-data record of one mesh: the parameters and reports of
        every stage up to it."""
        chain = {
            "raw": ("volume", "surface"),
            "smoothed": ("volume", "surface", "smoothing"),
            "high": ("volume", "surface", "smoothing", "high"),
            "low": ("volume", "surface", "smoothing", "low"),
        }[mesh_name]
        params = self.params.to_dict()
        return {
            "mesh": mesh_name,
            "stages": [{**s.to_dict(), "params": params[s.name]} for s in self.stages if s.name in chain],
            "warnings": list(self.warnings),
            **extra,
        }


def _check_cancel(cancelled: Callable[[], bool] | None, stage: str) -> None:
    if cancelled is not None and cancelled():
        raise CancelledError(f"reconstruction cancelled before {stage}")


def _stage(name: str, seconds: float, mesh: pv.PolyData | None, volume_mm3: float, report: dict) -> Stage:
    return Stage(
        name=name,
        seconds=float(seconds),
        vertices=int(mesh.n_points) if mesh is not None else 0,
        triangles=int(mesh.n_cells) if mesh is not None else 0,
        volume_mm3=float(volume_mm3),
        report=report,
    )


def reconstruct(
    mask_stack: np.ndarray,
    affine: np.ndarray,
    params: ReconstructParams = ReconstructParams(),
    *,
    progress: Progress | None = None,
    cancelled: Callable[[], bool] | None = None,
    origin: tuple[int, int, int] = (0, 0, 0),
    full_shape: tuple[int, ...] | None = None,
) -> Reconstruction:
    """Build a muscle's raw, smoothed, high- and low-resolution meshes.

    Parameters
    ----------
    mask_stack : (K, H, W) array_like of bool
        The muscle's voxels on the study grid: from its outlines
        (:class:`pipeline.outline.masks.MaskSource`) or a phantom's truth.
    affine : (4, 4) array_like
        The study's affine, ``[col, row, k, 1]`` to world mm.
    params : ReconstructParams
        Every stage's parameters.
    progress : callable, optional
        ``progress(stage, fraction)``, fraction of the whole chain 0 to 1.
    cancelled : callable, optional
        Checked between stages and inside the long loops; when it returns
        True the chain stops with :class:`~pipeline.errors.CancelledError`.
    origin, full_shape : keyword-only
        Where ``mask_stack`` lies in the study's stack when it is only the box
        holding the muscle (:meth:`pipeline.outline.masks.MaskSource.muscle_box`),
        so a large study is never held whole (see
        :func:`pipeline.surface.volume.crop_mask_stack`).

    Returns
    -------
    Reconstruction

    Raises
    ------
    MuscleBenchError
        Bad masks (see :func:`pipeline.surface.volume.check_mask_stack`) or affine.
    CancelledError
    """
    if not isinstance(params, ReconstructParams):
        raise MuscleBenchError(f"params must be ReconstructParams, got {type(params).__name__}")
    report = progress if progress is not None else (lambda stage, fraction: None)
    weights = {
        "volume": (0.0, 0.05),
        "surface": (0.05, 0.15),
        "smoothing": (0.15, 0.6),
        "low": (0.6, 0.8),
        "high": (0.8, 1.0),
    }

    _check_cancel(cancelled, "volume")
    report("volume", 0.0)
    t = time.perf_counter()
    volume = crop_mask_stack(mask_stack, affine, params=params.volume, origin=origin, full_shape=full_shape)
    stages = [
        _stage(
            "volume",
            time.perf_counter() - t,
            None,
            np.count_nonzero(volume.mask) * volume.voxel_volume_mm3,
            {"shape": list(volume.mask.shape), "offset": list(volume.offset), "voxel_mm": volume.voxel_mm.tolist()},
        )
    ]
    warnings = list(volume.warnings)

    _check_cancel(cancelled, "surface")
    report("surface", weights["surface"][0])
    t = time.perf_counter()
    surface = extract_surface(volume, params=params.surface)
    raw = surface.mesh
    topology = mesh_topology(raw, components=surface.components)
    if surface.dropped:
        total = sum(abs(d["volume_mm3"]) for d in surface.dropped)
        warnings.append(
            f"the surface had {len(surface.dropped) + 1} separate pieces: kept the largest, dropped "
            f"{len(surface.dropped)} ({total:.1f} mm^3 in all; see the surface stage's report)"
        )
    if not topology["closed"]:
        warnings.append(f"the raw surface has {topology['boundary_edges']} open edges ({params.surface.method})")
    stages.append(
        _stage(
            "surface",
            time.perf_counter() - t,
            raw,
            surface.volume_mm3,
            {"topology": topology, "dropped": surface.dropped},
        )
    )

    _check_cancel(cancelled, "smoothing")
    lo, hi = weights["smoothing"]
    report("smoothing", lo)
    t = time.perf_counter()
    smoothed = smooth_mesh(
        raw,
        params=params.smoothing,
        progress=lambda f: report("smoothing", lo + (hi - lo) * f),
        cancelled=cancelled,
        volume_mm3=surface.volume_mm3,
    )
    v_raw, v_smooth = surface.volume_mm3, smoothed.volume_mm3
    stages.append(
        _stage(
            "smoothing",
            time.perf_counter() - t,
            smoothed.mesh,
            v_smooth,
            {"passes": smoothed.passes, "volume_change_pct": 100.0 * (v_smooth - v_raw) / v_raw},
        )
    )

    meshes = {"raw": raw, "smoothed": smoothed.mesh}
    reduced_stages = {}
    n_quadric = sum(getattr(params, name).method == "quadric" for name in ("low", "high"))
    base, pre_error, shared_seconds, pre_report = smoothed.mesh, 0.0, 0.0, {}
    if n_quadric and smoothed.mesh.n_cells > LARGE_MESH_TRIANGLES:
        t = time.perf_counter()
        candidate, distance = prereduce(smoothed.mesh)
        shared_seconds += time.perf_counter() - t
        # worth it only while the tolerances keep most of their room
        if distance <= 0.5 * min(getattr(params, name).tolerance_mm for name in ("low", "high")):
            base, pre_error = candidate, distance
            pre_report = {"prereduced": {"triangles": int(base.n_cells), "distance_mm": distance}}
    sequence = None
    if n_quadric:
        t = time.perf_counter()
        sequence = QuadricSequence(base, floor=max(8, int(0.002 * smoothed.mesh.n_cells)), replay=base is smoothed.mesh)
        shared_seconds += time.perf_counter() - t
    v_smooth_mm3 = v_smooth
    v_base = v_smooth if base is smoothed.mesh else mesh_volume(base)
    # low first: its count predicts where the high set's search starts, and
    # (pre-reduced) its trials are points of the high set's distance curve
    start, prior = None, None
    for name in ("low", "high"):
        _check_cancel(cancelled, name)
        report(name, weights[name][0])
        level = getattr(params, name)
        source = base if level.method == "quadric" else smoothed.mesh
        if source is not smoothed.mesh:
            level = dataclasses.replace(
                level,
                tolerance_mm=level.tolerance_mm - pre_error,
                search_steps=min(level.search_steps, PREREDUCED_SEARCH_STEPS),
            )
        t = time.perf_counter()
        reduced = decimate_mesh(
            source,
            params=level,
            sequence=sequence,
            start_triangles=start,
            prior=prior,
            cancelled=cancelled,
            input_volume_mm3=v_smooth if source is smoothed.mesh else v_base,
        )
        seconds = time.perf_counter() - t
        volume_mm3 = mesh_volume(reduced.mesh)
        result = dict(reduced.report)
        if level.method == "quadric":
            # the shared collapse sequence (and pre-reduction) is charged to the sets equally
            seconds += shared_seconds / n_quadric
            # the ratio of the tolerances the searches are held to (less the
            # pre-reduction's distance), the count's ratio if distance ~ 1/count
            held = [getattr(params, n).tolerance_mm - pre_error for n in ("low", "high")]
            start = int(reduced.mesh.n_cells * held[0] / held[1])
            # On a pre-reduced mesh (150 000 triangles, a smooth curve of
            # distance against count, every trial a fresh collapse run) the
            # low set's trials give the slope for the high set's second
            # trial; on the phantom's small meshes the distance is a step
            # function of the count and that chord misleads (measured:
            # triceps medial 4 trials instead of 2), so there the slope is 1.
            pre_reduced = source is not smoothed.mesh and params.high.method == "quadric"
            prior = reduced.report["search"] if pre_reduced else None
        if source is not smoothed.mesh:
            # against the smoothed mesh; the distances are bounds (triangle inequality)
            result.update(
                size_pct=100.0 * reduced.mesh.n_cells / smoothed.mesh.n_cells,
                volume_change_pct=100.0 * (volume_mm3 - v_smooth_mm3) / v_smooth_mm3,
                hausdorff_mm=result["hausdorff_mm"] + pre_error,
                distance_mm=result["distance_mm"] + pre_error,
                **pre_report,
            )
        meshes[name] = reduced.mesh
        reduced_stages[name] = _stage(
            name, seconds, reduced.mesh, volume_mm3, {**result, "topology": mesh_topology(reduced.mesh)}
        )
    stages += [reduced_stages["high"], reduced_stages["low"]]
    report("high", 1.0)
    return Reconstruction(volume=volume, meshes=meshes, stages=stages, warnings=warnings, params=params)


def mesh_paths(meshes_dir: str | Path, muscle: str) -> dict[str, Path]:
    """Where :func:`write_reconstruction` puts each file of ``muscle``."""
    folder = Path(meshes_dir)
    paths = {name: folder / f"{muscle}_{name}.vtp" for name in MESH_NAMES}
    paths["segmentation"] = folder / f"{muscle}.seg.nrrd"
    paths["labels"] = folder / f"{muscle}.nrrd"
    return paths


def write_reconstruction(
    study,
    muscle: str,
    rec: Reconstruction,
    *,
    export: tuple[str, ...] = (),
    cancelled: Callable[[], bool] | None = None,
) -> dict[str, Path]:
    """Store a reconstruction in ``study.meshes_dir``, all or nothing.

    Writes ``<muscle>_raw.vtp``, ``_smoothed``, ``_high`` and ``_low`` (each
    with the parameters and reports of its stages in the field data), the
    label volume as ``<muscle>.seg.nrrd`` and ``<muscle>.nrrd``, and the low
    mesh in every ``export`` format (``"stl"``, ``"ply"``, ``"obj"``). Under
    the study's write lock, every file goes to a temporary name first; only
    when all are written are they renamed into place as one set behind a
    journal (:func:`pipeline.io.lock.commit_renames`), so a crash at any
    moment leaves the old set or the new one once the study is opened again;
    on any error or cancel the temporaries are removed.

    Returns
    -------
    dict of str to Path
        ``raw``, ``smoothed``, ``high``, ``low``, ``segmentation``,
        ``labels`` and one entry per export format.
    """
    if not muscle or any(c in muscle for c in "/\\\0") or muscle.strip() != muscle:
        raise MuscleBenchError(f"muscle name {muscle!r} cannot name a file")
    formats = tuple(f".{f.lower().lstrip('.')}" for f in export)
    bad = [f for f in formats if f not in EXPORT_FORMATS]
    if bad:
        raise MuscleBenchError(f"export formats must be among {', '.join(export_format_names())}, got {', '.join(bad)}")
    missing = [n for n in MESH_NAMES if n not in rec.meshes]
    if missing:
        raise MuscleBenchError(f"reconstruction lacks the {', '.join(missing)} mesh")
    folder = Path(study.meshes_dir)
    targets = mesh_paths(folder, muscle)
    for f in formats:
        targets[f[1:]] = folder / f"{muscle}_low{f}"
    staged: list[tuple[Path, Path]] = []
    check_writable(study)
    with study_lock(study.root):
        _stage_files(rec, muscle, targets, formats, staged, cancelled, uuid.uuid4().hex)
        commit_renames(folder, staged)
    return targets


def _stage_files(rec, muscle, targets, formats, staged, cancelled, set_id: str) -> None:
    """Write every file of the set to a temporary name, listed in ``staged``;
    on any error or cancel the temporaries are removed. Each mesh's metadata
    carries ``set_id``, the same for the meshes of one reconstruction."""
    try:
        for name in MESH_NAMES:
            _check_cancel(cancelled, f"writing {name}")
            tmp = temporary_path(targets[name])
            staged.append((tmp, targets[name]))
            write_vtp(tmp, rec.meshes[name], rec.metadata(name, muscle=muscle, set=set_id))
        _check_cancel(cancelled, "writing the label volume")
        mask = rec.volume.mask
        tmp = _temporary_named(targets["segmentation"], ".seg.nrrd")
        staged.append((tmp, targets["segmentation"]))
        write_seg_nrrd(tmp, mask, rec.volume.affine, name=muscle)
        tmp = temporary_path(targets["labels"])
        staged.append((tmp, targets["labels"]))
        write_label_nrrd(tmp, mask, rec.volume.affine)
        for f in formats:
            tmp = temporary_path(targets[f[1:]])
            staged.append((tmp, targets[f[1:]]))
            export_mesh(rec.meshes["low"], tmp)
        _check_cancel(cancelled, "renaming the files into place")
    except BaseException:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
        raise


def _temporary_named(path: Path, suffix: str) -> Path:
    tmp = temporary_path(path)
    named = tmp.with_name(tmp.name[: -len(tmp.suffix)] + suffix) if tmp.suffix else tmp.with_name(tmp.name + suffix)
    os.replace(tmp, named)
    return named


def evaluate_mesh(
    mesh: pv.PolyData, true_surface: pv.PolyData, *, true_volume_mm3: float | None = None, samples: int = 40_000
) -> dict:
    """Distances and volume error of a mesh against the true surface.

    Both surfaces are sampled uniformly by area (plus their vertices) and
    every sample's exact distance to the other surface is computed
    (:class:`pipeline.surface.extract.SurfaceDistance`).

    Parameters
    ----------
    mesh : pyvista.PolyData
        Closed triangle mesh in mm.
    true_surface : pyvista.PolyData
        The exact closed surface (e.g. :meth:`PhantomMuscle.surface`).
    true_volume_mm3 : float, optional
        The exact volume, when known analytically (default: the volume the
        true surface encloses, whatever its orientation).
    samples : int
        Area samples on each surface.

    Returns
    -------
    dict
        ``mean_distance_mm`` (symmetric: the mean over both directions),
        ``hausdorff_mm`` (the largest distance either way) and
        ``volume_error_pct`` (signed, against the true volume).
    """
    true_mesh = true_surface.triangulate()
    test_mesh = mesh.triangulate()
    to_true, to_mesh = surface_distances(test_mesh, true_mesh, samples=samples)
    v_true = abs(mesh_volume(true_mesh)) if true_volume_mm3 is None else float(true_volume_mm3)
    if not v_true > 0:
        raise MuscleBenchError(f"the true volume must be positive, got {v_true} mm^3 (is the true surface open?)")
    return {
        "mean_distance_mm": float(0.5 * (to_true.mean() + to_mesh.mean())),
        "hausdorff_mm": float(max(to_true.max(), to_mesh.max())),
        "volume_error_pct": float(100.0 * (mesh_volume(test_mesh) - v_true) / v_true),
    }

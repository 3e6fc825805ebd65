"""Every muscle of a study through the stages, as Dask tasks.

:func:`run_muscle` runs the steps for one muscle and never raises for bad
input: a failure comes back as that muscle's result, named with its message,
so one muscle never stops the others. It reads the study from its folder and
writes only that muscle's files (``meshes/<muscle>_*``,
``points/<muscle>.points``), each atomically, so workers on one machine or on
a cluster that sees the folder never write the same file.

:func:`run_batch` submits one task per muscle to a ``dask.distributed``
cluster: a local cluster of processes (one thread each) by default, or an
existing scheduler by address, and reports each muscle as it finishes.
"""

from __future__ import annotations

import logging
import os
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.errors import CancelledError, MuscleBenchError

#: The steps a batch can run, in the order they run.
STEPS = ("reconstruct", "slice", "evaluate")

#: Planes per muscle of the slice step.
DEFAULT_PLANES = 12


def check_steps(steps: Sequence[str]) -> tuple[str, ...]:
    """``steps`` in run order; unknown names raise, naming them."""
    steps = tuple(s.strip() for s in steps if s.strip())
    bad = [s for s in steps if s not in STEPS]
    if bad or not steps:
        raise MuscleBenchError(f"steps must be among {', '.join(STEPS)}, got {', '.join(bad) or 'none'}")
    return tuple(s for s in STEPS if s in steps)


def _reconstruct(study, muscle: str, params) -> dict:
    from pipeline.io.outlines import load_outlines
    from pipeline.outline.masks import OUTLINES, MaskSource
    from pipeline.surface.reconstruct import reconstruct, write_reconstruction

    if not load_outlines(study, muscle).slices:
        raise MuscleBenchError(f"{muscle}: no outlines to reconstruct from")
    rec = reconstruct(MaskSource(study, muscle, OUTLINES).muscle_masks(), study.affine, params)
    paths = write_reconstruction(study, muscle, rec)
    low = rec.stages[-1]
    return {
        "volume_mm3": float(low.volume_mm3),
        "vertices": int(low.vertices),
        "triangles": int(low.triangles),
        "seconds": float(sum(s.seconds for s in rec.stages)),
        "warnings": list(rec.warnings),
        "files": {k: str(v) for k, v in paths.items()},
    }


def _low_mesh(study, muscle: str):
    from pipeline.io.meshes import read_vtp
    from pipeline.surface.reconstruct import mesh_paths

    path = mesh_paths(study.meshes_dir, muscle)["low"]
    if not path.is_file():
        raise MuscleBenchError(f"{muscle}: no low mesh at {path} (run the reconstruct step first)")
    return read_vtp(path)[0]


def _slice(study, muscle: str, planes: int) -> dict:
    from pipeline.io.points import write_points
    from pipeline.outline.masks import OUTLINES, MaskSource
    from pipeline.slicing.auto import auto_slice
    from pipeline.slicing.tendon import tendon_fractions

    result = auto_slice(_low_mesh(study, muscle), planes)
    masks = MaskSource(study, muscle, OUTLINES)
    tendon = tendon_fractions(result.slices, masks.tendon_masks(), masks.muscle_masks(), study.affine)
    out = write_points(study.points_dir / f"{muscle}.points", result.to_muscle(muscle, tendon))
    points = result.to_muscle(muscle, tendon)
    return {
        "file": str(out),
        "planes": len(result.slices),
        "length_mm": float(points.length_mm),
        "areas_mm2": [float(s.area_mm2) for s in result.slices],
        "converged": bool(result.converged),
    }


def _evaluate(study, muscle: str) -> dict:
    """Against the phantom's truth when there is one, else the low mesh against the outlined voxels."""
    from pipeline.io.truth import has_truth
    from pipeline.outline.masks import OUTLINES, MaskSource
    from pipeline.surface.mesh import mesh_volume

    low = _low_mesh(study, muscle)
    if study.synthetic and has_truth(study):
        from pipeline.phantom.evaluate import evaluate_muscle
        from pipeline.phantom.truth import load_truth
        from pipeline.surface.reconstruct import evaluate_mesh

        truth = load_truth(study)
        entry = evaluate_muscle(study, muscle, truth)
        entry.pop("slices", None)
        return {
            "against": "phantom truth",
            "outlines": entry,
            "mesh": evaluate_mesh(low, truth.muscle(muscle).surface()),
        }
    voxels = int(np.count_nonzero(MaskSource(study, muscle, OUTLINES).muscle_masks()))
    voxel_mm3 = study.pixel_mm**2 * study.slice_spacing_mm
    outlined = voxels * voxel_mm3
    volume = abs(float(mesh_volume(low.triangulate())))
    return {
        "against": "outlined voxels",
        "outlined_volume_mm3": outlined,
        "mesh_volume_mm3": volume,
        "volume_error_pct": 100.0 * (volume - outlined) / outlined if outlined else None,
    }


def run_muscle(
    study_root: str | Path,
    muscle: str,
    steps: Sequence[str] = ("reconstruct",),
    *,
    params=None,
    planes: int = DEFAULT_PLANES,
) -> dict:
    """Run ``steps`` for one muscle of the study at ``study_root``; the result, or the failure, as a dict.

    Returns
    -------
    dict
        ``muscle``, ``ok``, ``seconds``, ``steps`` (each step's figures) and,
        when a step failed, ``error`` (the message), ``failed_step`` and
        ``kind``: ``"bad input"`` for a :class:`~pipeline.errors.MuscleBenchError`,
        ``"bug"`` (with ``traceback``) for anything else.
    """
    from pipeline.io.study import Study
    from pipeline.surface.reconstruct import ReconstructParams

    start = time.perf_counter()
    result: dict = {"muscle": muscle, "ok": True, "steps": {}, "worker_pid": os.getpid()}
    step = "load"
    try:
        study = Study.load(study_root)
        for step in check_steps(steps):
            if step == "reconstruct":
                result["steps"][step] = _reconstruct(study, muscle, params or ReconstructParams())
            elif step == "slice":
                result["steps"][step] = _slice(study, muscle, planes)
            else:
                result["steps"][step] = _evaluate(study, muscle)
    except MuscleBenchError as exc:
        result.update(ok=False, failed_step=step, kind="bad input", error=str(exc))
    except Exception as exc:  # a bug in one muscle must not stop the others; it is reported with its traceback
        result.update(
            ok=False,
            failed_step=step,
            kind="bug",
            error=f"{type(exc).__name__}: {exc}",
            traceback=traceback.format_exc(),
        )
    result["seconds"] = time.perf_counter() - start
    return result


@dataclass
class BatchResult:
    """Per-muscle results of a batch, in the order asked, and how it ran."""

    results: list = field(default_factory=list)
    scheduler: str = ""
    workers: int = 0
    seconds: float = 0.0
    startup_seconds: float = 0.0

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.results if not r["ok"]]

    def to_dict(self) -> dict:
        return {
            "scheduler": self.scheduler,
            "workers": self.workers,
            "seconds": self.seconds,
            "startup_seconds": self.startup_seconds,
            "ok": len(self.results) - len(self.failed),
            "failed": [{"muscle": r["muscle"], "step": r["failed_step"], "error": r["error"]} for r in self.failed],
            "muscles": self.results,
        }


def batch_muscles(study, muscles: Sequence[str] | None = None) -> list[str]:
    """The muscles to run: those asked (each once, each with its own files), or every outlined one."""
    from pipeline.io.outlines import check_muscle_name, list_outlined_muscles

    names = list(muscles) if muscles else list_outlined_muscles(study)
    if not names:
        raise MuscleBenchError(f"{study.root}: no outlined muscles to run")
    seen: dict[str, str] = {}
    for name in names:
        check_muscle_name(name)
        key = name.casefold()
        if key in seen:
            raise MuscleBenchError(
                f"muscle {name!r} is asked twice (as {seen[key]!r}); two tasks would write its files"
            )
        seen[key] = name
    return names


#: ``progress(done, total, result, running)``: ``result`` is the muscle just
#: finished (None while polling), ``running`` the muscles on a worker now.
BatchProgress = Callable[[int, int, dict | None, list], None]


def run_batch(
    study_root: str | Path,
    muscles: Sequence[str] | None = None,
    *,
    steps: Sequence[str] = ("reconstruct",),
    scheduler: str | None = None,
    workers: int | None = None,
    params=None,
    planes: int = DEFAULT_PLANES,
    progress: BatchProgress | None = None,
    cancelled: Callable[[], bool] | None = None,
    poll_seconds: float = 0.2,
) -> BatchResult:
    """Run ``steps`` for every muscle as one Dask task each.

    Parameters
    ----------
    study_root : str or Path
        The study folder; the workers must see it at this path.
    muscles : sequence of str, optional
        Default: every outlined muscle.
    steps : sequence of str
        Among :data:`STEPS`.
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``); default a new
        local cluster of ``workers`` processes with one thread each.
    workers : int, optional
        Processes of the local cluster (default: the machine's cores, at
        most one per muscle).
    progress : callable, optional
        See :data:`BatchProgress`.
    cancelled : callable, optional
        Polled while waiting; True cancels the tasks not yet finished and
        raises :class:`~pipeline.errors.CancelledError` (a muscle being
        written finishes its files or leaves none: every write is atomic).
    """
    import dask
    from distributed import Client, LocalCluster, wait

    from pipeline.io.study import Study

    study_root = str(Path(study_root).resolve())
    names = batch_muscles(Study.load(study_root), muscles)
    steps = check_steps(steps)
    if workers is not None and workers < 1:
        raise MuscleBenchError(f"workers must be at least 1, got {workers}")
    start = time.perf_counter()
    cluster = None
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout=10)
            except OSError as exc:
                raise MuscleBenchError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        else:
            n = workers or min(os.cpu_count() or 1, len(names))
            with dask.config.set({"distributed.nanny.pre-spawn-environ": worker_environment(n)}):
                cluster = LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
            client = Client(cluster)
        with client:
            n_workers = len(client.scheduler_info()["workers"])
            client.run(_warm_up)
            started = time.perf_counter() - start
            futures = {
                client.submit(run_muscle, study_root, name, steps, params=params, planes=planes, pure=False): name
                for name in names
            }
            by_name: dict[str, dict] = {}
            pending = set(futures)
            while pending:
                if cancelled is not None and cancelled():
                    client.cancel(list(pending))
                    raise CancelledError("batch cancelled")
                try:
                    done, pending = wait(pending, timeout=poll_seconds, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                running = _running(client, futures) if progress is not None else []
                for fut in done:
                    name = futures[fut]
                    by_name[name] = _future_result(fut, name)
                    if progress is not None:
                        progress(len(by_name), len(names), by_name[name], running)
                if not done and progress is not None:
                    progress(len(by_name), len(names), None, running)
            address = client.scheduler.address
    finally:
        if cluster is not None:
            cluster.close()
    return BatchResult([by_name[n] for n in names], address, n_workers, time.perf_counter() - start, started)


def _warm_up() -> None:
    """Import the stages in a worker before its first task (part of the start-up, not of a muscle)."""
    import pipeline.slicing.planes  # noqa: F401
    import pipeline.surface.reconstruct  # noqa: F401


def worker_environment(n_workers: int) -> dict:
    """Environment of the local cluster's worker processes: the cores shared out among them.

    Dask's default also sets ``MALLOC_TRIM_THRESHOLD_`` low, which hands
    freed memory back to the system at once; the reconstruction allocates
    and frees large arrays all the time and runs about half as fast with it,
    so it is left out.
    """
    threads = str(max(1, (os.cpu_count() or 1) // max(1, n_workers)))
    return {"OMP_NUM_THREADS": threads, "MKL_NUM_THREADS": threads, "OPENBLAS_NUM_THREADS": threads}


def _future_result(fut, name: str) -> dict:
    try:
        return fut.result()
    except Exception as exc:  # a worker that died (KilledWorker, memory) fails its muscle only
        return {
            "muscle": name,
            "ok": False,
            "steps": {},
            "failed_step": "worker",
            "kind": "worker",
            "error": f"{type(exc).__name__}: {exc}",
            "seconds": 0.0,
        }


def _running(client, futures: dict) -> list[str]:
    try:
        processing = client.processing()
    except Exception:  # the scheduler is busy or gone; progress is best effort
        return []
    keys = {k for ks in processing.values() for k in ks}
    return [name for fut, name in futures.items() if fut.key in keys]


def run_serial(
    study_root: str | Path,
    muscles: Sequence[str] | None = None,
    *,
    steps: Sequence[str] = ("reconstruct",),
    params=None,
    planes: int = DEFAULT_PLANES,
) -> BatchResult:
    """The same tasks one after another in this process (the baseline of ``bench batch``)."""
    from pipeline.io.study import Study

    names = batch_muscles(Study.load(study_root), muscles)
    start = time.perf_counter()
    results = [run_muscle(study_root, n, check_steps(steps), params=params, planes=planes) for n in names]
    return BatchResult(results, "serial", 1, time.perf_counter() - start)

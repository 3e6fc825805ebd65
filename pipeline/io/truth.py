"""A phantom study's truth files: its label images and the description of its muscles.

They live in the study's ``truth/`` folder:

``labels.npz``
    ``labels`` (K, H, W) uint8, 0 = not muscle, muscle *i* has its ``label``;
    ``tendon`` (K, H, W) bool, the tendon part of any muscle; ``tissue``
    (K, H, W) uint8, the tissue of every pixel (codes in :data:`TISSUES`).
``muscles.json``
    The muscles (name, label, colour, first and last slice, seed pixel, the
    muscles each touches, volume, tendinous ends) and the analytic anatomy
    the phantom rebuilds its shapes from (:mod:`pipeline.phantom.truth`).

Reading them needs no phantom code, so any stage may compare against the truth.
"""

from __future__ import annotations

import io
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.atomic import atomic_write_bytes, atomic_write_json
from pipeline.io.study import Study
from pipeline.io.validate import load_json, load_npz_arrays

TRUTH_FORMAT = "musclebench-phantom-truth"
TRUTH_VERSION = 1
TRUTH_FOLDER = "truth"
LABELS_FILE = "labels.npz"
MUSCLES_FILE = "muscles.json"

#: Tissue codes of the ``tissue`` images.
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


@dataclass(frozen=True)
class TruthFiles:
    """The contents of a phantom's truth files.

    Attributes
    ----------
    labels, tendon, tissue : (K, H, W) ndarray
        The label, tendon and tissue images.
    description : dict
        ``muscles.json`` as read.
    path : Path
        The ``muscles.json`` file, for messages.
    """

    labels: np.ndarray
    tendon: np.ndarray
    tissue: np.ndarray
    description: dict = field(repr=False)
    path: Path

    @property
    def muscle_names(self) -> list[str]:
        return [str(e["name"]) for e in self.description["muscles"]]

    def label_of(self, muscle: str) -> int:
        """The label value of ``muscle`` in :attr:`labels`."""
        for e in self.description["muscles"]:
            if e["name"] == muscle:
                return int(e["label"])
        raise MuscleBenchError(f"no muscle {muscle!r} in the phantom (it has {', '.join(self.muscle_names)})")


def has_truth(study: Study) -> bool:
    """Whether ``study`` holds a phantom's truth files."""
    return (Path(study.root) / TRUTH_FOLDER / MUSCLES_FILE).is_file()


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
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


def write_truth(study: Study, *, labels: np.ndarray, tendon: np.ndarray, tissue: np.ndarray, description: dict) -> None:
    """Write the truth files atomically; ``description`` gets the format and version keys."""
    folder = study.truth_dir
    atomic_write_bytes(folder / LABELS_FILE, npz_bytes({"labels": labels, "tendon": tendon, "tissue": tissue}))
    atomic_write_json(folder / MUSCLES_FILE, {"format": TRUTH_FORMAT, "version": TRUTH_VERSION, **description})


def read_truth(study: Study) -> TruthFiles:
    """Read the truth files of a phantom ``study``.

    Raises
    ------
    FormatError
        When the study has no truth (it is not a phantom), or a file is
        damaged, lacks its muscles or holds images of the wrong shape.
    """
    folder = Path(study.root) / TRUTH_FOLDER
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
    muscles = obj.get("muscles")
    if not isinstance(muscles, list) or not all(isinstance(e, dict) and "name" in e and "label" in e for e in muscles):
        raise FormatError(path, None, "expected a list of muscles, each with a name and a label")
    labels_path = folder / LABELS_FILE
    arrays = load_npz_arrays(
        labels_path,
        ("labels", "tendon", "tissue"),
        shape=(study.n_slices, *study.shape),
        dtypes={"labels": ("uint8",), "tendon": ("bool", "uint8"), "tissue": ("uint8",)},
    )
    labels, tendon, tissue = arrays["labels"], arrays["tendon"].astype(bool), arrays["tissue"]
    return TruthFiles(labels=labels, tendon=tendon, tissue=tissue, description=obj, path=path)

"""The muscle and tendon materials (thesis Table 4.1) and their mix by
tendon value, which colours a posed muscle slice by slice."""

from __future__ import annotations

from functools import lru_cache

import numpy as np


@lru_cache(maxsize=1)
def load_materials() -> dict[str, dict[str, np.ndarray]]:
    """The muscle and tendon materials of thesis Table 4.1 (``resources/materials.json``).

    Returns
    -------
    dict
        ``{"muscle": {...}, "tendon": {...}}``, each with ``ambient``,
        ``diffuse``, ``specular`` ((3,) ndarrays, 0 to 1) and ``shininess``.
    """
    from resources import read_json

    raw = read_json("materials.json")
    return {
        kind: {key: np.asarray(raw[kind][key], float) for key in ("ambient", "diffuse", "specular", "shininess")}
        for kind in ("muscle", "tendon")
    }


def mix_materials(tendon: np.ndarray) -> dict[str, np.ndarray]:
    """Linear mix of the muscle and tendon materials by tendon value.

    Parameters
    ----------
    tendon : (...,) ndarray
        Tendon values, 0 (muscle) to 1 (tendon).

    Returns
    -------
    dict
        ``ambient``, ``diffuse``, ``specular`` of shape (..., 3) and
        ``shininess`` of shape (...,).
    """
    t = np.asarray(tendon, float)
    m = load_materials()
    out = {
        key: (1.0 - t)[..., None] * m["muscle"][key] + t[..., None] * m["tendon"][key]
        for key in ("ambient", "diffuse", "specular")
    }
    out["shininess"] = (1.0 - t) * float(m["muscle"]["shininess"]) + t * float(m["tendon"]["shininess"])
    return out

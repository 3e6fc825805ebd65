"""The synthetic phantom study: a transverse stack through an upper arm with its ground truth.

The phantom stands in for a Visible Human stack on a machine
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

The modules: the shapes (:mod:`~pipeline.phantom.shapes`), the anatomy and
its implicit functions (:mod:`~pipeline.phantom.anatomy`), the slices' labels
and colours (:mod:`~pipeline.phantom.paint`) and the truth
(:mod:`~pipeline.phantom.truth`, files in :mod:`pipeline.io.truth`); this one
makes the study.

The recipe (names, sizes, colours) is ``resources/phantom_recipe.json``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.io.study import Study
from pipeline.phantom.anatomy import build_anatomy, load_recipe
from pipeline.phantom.paint import paint_slice, rasterize_slice
from pipeline.phantom.truth import PhantomTruth, write_phantom_truth

MIN_SLICES, MAX_SLICES = 4, 400
MIN_SIZE, MAX_SIZE = 64, 2048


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
    write_phantom_truth(study, anatomy, labels, tendon, tissue, seed=params.seed)
    return study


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

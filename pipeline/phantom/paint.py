"""Rasterising the phantom's truth on a slice and painting the slice's colour photograph."""

from __future__ import annotations

import cv2
import numpy as np
from scipy import ndimage

from pipeline.io.truth import TISSUES
from pipeline.phantom.anatomy import Anatomy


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
    put("cortex", col("cortex") + _unit_noise(rng, cshape, 0.8)[..., None] * np.array([9, 9, 7], np.float32))
    put("marrow", col("marrow") + _unit_noise(rng, cshape, 1.5 * mm)[..., None] * np.array([18, 12, 9], np.float32))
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
        pale = col("tendon") + _unit_noise(rng, cshape, 1.0)[..., None] * np.array([9, 9, 9], np.float32)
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

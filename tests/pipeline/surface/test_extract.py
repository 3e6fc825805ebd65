"""Surfaces of voxelised analytic shapes: closed, outward, the right volume and place."""

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.surface.extract import SurfaceParams, extract_surface
from pipeline.surface.mesh import mesh_topology, mesh_volume
from pipeline.surface.volume import crop_mask_stack


def sphere_stack(radius_mm, voxel_mm, centre=(12.0, 12.0, 12.0), n=50):
    idx = np.arange(n) * voxel_mm
    z, y, x = np.meshgrid(idx, idx, idx, indexing="ij")
    mask = (x - centre[0]) ** 2 + (y - centre[1]) ** 2 + (z - centre[2]) ** 2 <= radius_mm**2
    return mask, np.diag([voxel_mm, voxel_mm, voxel_mm, 1.0])


@pytest.mark.parametrize("method", ["shape-based", "mc", "flying-edges", "discrete-flying-edges", "surface-nets"])
def test_sphere_is_closed_outward_and_on_the_true_surface(method):
    mask, affine = sphere_stack(8.0, 0.5)
    result = extract_surface(crop_mask_stack(mask, affine), params=SurfaceParams(method=method))
    mesh = result.mesh
    topo = mesh_topology(mesh, thorough=True)
    assert topo["closed"] and topo["manifold"] and topo["genus"] == 0 and topo["components"] == 1
    true_volume = 4.0 / 3.0 * np.pi * 8.0**3
    # surface nets' own smoothing shrinks the surface a little
    assert mesh_volume(mesh) == pytest.approx(true_volume, rel=0.05 if method == "surface-nets" else 0.03)
    radial = np.linalg.norm(mesh.points - 12.0, axis=1) - 8.0
    assert np.sqrt(np.mean(radial**2)) < 0.25  # half a voxel
    assert result.dropped == []


def test_flipped_anisotropic_grid_gives_positive_volume_and_world_positions():
    px, spacing, z0 = 0.66, 4.0, 100.0
    k = np.arange(16)
    rows, cols = np.mgrid[0:80, 0:80]
    z = z0 - k * spacing
    # capsule: radius 12 mm, axis along z from z = 50 to z = 70
    dz = np.clip(np.abs(z - 60.0) - 10.0, 0, None)[:, None, None]
    mask = ((cols * px - 26.0) ** 2 + (rows * px - 26.0) ** 2)[None] + dz**2 <= 144.0
    affine = np.array([[px, 0, 0, 0], [0, px, 0, 0], [0, 0, -spacing, z0], [0, 0, 0, 1]])
    mc = extract_surface(crop_mask_stack(mask, affine), params=SurfaceParams(method="mc")).mesh
    fe = extract_surface(crop_mask_stack(mask, affine), params=SurfaceParams(method="flying-edges")).mesh
    assert mc.n_points == fe.n_points
    assert mesh_volume(mc) == pytest.approx(mesh_volume(fe), rel=1e-9)
    assert mesh_volume(fe) > 0
    # the caps lie half a slice beyond the outermost outlined slices (z = 72.0 -> cap at 70+ ... )
    outlined = z[mask.reshape(16, -1).any(axis=1)]
    assert fe.points[:, 2].max() == pytest.approx(outlined.max() + spacing / 2)
    assert fe.points[:, 2].min() == pytest.approx(outlined.min() - spacing / 2)
    assert fe.bounds[0] == pytest.approx(26.0 - 12.0, abs=px)


def test_shape_based_surface_morphs_between_slices_and_domes_the_caps():
    # a cone along z, 4 mm slices: the binary surface steps half-way between
    # slices, the shape-based one follows the cone
    px, spacing = 0.5, 4.0
    rows, cols = np.mgrid[0:90, 0:90]
    z = 40.0 - np.arange(12) * spacing  # 40 ... -4
    radius = np.where((z > 0) & (z <= 36), 4.0 + 0.5 * z, 0.0)[:, None, None]
    mask = ((cols * px - 22.0) ** 2 + (rows * px - 22.0) ** 2)[None] < radius**2
    affine = np.array([[px, 0, 0, 0], [0, px, 0, 0], [0, 0, -spacing, 40.0], [0, 0, 0, 1]])
    volume = crop_mask_stack(mask, affine)
    meshes = {m: extract_surface(volume, params=SurfaceParams(method=m)).mesh for m in ("shape-based", "flying-edges")}

    def radial_error(mesh):
        p = mesh.points[(mesh.points[:, 2] > 6) & (mesh.points[:, 2] < 34)]
        return np.abs(np.hypot(p[:, 0] - 22.0, p[:, 1] - 22.0) - (4.0 + 0.5 * p[:, 2]))

    shape, binary = radial_error(meshes["shape-based"]), radial_error(meshes["flying-edges"])
    assert binary.mean() > 0.3  # the steps: +-1 mm of radius between slices
    assert shape.mean() < 0.15 and shape.mean() < 0.25 * binary.mean()
    # the caps: flat half a spacing out for binary; a dome reaching 2/3 of a spacing for shape-based
    assert meshes["flying-edges"].points[:, 2].max() == pytest.approx(36.0 + 2.0)
    top = meshes["shape-based"].points[:, 2].max()
    assert 36.0 + 2.0 < top <= 36.0 + 4.0 * 2 / 3 + 0.2
    for mesh in meshes.values():
        topo = mesh_topology(mesh, thorough=True)
        assert topo["closed"] and topo["manifold"] and topo["genus"] == 0


def test_cubic_between_slices_is_nearer_a_spheroid_sampled_every_4_mm():
    # a spheroid (semi-axes 12, 12, 16 mm) on 4 mm slices at 0.5 mm pixels:
    # linear interpolation of the slice distances cuts the belly short
    # between slices, the cubic follows its curvature
    px, spacing, a, c, centre = 0.5, 4.0, 12.0, 16.0, 16.0
    rows, cols = np.mgrid[0:64, 0:64]
    z = -19.0 + spacing * np.arange(11)  # -19 ... 21: no slice on the tips
    r2 = ((cols * px - centre) ** 2 + (rows * px - centre) ** 2)[None]
    mask = r2 / a**2 + (z[:, None, None] / c) ** 2 <= 1.0
    affine = np.array([[px, 0, 0, 0], [0, px, 0, 0], [0, 0, spacing, z[0]], [0, 0, 0, 1]])
    volume = crop_mask_stack(mask, affine)
    errors, volumes = {}, {}
    for mode in ("linear", "cubic"):
        mesh = extract_surface(volume, params=SurfaceParams(between_slices=mode)).mesh
        topo = mesh_topology(mesh, thorough=True)
        assert topo["closed"] and topo["manifold"] and topo["genus"] == 0
        p = mesh.points
        belly = np.abs(p[:, 2]) < 11.0  # away from the end caps
        radius = np.hypot(p[belly, 0] - centre, p[belly, 1] - centre)
        errors[mode] = np.abs(radius - a * np.sqrt(1.0 - (p[belly, 2] / c) ** 2)).mean()
        volumes[mode] = mesh_volume(mesh)
    # measured: 0.121 mm linear, 0.079 mm cubic
    assert errors["cubic"] < 0.75 * errors["linear"]
    assert errors["cubic"] < 0.1
    true_volume = 4.0 / 3.0 * np.pi * a * a * c
    assert abs(volumes["cubic"] - true_volume) < 0.8 * abs(volumes["linear"] - true_volume)


def test_separate_pieces_keep_the_largest_and_report_the_others():
    mask, affine = sphere_stack(8.0, 0.5)
    mask[14:18, 2:6, 2:6] = True  # a 2 mm cube beside the sphere, on slices it spans
    result = extract_surface(crop_mask_stack(mask, affine), params=SurfaceParams(method="flying-edges"))
    assert mesh_topology(result.mesh)["components"] == 1 == result.components
    assert mesh_volume(result.mesh) == pytest.approx(4.0 / 3.0 * np.pi * 512, rel=0.03)
    assert result.volume_mm3 == pytest.approx(mesh_volume(result.mesh), rel=1e-12)
    assert len(result.dropped) == 1
    assert result.dropped[0]["volume_mm3"] == pytest.approx(8.0, rel=0.3)
    bounds = result.dropped[0]["bounds"]
    assert bounds[0] < 3.0 and bounds[1] < 3.5


def test_cavity_is_kept_inside_the_muscle():
    mask, affine = sphere_stack(9.0, 0.5)
    inner, _ = sphere_stack(4.0, 0.5)
    mask &= ~inner
    result = extract_surface(crop_mask_stack(mask, affine))
    assert result.dropped == []
    assert mesh_topology(result.mesh)["components"] == 2 == result.components
    assert mesh_topology(result.mesh, components=result.components) == mesh_topology(result.mesh)
    assert result.volume_mm3 == pytest.approx(mesh_volume(result.mesh), rel=1e-12)
    assert mesh_volume(result.mesh) == pytest.approx(4.0 / 3.0 * np.pi * (9.0**3 - 4.0**3), rel=0.04)


def test_bad_params():
    with pytest.raises(MuscleBenchError, match="surface method"):
        SurfaceParams(method="cubes")
    with pytest.raises(MuscleBenchError, match="level"):
        SurfaceParams(level=1.0)
    with pytest.raises(MuscleBenchError, match="blur"):
        SurfaceParams(blur_px=-1.0)
    with pytest.raises(MuscleBenchError, match="between-slice"):
        SurfaceParams(between_slices="spline")
    with pytest.raises(MuscleBenchError, match="sub-slice"):
        SurfaceParams(sub_slice_px=0.0)

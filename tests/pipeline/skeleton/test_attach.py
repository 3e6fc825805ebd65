"""The muscle map and the registration of library muscles onto model paths."""

import numpy as np
import pytest
import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.model.synthetic_library import make_synthetic_library
from pipeline.model.wireframe import build_wireframe
from pipeline.phantom.truth import load_truth
from pipeline.skeleton.attach import attach, attach_library, parse_muscle_map, resolve_map
from pipeline.slicing.auto import auto_slice

pytestmark = pytest.mark.slow  # needs OpenSim and arm26 loaded


def test_map_parsing_and_its_errors(arm26):
    assert parse_muscle_map("a=BRA, b = TRIlong") == {"a": "BRA", "b": "TRIlong"}
    assert parse_muscle_map(None) == {}
    for bad, message in (("a", "LIBNAME=OSIMNAME"), ("a=BRA,a=TRIlat", "twice"), ("=BRA", "LIBNAME")):
        with pytest.raises(MuscleBenchError, match=message):
            parse_muscle_map(bad)
    assert resolve_map(["BRA", "x"], arm26) == {"BRA": "BRA"}
    assert resolve_map(["BRA", "x"], arm26, {"x": "TRIlat"}) == {"x": "TRIlat", "BRA": "BRA"}
    with pytest.raises(MuscleBenchError, match="no library muscle is named like"):
        resolve_map(["x"], arm26)
    with pytest.raises(MuscleBenchError, match="NOPE"):
        resolve_map(["x"], arm26, {"x": "NOPE"})
    with pytest.raises(MuscleBenchError, match="more than once"):
        resolve_map(["x", "y"], arm26, {"x": "BRA", "y": "BRA"})


def check_registration(muscle, model, osim_name):
    a = attach(muscle, model, osim_name)
    path = a.reference.paths[osim_name]
    wf = build_wireframe(muscle, lat=8, long=8)
    mapped = build_wireframe(a.registered, lat=8, long=8)
    # the origin centroid on the path's start, the line along the chord, its length the path's
    np.testing.assert_allclose(mapped.origin, path.points[0], atol=1e-6)
    chord = (path.points[-1] - path.points[0]) / np.linalg.norm(path.points[-1] - path.points[0])
    np.testing.assert_allclose(mapped.rest_direction, chord, atol=1e-9)
    assert mapped.rest_length_mm == pytest.approx(path.length_mm, rel=1e-9)
    assert a.scale == pytest.approx(path.length_mm / wf.rest_length_mm, rel=1e-12)
    np.testing.assert_allclose(a.apply(wf.insertion), mapped.insertion, atol=1e-6)
    return a


def test_synthetic_library_registers_onto_every_arm26_muscle(arm26):
    lib = make_synthetic_library(6)
    attachments = attach_library(lib, arm26, {m.name: o for m, o in zip(lib, arm26.muscles)})
    assert [a.muscle for a in attachments] == list(arm26.muscles)
    for m, o in zip(lib, arm26.muscles):
        check_registration(m, arm26, o)


def test_phantom_muscle_registers(arm26, small_phantom):
    mesh = load_truth(small_phantom).muscle("biceps").surface(resolution_mm=2.5)
    muscle = auto_slice(mesh, 6, axis=(0, 0, 1)).to_muscle("biceps")
    a = check_registration(muscle, arm26, "BIClong")
    # the phantom's biceps and OpenSim's long head disagree in size; the scale says by how much
    assert 0.5 < a.scale < 5.0


def test_real_mesh_points_register(arm26, shared_data):
    mesh = pv.read(shared_data / "real-meshes" / "VHF_Left_Muscle_Sartorius_smooth.stl")
    muscle = auto_slice(mesh, 10, axis=(0, 0, 1), tol_mm=0.5).to_muscle("Sartorius")
    a = check_registration(muscle, arm26, "TRIlong")
    assert a.scale < 1.0  # a sartorius is longer than a long head of the triceps

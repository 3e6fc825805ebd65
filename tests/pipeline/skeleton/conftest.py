"""Fixtures of the skeleton tests.

``shared_data``
    The project's shared real data (``shared/data`` next to the checkout or
    above it); tests using it are skipped where it is absent.
``arm26``
    OpenSim's arm26 model from the shared data, loaded once per session.
``tiny_osim``
    A small model written by the ``opensim`` API for the test: three bodies
    (one on a slider), a translational and two rotational coordinates, a
    wrap sphere, a wrap torus and an offset frame, so nothing is tied to arm26.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.skeleton.model import load_model


def _shared_data() -> Path | None:
    for parent in Path(__file__).resolve().parents:
        candidate = parent / "shared" / "data"
        if (candidate / "opensim" / "arm26" / "arm26.osim").is_file():
            return candidate
    return None


@pytest.fixture(scope="session")
def shared_data() -> Path:
    path = _shared_data()
    if path is None:
        pytest.skip("the shared real data (shared/data with opensim/arm26) is not next to this checkout")
    return path


@pytest.fixture(scope="session")
def arm26(shared_data):
    return load_model(shared_data / "opensim" / "arm26" / "arm26.osim")


def write_tiny_osim(path: Path) -> Path:
    """A three-body model with a slider, two pins, a wrap sphere and a wrap torus."""
    import opensim as osim

    model = osim.Model()
    model.setName("tiny")
    ground = model.getGround()
    base = osim.Body("base", 1.0, osim.Vec3(0), osim.Inertia(0.01))
    upper = osim.Body("upper", 1.0, osim.Vec3(0), osim.Inertia(0.01))
    lower = osim.Body("lower", 1.0, osim.Vec3(0), osim.Inertia(0.01))
    for b in (base, upper, lower):
        model.addBody(b)
    slide = osim.SliderJoint("slide", ground, osim.Vec3(0), osim.Vec3(0), base, osim.Vec3(0), osim.Vec3(0))
    slide.updCoordinate().setName("base_tx")
    slide.updCoordinate().setRangeMin(-0.05)
    slide.updCoordinate().setRangeMax(0.05)
    hip = osim.PinJoint("hip", base, osim.Vec3(0, 0, 0), osim.Vec3(0), upper, osim.Vec3(0, 0.3, 0), osim.Vec3(0))
    hip.updCoordinate().setName("hip_flex")
    hip.updCoordinate().setRangeMin(-1.0)
    hip.updCoordinate().setRangeMax(1.0)
    knee = osim.PinJoint("knee", upper, osim.Vec3(0, -0.3, 0), osim.Vec3(0), lower, osim.Vec3(0, 0.3, 0), osim.Vec3(0))
    knee.updCoordinate().setName("knee_flex")
    knee.updCoordinate().setRangeMin(-2.0)
    knee.updCoordinate().setRangeMax(0.0)
    for j in (slide, hip, knee):
        model.addJoint(j)
    sphere = osim.WrapSphere()
    sphere.setName("knee_ball")
    sphere.set_radius(0.03)
    sphere.set_translation(osim.Vec3(0, -0.3, 0))
    upper.addWrapObject(sphere)
    torus = osim.WrapTorus()
    torus.setName("ring")
    torus.set_inner_radius(0.01)
    torus.set_outer_radius(0.05)
    upper.addWrapObject(torus)
    muscle = osim.Thelen2003Muscle("front", 100.0, 0.3, 0.1, 0.0)
    muscle.addNewPathPoint("front-P1", upper, osim.Vec3(0.02, 0.1, 0))
    muscle.addNewPathPoint("front-P2", lower, osim.Vec3(0.02, 0.1, 0))
    muscle.updGeometryPath().addPathWrap(sphere)
    model.addForce(muscle)
    offset = osim.PhysicalOffsetFrame("shin", lower, osim.Transform(osim.Vec3(0, -0.1, 0)))
    model.addComponent(offset)
    model.finalizeConnections()
    model.printToXML(str(path))
    return path


@pytest.fixture(scope="session")
def tiny_osim(tmp_path_factory) -> Path:
    return write_tiny_osim(tmp_path_factory.mktemp("osim") / "tiny.osim")

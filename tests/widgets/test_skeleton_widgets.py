"""The registry-built trajectory form and the skeleton panel (model, sliders, map)."""

import numpy as np
import pytest
from PySide6.QtWidgets import QPushButton

from app.bench.skeleton import find_arm26
from pipeline.errors import MuscleBenchError
from pipeline.model.trajectory import REGISTRY
from pipeline.skeleton.model import load_model
from widgets.keyframe_editor import TrajectoryForm
from widgets.skeleton_panel import UNMAPPED, SkeletonPanel


def test_form_lists_the_registry_and_builds_without_a_spec_string(qtbot):
    form = TrajectoryForm()
    qtbot.addWidget(form)
    kinds = [form.kind_box.itemData(k) for k in range(form.kind_box.count())]
    assert kinds == [k.name for k in REGISTRY.values() if k.drives == "ends"]
    form.set_kind("stretch")
    form.set_value("start", 1.0)
    form.set_value("stop", 1.5)
    tr = form.trajectory(rest_origin=np.zeros(3), rest_insertion=np.array([0.0, 0.0, -100.0]))
    np.testing.assert_allclose(tr.at(1.0)[1], [0, 0, -150])
    form.set_kind("flex")
    form.set_value("axis", "1,x,0")
    with pytest.raises(MuscleBenchError, match="Axis as x,y,z"):
        form.values()


def test_form_for_coordinates_offers_the_models_coordinates(qtbot):
    form = TrajectoryForm(drives="coordinates")
    qtbot.addWidget(form)
    assert form.kind() == "joint"
    with pytest.raises(MuscleBenchError, match="open a model"):
        form.values()
    form.set_coordinates(["r_shoulder_elev", "r_elbow_flex"])
    form.set_value("coordinate", "r_elbow_flex")
    form.set_value("stop", 130.0)
    tr = form.trajectory()
    assert tr.drives == "coordinates" and tr.at(0.5) == {"r_elbow_flex": 65.0}
    form.set_kind("coordinates")
    (browse,) = form._stack.currentWidget().findChildren(QPushButton)
    with qtbot.waitSignal(form.browseRequested) as blocker:
        browse.click()
    assert blocker.args == ["path"]


@pytest.mark.slow
@pytest.mark.skipif(find_arm26() is None, reason="arm26.osim is not in shared/data beside this checkout")
def test_panel_shows_the_model_and_maps_muscles(qtbot):
    arm26 = load_model(find_arm26())
    panel = SkeletonPanel()
    qtbot.addWidget(panel)
    panel.set_model(arm26, ["BRA", "spindle"])
    assert "6 muscles" in panel.model_label.text()
    assert panel.mapping() == {"BRA": "BRA"}
    assert panel.coordinates() == {"r_shoulder_elev": 0.0, "r_elbow_flex": 0.0}
    with qtbot.waitSignal(panel.coordinatesChanged) as blocker:
        panel.set_coordinates({"r_elbow_flex": 65.0})
    assert blocker.args[0]["r_elbow_flex"] == 65.0
    slider, label = panel._sliders["r_elbow_flex"]
    assert (slider.minimum(), slider.maximum(), label.text()) == (0, 1300, "65 deg")
    with qtbot.waitSignal(panel.mapChanged) as blocker:
        panel.set_mapping("spindle", "TRIlong")
    assert blocker.args[0] == {"BRA": "BRA", "spindle": "TRIlong"}
    panel.set_mapping("BRA", None)
    assert panel.mapping() == {"spindle": "TRIlong"}
    assert panel.map_table.cellWidget(0, 1).currentText() == UNMAPPED
    panel.set_model(None, [])
    assert panel.mapping() == {} and panel.coordinates() == {}

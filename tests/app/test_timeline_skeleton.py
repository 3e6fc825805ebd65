"""The timeline's skeleton mode: open arm26, map the muscles, play elbow flexion with the bones."""

import numpy as np
import pytest

from app.bench.skeleton import find_arm26
from app.document import StudyDocument
from pipeline.io.points import write_library
from pipeline.model.synthetic_library import make_synthetic_library

pytestmark = [
    pytest.mark.gui,
    pytest.mark.slow,
    pytest.mark.skipif(find_arm26() is None, reason="arm26.osim is not in shared/data beside this checkout"),
]


def test_open_map_apply_and_play_with_bones(qtbot, gradient_study):
    from app.workspaces.timeline import TimelineWorkspace

    write_library(gradient_study.points_dir, make_synthetic_library(2, planes=6, points_per_plane=16))
    ws = TimelineWorkspace(StudyDocument(gradient_study))
    qtbot.addWidget(ws)
    ws.lat_spin.setValue(8)
    ws.long_spin.setValue(8)
    ws.frames_spin.setValue(4)
    ws.resize(1300, 800)
    ws.show()
    qtbot.waitExposed(ws)
    sk = ws.skeleton
    try:
        sk.open_model(find_arm26())
        qtbot.waitUntil(lambda: sk.model is not None, timeout=30000)
        assert ws.trajectory_form.kind() == "joint"
        assert "bones" in ws.plotter.actors
        sk.panel.set_mapping("synthetic spindle 01", "BRA")
        sk.panel.set_mapping("synthetic spindle 02", "TRIlong")
        ws.trajectory_form.set_value("coordinate", "r_elbow_flex")
        ws.trajectory_form.set_value("start", 0.0)
        ws.trajectory_form.set_value("stop", 130.0)
        ws.apply_button.click()
        qtbot.waitUntil(lambda: sk.active, timeout=60000)
        assert len(sk.frames) == 4 and [a.muscle for a in sk.rig.attachments] == ["BRA", "TRIlong"]
        bones_start = np.array(sk.bones.surface.points)
        muscles_start = np.array(sk.mesh.surface.points)
        ws.bar.seek(3)
        qtbot.waitUntil(lambda: sk.panel.coordinates()["r_elbow_flex"] == 130.0, timeout=5000)
        assert not np.allclose(bones_start, sk.bones.surface.points)
        assert not np.allclose(muscles_start, sk.mesh.surface.points)
        frame = sk.frames[3]
        assert frame.length_mm == pytest.approx(frame.opensim_length_mm, rel=5e-3)
        sk.close_model()
        assert ws.trajectory_form.kind() == "stretch" and "bones" not in ws.plotter.actors
    finally:
        ws.close_workspace()

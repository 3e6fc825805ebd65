"""The slice editor under Xvfb: seed, drag, cut, lasso, tendon colour, undo, and the files after every edit."""

import json
import shutil

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt

from app.main_window import MainWindow
from app.shortcuts import SHORTCUTS, ShortcutsDialog
from pipeline.io.outlines import Region, SliceOutline, load_outlines, outlines_path
from pipeline.io.study import Study
from pipeline.outline.raster import rasterize
from pipeline.phantom.evaluate import dice


@pytest.fixture(scope="module")
def phantom_master(tmp_path_factory):
    from pipeline.phantom.generate import make_phantom_study

    return make_phantom_study(tmp_path_factory.mktemp("phantom") / "study", slices=12, size=200).root


@pytest.fixture
def phantom(phantom_master, tmp_path):
    root = tmp_path / "phantom"
    shutil.copytree(phantom_master, root)
    return Study.load(root)


@pytest.fixture
def truth(phantom):
    from pipeline.phantom.truth import load_truth

    return load_truth(phantom)


def open_editor(qtbot, study):
    """The workspace on its own (no other workspaces), active so its shortcuts work."""
    from app.document import StudyDocument
    from app.workspaces.slice_editor import SliceEditorWorkspace

    document = StudyDocument(study)
    ws = SliceEditorWorkspace(document)
    qtbot.addWidget(ws)
    ws.resize(1400, 900)
    ws.show()
    qtbot.waitExposed(ws)
    ws.windowHandle().requestActivate()
    qtbot.waitUntil(ws.isActiveWindow)
    return ws


@pytest.fixture
def editor(qtbot, phantom):
    ws = open_editor(qtbot, phantom)
    yield ws, ws
    ws.close_workspace()


@pytest.fixture
def small_editor(qtbot, small_phantom_copy):
    ws = open_editor(qtbot, small_phantom_copy)
    yield ws, ws
    ws.close_workspace()


@pytest.fixture
def main_window(qtbot, phantom):
    w = MainWindow(phantom)
    qtbot.addWidget(w)
    w.resize(1400, 900)
    w.show()
    qtbot.waitExposed(w)
    return w, w.workspace("SliceEditorWorkspace")


def view_point(ws, x, y) -> QPoint:
    """Viewport position of outline coordinates ``(x, y)`` (pixel centres on integers)."""
    p = ws.view.view_pos(x + 0.5, y + 0.5)
    return QPoint(p.x(), p.y())


def drag(qtbot, ws, points):
    vp = ws.view.viewport()
    qtbot.mousePress(vp, Qt.MouseButton.LeftButton, pos=view_point(ws, *points[0]))
    for p in points[1:]:
        qtbot.mouseMove(vp, view_point(ws, *p))
    qtbot.mouseRelease(vp, Qt.MouseButton.LeftButton, pos=view_point(ws, *points[-1]))


def on_disk(study, muscle):
    return json.loads(outlines_path(study, muscle).read_text())["slices"]


def seed_click(qtbot, window, ws, muscle, k, x, y):
    window.document.set_muscle(muscle)
    window.document.set_slice(k)
    ws.set_step(1)
    qtbot.mouseClick(ws.view.viewport(), Qt.MouseButton.LeftButton, pos=view_point(ws, x, y))
    qtbot.waitUntil(lambda: ws.current_outline(k) is not None and ws._rough_task is None, timeout=10000)


def test_seed_click_outlines_the_muscle_and_saves_it(editor, qtbot, phantom, truth):
    window, ws = editor
    m = truth.muscle("triceps long")
    k, x, y = m.seed["slice"], m.seed["x"], m.seed["y"]
    seed_click(qtbot, window, ws, m.name, k, x, y)
    outline = ws.current_outline(k)
    mask = rasterize(outline, phantom.shape)
    assert mask[y, x]
    # triceps long touches its neighbours, so the rough outline may spill into them; it must hold the muscle
    assert (mask & (truth.labels[k] == m.label)).sum() / (truth.labels[k] == m.label).sum() > 0.8
    saved = on_disk(phantom, m.name)
    assert list(saved) == [str(k)] and saved[str(k)]["status"] == "edited"
    assert ws.strip.statuses()[k] == "edited"
    assert ws.outline_item.outline == outline
    assert window.document.undo_stack.count() == 1


def test_drag_a_vertex_is_one_undo_step_and_saved(editor, qtbot, phantom):
    window, ws = editor
    window.document.set_muscle("square")
    k = 2
    window.document.set_slice(k)
    square = SliceOutline([Region(np.array([[60, 60], [120, 60], [120, 120], [60, 120]], float))])
    assert ws.commit(k, square, "test square")
    ws.set_tool("vertex")
    ws.view.set_zoom(3.0)
    ws.view.centerOn(90, 90)
    qtbot.wait(20)
    count = window.document.undo_stack.count()
    drag(qtbot, ws, [(120, 60), (125, 58), (130, 56), (135, 55)])
    qtbot.waitUntil(lambda: window.document.undo_stack.count() == count + 1)
    moved = ws.current_outline(k).regions[0].outer
    corner = moved[np.argmin(np.hypot(moved[:, 0] - 135, moved[:, 1] - 55))]
    assert np.hypot(corner[0] - 135, corner[1] - 55) < 0.7
    assert ws.current_outline(k).area_px > square.area_px + 100
    ring = np.array(on_disk(phantom, "square")[str(k)]["regions"][0]["outer"])
    assert np.allclose(np.sort(ring, axis=0), np.sort(moved, axis=0), atol=1e-3)

    window.document.undo_stack.undo()
    assert ws.current_outline(k) == square
    assert np.allclose(
        np.sort(np.array(on_disk(phantom, "square")[str(k)]["regions"][0]["outer"]), axis=0),
        np.sort(square.regions[0].outer, axis=0),
    )
    window.document.undo_stack.redo()
    assert np.allclose(ws.current_outline(k).regions[0].outer, moved)


def test_cut_keeps_the_seed_side_and_undo_restores(editor, qtbot, phantom):
    window, ws = editor
    window.document.set_muscle("pair")
    k = 3
    window.document.set_slice(k)
    mask = np.zeros(phantom.shape, bool)
    mask[50:90, 40:80] = True  # left block
    mask[50:90, 110:150] = True  # right block
    mask[65:75, 80:110] = True  # the bridge the threshold joined them by
    from pipeline.outline.raster import outline_from_mask

    joined = outline_from_mask(mask)
    assert ws.commit(k, joined, "joined")
    ws.seeds[("pair", k)] = (60.0, 70.0)
    ws.set_tool("cut")
    ws.view.set_zoom(2.0)
    ws.view.centerOn(95, 70)
    qtbot.wait(20)
    drag(qtbot, ws, [(95, 55), (95, 62), (95, 70), (95, 78), (95, 86)])
    qtbot.waitUntil(lambda: ws.current_outline(k) is not joined and ws.current_outline(k).area_px < joined.area_px)
    cut = rasterize(ws.current_outline(k), phantom.shape)
    assert cut[70, 60] and not cut[70, 130]
    left = mask.copy()
    left[:, 95:] = False
    assert dice(cut, left) > 0.97
    assert (
        rasterize(
            SliceOutline(
                [
                    Region(np.array(r["outer"]), [np.array(h) for h in r["holes"]])
                    for r in on_disk(phantom, "pair")[str(k)]["regions"]
                ]
            ),
            phantom.shape,
        ).sum()
        == cut.sum()
    )
    window.document.undo_stack.undo()
    assert np.array_equal(rasterize(load_outlines(phantom, "pair").slices[k], phantom.shape), mask)


def test_cut_without_a_seed_asks_for_the_side_to_keep(editor, qtbot, phantom):
    window, ws = editor
    window.document.set_muscle("pair")
    window.document.set_slice(1)
    mask = np.zeros(phantom.shape, bool)
    mask[50:90, 40:150] = True
    from pipeline.outline.raster import outline_from_mask

    assert ws.commit(1, outline_from_mask(mask), "block")
    ws.set_tool("cut")
    assert not ws.apply_stroke("cut", [(100, 40), (100, 100)])
    assert "side to keep" in ws.messages[-1]
    assert ws.apply_stroke("cut", [(130, 70)])
    kept = rasterize(ws.current_outline(1), phantom.shape)
    assert kept[70, 130] and not kept[70, 60]


def test_bad_input_leaves_the_outline_unchanged(editor, qtbot, phantom, truth):
    window, ws = editor
    m = truth.muscle("biceps")
    k = m.seed["slice"]
    seed_click(qtbot, window, ws, m.name, k, m.seed["x"], m.seed["y"])
    before = ws.current_outline(k)
    file_before = outlines_path(phantom, m.name).read_bytes()
    count = window.document.undo_stack.count()

    # a seed on the background (a rejected pixel, far from the muscle colour)
    with qtbot.waitSignal(
        window.document.message, timeout=10000, check_params_cb=lambda text: "rejects" in text or "accepts" in text
    ):
        qtbot.mouseClick(ws.view.viewport(), Qt.MouseButton.LeftButton, pos=view_point(ws, 3, 3))
    # a seed outside the image
    ws.place_seed(-40, 10)
    assert "outside" in ws.messages[-1]
    # a self-intersecting lasso (a bow tie)
    ws.set_tool("lasso_add")
    assert not ws.apply_stroke("lasso_add", [(10, 10), (40, 40), (40, 10), (10, 40)])
    assert "crosses itself" in ws.messages[-1]
    # subtracting everything is an empty result
    h, w = phantom.shape
    assert not ws.apply_stroke("lasso_subtract", [(-5, -5), (w + 5, -5), (w + 5, h + 5), (-5, h + 5)])
    assert "empty" in ws.messages[-1]
    qtbot.wait(50)
    assert ws.current_outline(k) == before
    assert outlines_path(phantom, m.name).read_bytes() == file_before
    assert window.document.undo_stack.count() == count


def test_threshold_retune_merges_into_the_seed_step(editor, qtbot, phantom, truth):
    window, ws = editor
    m = truth.muscle("triceps long")
    k = m.seed["slice"]
    seed_click(qtbot, window, ws, m.name, k, m.seed["x"], m.seed["y"])
    first = ws.current_outline(k)
    ws.threshold_panel.slider("lab", "distance").set_value(6.0)
    ws.threshold_panel.flush()
    qtbot.waitUntil(lambda: ws.current_outline(k).area_px != first.area_px, timeout=10000)
    assert ws.current_outline(k).area_px < first.area_px
    assert window.document.undo_stack.count() == 1
    assert Study.load(phantom.root).thresholds["outline"]["distance"] == 6.0
    window.document.undo_stack.undo()
    assert ws.current_outline(k) is None
    assert on_disk(phantom, m.name) == {}


def test_lasso_tendon_and_refinements_through_the_mouse(editor, qtbot, phantom):
    window, ws = editor
    window.document.set_muscle("square")
    window.document.set_slice(0)
    square = SliceOutline([Region(np.array([[60, 60], [120, 60], [120, 120], [60, 120]], float))])
    assert ws.commit(0, square, "square")
    ws.set_tool("lasso_add")
    drag(qtbot, ws, [(110, 80), (150, 80), (150, 100), (110, 100)])
    qtbot.waitUntil(lambda: ws.current_outline(0).area_px > square.area_px)
    grown = rasterize(ws.current_outline(0), phantom.shape)
    assert grown[90, 140] and grown.sum() == pytest.approx(60 * 60 + 30 * 20, abs=80)
    ws.set_tool("tendon")
    drag(qtbot, ws, [(60, 60), (80, 60), (80, 120), (60, 120)])
    qtbot.waitUntil(lambda: ws.current_outline(0).tendon_area_px > 0)
    assert ws.current_outline(0).tendon_area_px == pytest.approx(20 * 60, rel=0.1)
    assert on_disk(phantom, "square")["0"]["tendon"]
    n_before = window.document.undo_stack.count()
    ws.op_actions["smooth"].trigger()
    assert window.document.undo_stack.count() == n_before + 1
    for _ in range(window.document.undo_stack.count()):
        window.document.undo_stack.undo()
    assert load_outlines(phantom, "square").slices == {}


def test_brush_paints_and_erases_through_the_mouse(editor, qtbot, phantom):
    window, ws = editor
    window.document.set_muscle("square")
    window.document.set_slice(0)
    square = SliceOutline([Region(np.array([[60, 60], [120, 60], [120, 120], [60, 120]], float))])
    assert ws.commit(0, square, "square")
    before = rasterize(square, phantom.shape)
    ws.view.setFocus()
    qtbot.keyClick(ws.view, Qt.Key.Key_B)
    assert ws.tool == "brush" and ws.stroke.mode == "brush"
    ws.brush_radius.setValue(4.0)
    assert ws.stroke.brush_radius == 4.0
    count = window.document.undo_stack.count()
    drag(qtbot, ws, [(118, 90), (130, 90), (145, 90)])
    qtbot.waitUntil(lambda: window.document.undo_stack.count() == count + 1)
    painted = rasterize(ws.current_outline(0), phantom.shape)
    assert painted[90, 145] and painted[86, 130] and not painted[80, 130]
    assert (painted & ~before).sum() == pytest.approx(26 * 9 + 12, abs=30)  # the stroke right of the square
    assert on_disk(phantom, "square")["0"]["status"] == "edited"
    qtbot.keyClick(ws.view, Qt.Key.Key_B, Qt.KeyboardModifier.ShiftModifier)
    assert ws.tool == "brush_erase"
    drag(qtbot, ws, [(90, 50), (90, 130)])
    qtbot.waitUntil(lambda: window.document.undo_stack.count() == count + 2)
    erased = rasterize(ws.current_outline(0), phantom.shape)
    assert not erased[90, 90] and erased[90, 70] and erased[90, 110]
    assert len(ws.current_outline(0).regions) == 2  # the square is cut in two
    window.document.undo_stack.undo()
    window.document.undo_stack.undo()
    assert np.array_equal(rasterize(ws.current_outline(0), phantom.shape), before)


def test_tendon_by_lightness_is_one_undo_step(editor, qtbot, phantom, truth):
    window, ws = editor
    m = truth.muscle("biceps")
    k = int(np.argmax(((truth.labels == m.label) & truth.tendon).sum(axis=(1, 2))))
    own = truth.labels[k] == m.label
    window.document.set_muscle(m.name)
    window.document.set_slice(k)
    from pipeline.outline.raster import outline_from_mask, rasterize_tendon

    assert ws.commit(k, outline_from_mask(own), "truth")
    ws.set_step(2)
    assert not ws.current_outline(k).tendon
    ws.tendon_lightness.setValue(55)
    count = window.document.undo_stack.count()
    qtbot.mouseClick(ws.tendon_lightness_button, Qt.MouseButton.LeftButton)
    assert window.document.undo_stack.count() == count + 1
    marked = rasterize_tendon(ws.current_outline(k), phantom.shape)
    assert dice(marked, own & truth.tendon[k]) > 0.85
    assert on_disk(phantom, m.name)[str(k)]["tendon"]
    window.document.undo_stack.undo()
    assert not ws.current_outline(k).tendon


def test_threshold_panel_starts_at_the_pipeline_default(editor):
    from pipeline.outline.threshold import DEFAULT_THRESHOLD

    window, ws = editor
    assert ws.threshold_panel.threshold() == DEFAULT_THRESHOLD
    assert ws.threshold_panel.slider("lab", "distance").value() == DEFAULT_THRESHOLD.distance


def test_propagate_and_interpolate_mark_the_strip(editor, qtbot, phantom, truth):
    window, ws = editor
    m = truth.muscle("triceps long")
    k = m.seed["slice"]
    seed_click(qtbot, window, ws, m.name, k, m.seed["x"], m.seed["y"])
    ws.view.setFocus()
    qtbot.keyClick(ws.view, Qt.Key.Key_BracketRight)
    qtbot.waitUntil(lambda: ws.current_outline(k + 1) is not None and ws._long_task is None, timeout=15000)
    assert ws.current_outline(k + 1).status == "propagated"
    assert window.document.current_slice == k + 1
    assert on_disk(phantom, m.name)[str(k + 1)]["status"] == "propagated"
    assert ws.strip.statuses()[k + 1] == "propagated"
    assert ws.report_table.rowCount() == 1
    assert [ws.report_table.item(0, c).text() for c in (0, 1)] == [str(k + 2), "propagated"]
    assert float(ws.report_table.item(0, 2).text()) == pytest.approx(
        ws.current_outline(k + 1).area_px * phantom.pixel_mm**2, abs=0.1
    )
    truth_next = truth.labels[k + 1] == m.label
    assert (rasterize(ws.current_outline(k + 1), phantom.shape) & truth_next).sum() > 0.7 * truth_next.sum()

    # interpolate between slice k and an edited copy 3 slices further
    ws.commit(k + 3, ws.current_outline(k).stamped(), "copy")
    ws.interpolate()
    qtbot.waitUntil(lambda: ws._long_task is None, timeout=15000)
    assert ws.current_outline(k + 2) is not None, ws.messages[-3:]
    assert ws.current_outline(k + 2).status == "interpolated"
    assert ws.strip.statuses()[k + 2] == "interpolated"
    assert ws.report_table.rowCount() == 1 and ws.report_table.item(0, 1).text() == "interpolated"
    # between the propagated k + 1 and the copy at k + 3: the pipeline's 0-based numbers shown 1-based
    assert ws.report_table.item(0, 3).text() == f"interpolated between {k + 2} and {k + 4}"
    count = window.document.undo_stack.count()
    window.document.undo_stack.undo()
    assert window.document.undo_stack.count() == count
    assert k + 2 not in load_outlines(phantom, m.name).slices


def test_strip_click_goes_to_the_slice_and_all_muscles_show(editor, qtbot, phantom):
    window, ws = editor
    window.document.set_slice(5)
    thumb = ws.strip.thumbnails[0]
    assert thumb.k == 2
    qtbot.mouseClick(thumb, Qt.MouseButton.LeftButton)
    assert window.document.current_slice == 2
    square = SliceOutline([Region(np.array([[20, 20], [50, 20], [50, 50], [20, 50]], float))])
    for name in ("alpha", "beta", "gamma"):
        window.document.set_muscle(name)
        ws.commit(2, square, "square")
    ws.show_all_box.setChecked(True)
    assert len(ws.other_items) == 2
    colours = {item.pen().color().name() for item in ws.other_items}
    assert len(colours) == 2 and ws.outline_item.pen().color().name() not in colours
    ws.show_all_box.setChecked(False)
    assert ws.other_items == []


def test_neighbour_outlines_are_faint_overlays(editor, qtbot, phantom):
    window, ws = editor
    window.document.set_muscle("square")
    a = SliceOutline([Region(np.array([[20, 20], [50, 20], [50, 50], [20, 50]], float))])
    b = SliceOutline([Region(np.array([[70, 70], [90, 70], [90, 90], [70, 90]], float))])
    ws.commit(4, a, "a")
    ws.commit(6, b, "b")
    window.document.set_slice(5)
    assert ws.outline_item.outline is None
    assert ws.neighbour_items[0].outline == a and ws.neighbour_items[1].outline == b
    assert ws.neighbour_items[0].pen().style() == Qt.PenStyle.DashLine


def test_notes_and_reference_images_are_kept_in_the_study(editor, qtbot, phantom, tmp_path):
    from pipeline.io.images import save_png

    window, ws = editor
    window.document.set_muscle("biceps")
    ws.catalogue.notes.setPlainText("Lies over the brachialis; tendon at the top.")
    ws.catalogue.flush_notes()
    notes = json.loads((phantom.root / "notes" / "biceps.json").read_text())
    assert notes["notes"] == "Lies over the brachialis; tendon at the top."
    image = tmp_path / "atlas.png"
    save_png(image, np.full((20, 30, 3), 200, np.uint8))
    ws.catalogue.referenceImagesAdded.emit("biceps", [str(image)])
    copied = phantom.root / "references" / "biceps" / "atlas.png"
    assert copied.read_bytes() == image.read_bytes()
    assert ws.catalogue.images.count() == 1
    window.document.set_muscle("brachialis")
    assert ws.catalogue.notes.toPlainText() == "" and ws.catalogue.images.count() == 0
    window.document.set_muscle("biceps")
    assert ws.catalogue.notes.toPlainText().startswith("Lies over")


def test_shortcuts_sheet_lists_every_action_key(editor, qtbot):
    window, ws = editor
    dialog = ShortcutsDialog(window)
    qtbot.addWidget(dialog)
    assert dialog.table.rowCount() == len(SHORTCUTS)
    keys = {dialog.table.item(r, 0).text() for r in range(dialog.table.rowCount())}
    for name, action in {**ws.tool_actions, **ws.op_actions}.items():
        assert (
            action.shortcut().toString() in keys
            or action.shortcut().toString(action.shortcut().SequenceFormat.NativeText) in keys
        )
    ws.view.setFocus()
    qtbot.keyClick(ws.view, Qt.Key.Key_C)
    assert ws.tool == "cut"
    qtbot.keyClick(ws.view, Qt.Key.Key_L, Qt.KeyboardModifier.ShiftModifier)
    assert ws.tool == "lasso_subtract"
    qtbot.keyClick(ws.view, Qt.Key.Key_V)
    assert ws.tool == "vertex"


def test_main_window_hosts_the_editor_with_its_help_sheet(main_window, qtbot, phantom, truth):
    window, ws = main_window
    assert window.workspace("SlicesWorkspace") is ws
    assert window.tabs.tabText(0) == "Outline"
    help_actions = [a for a in window.help_menu.actions() if "Keyboard shortcuts" in a.text()]
    assert len(help_actions) == 1
    assert any(m.title() == "&Outline" for m in window.workspace_menus)
    m = truth.muscle("biceps")
    seed_click(qtbot, window, ws, m.name, m.seed["slice"], m.seed["x"], m.seed["y"])
    window.edit_menu.actions()[0].trigger()
    assert ws.current_outline(m.seed["slice"]) is None
    window.set_study(Study.load(phantom.root))
    assert len([a for a in window.help_menu.actions() if "Keyboard shortcuts" in a.text()]) == 1


def test_catalogue_lists_the_thesis_tables_and_the_study_muscles(editor, truth):
    window, ws = editor
    names = ws.catalogue.muscle_names()
    table_rows = [e for e in ws.catalogue.entries]
    assert len(table_rows) == 31
    assert sum(e["modelled"] for e in table_rows) == 26
    assert "Teres minor" in names and "Subclavius" in names
    assert all(m.name in names for m in truth.muscles)
    row = names.index("Teres minor")
    assert ws.catalogue.table.item(row, 1).text() == "Scapula"
    assert ws.catalogue.table.item(row, 2).text() == "Humerus"
    ws.catalogue.table.selectRow(row)
    assert window.document.current_muscle == "Teres minor"
    assert ws.muscle_box.currentText() == "Teres minor"


# -- the tendon colour click -------------------------------------------------------------
def propagate_down_to(qtbot, window, ws, stop):
    """Press ] until slice ``stop`` is reached or propagation stops."""
    while window.document.current_slice < stop:
        k = window.document.current_slice
        ws.view.setFocus()
        qtbot.keyClick(ws.view, Qt.Key.Key_BracketRight)
        qtbot.waitUntil(lambda: ws._long_task is None, timeout=15000)
        if window.document.current_slice == k:
            return


def tendon_cover(ws, study, own_tendon, k):
    outline = ws.current_outline(k)
    if outline is None:
        return 0.0
    return (rasterize(outline, study.shape) & own_tendon[k]).sum() / own_tendon[k].sum()


def test_tendon_colour_click_carries_the_outline_into_the_tendon(small_editor, qtbot, small_phantom_copy):
    from scipy import ndimage

    from app.workspaces.slice_editor import load_tendon_colour
    from pipeline.outline.raster import rasterize_tendon
    from pipeline.phantom.truth import load_truth

    window, ws = small_editor
    study = small_phantom_copy
    truth = load_truth(study)
    m = truth.muscle("biceps")
    own_tendon = (truth.labels == m.label) & truth.tendon
    k0 = int(m.seed["slice"])
    # the inferior end: the last slice with a plainly visible tendon, and the slice before it
    end = int(np.nonzero(own_tendon.sum(axis=(1, 2)) >= 100)[0].max())
    assert end > k0 + 2 and own_tendon[end - 1].sum() >= 100

    # without a tendon sample the outline keeps to the dark muscle and loses the tendon end
    seed_click(qtbot, window, ws, m.name, k0, m.seed["x"], m.seed["y"])
    propagate_down_to(qtbot, window, ws, end)
    assert tendon_cover(ws, study, own_tendon, end - 1) < 0.1
    assert tendon_cover(ws, study, own_tendon, end) < 0.1

    # the user clicks the middle of the light tendon on the end slice with the Tendon colour tool (K)
    window.document.set_slice(end)
    ws.set_step(1)
    ws.view.setFocus()
    qtbot.keyClick(ws.view, Qt.Key.Key_K)
    assert ws.tool == "tendon_colour"
    depth = ndimage.distance_transform_edt(np.pad(own_tendon[end], 1))[1:-1, 1:-1]
    ty, tx = np.unravel_index(int(np.argmax(depth)), depth.shape)
    count = window.document.undo_stack.count()
    qtbot.mouseClick(ws.view.viewport(), Qt.MouseButton.LeftButton, pos=view_point(ws, tx, ty))
    assert "sampled on slice" in ws.messages[-1], ws.messages[-1]
    assert window.document.undo_stack.count() == count
    assert ws.threshold_panel.tendon is not None and not ws.threshold_panel.tendon_swatch.isHidden()
    saved = json.loads((study.root / "study.json").read_text())["thresholds"]["tendon"][m.name]
    assert (saved["slice"], saved["x"], saved["y"]) == (end, int(tx), int(ty))
    assert saved["mean_lab"][0] > 55  # the tendon is light; the muscle is near L* 20
    assert ws.threshold_panel.tendon.mean_lab == pytest.approx(tuple(saved["mean_lab"]), abs=1e-3)

    # seed again and propagate: the outline now takes in the tendon of the end slices
    ws.set_tool("seed")
    seed_click(qtbot, window, ws, m.name, k0, m.seed["x"], m.seed["y"])
    propagate_down_to(qtbot, window, ws, end)
    assert window.document.current_slice == end, ws.messages[-4:]
    assert tendon_cover(ws, study, own_tendon, end - 1) > 0.8
    assert tendon_cover(ws, study, own_tendon, end) > 0.8
    marked = rasterize_tendon(ws.current_outline(end), study.shape)
    assert dice(marked, own_tendon[end]) > 0.8
    on_file = load_outlines(Study.load(study.root), m.name).slices[end]
    assert dice(rasterize(on_file, study.shape), rasterize(ws.current_outline(end), study.shape)) == 1.0
    assert on_disk(study, m.name)[str(end)]["tendon"]
    assert ws.report_table.item(ws.report_table.rowCount() - 1, 0).text() == str(end + 1)

    # the sample is the study's: a new editor on the reloaded study shows it
    reopened = open_editor(qtbot, Study.load(study.root))
    reopened.document.set_muscle(m.name)
    assert reopened.threshold_panel.tendon == ws.threshold_panel.tendon
    assert f"slice {end + 1}" in reopened.threshold_panel.tendon_label.text()
    reopened.close_workspace()

    # Clear forgets it, on disk too
    qtbot.mouseClick(ws.threshold_panel.tendon_clear_button, Qt.MouseButton.LeftButton)
    assert ws.threshold_panel.tendon is None and ws.threshold_panel.tendon_swatch.isHidden()
    assert load_tendon_colour(Study.load(study.root), m.name) == (None, {})
    assert "tendon" not in json.loads((study.root / "study.json").read_text())["thresholds"]


def test_tendon_colour_click_on_dark_muscle_changes_nothing(small_editor, qtbot, small_phantom_copy):
    from pipeline.phantom.truth import load_truth

    window, ws = small_editor
    study = small_phantom_copy
    m = load_truth(study).muscle("biceps")
    k0, x, y = int(m.seed["slice"]), m.seed["x"], m.seed["y"]
    window.document.set_muscle(m.name)
    window.document.set_slice(k0)
    # no outline or seed yet: the dark muscle is darker than any tendon
    ws.set_tool("tendon_colour")
    study_file = (study.root / "study.json").read_bytes()
    qtbot.mouseClick(ws.view.viewport(), Qt.MouseButton.LeftButton, pos=view_point(ws, x, y))
    assert "darker than tendon" in ws.messages[-1] and "Nothing changed" in ws.messages[-1]
    assert (study.root / "study.json").read_bytes() == study_file

    seed_click(qtbot, window, ws, m.name, k0, x, y)
    before = ws.current_outline(k0)
    outline_file = outlines_path(study, m.name).read_bytes()
    study_file = (study.root / "study.json").read_bytes()
    count = window.document.undo_stack.count()
    ws.set_tool("tendon_colour")
    qtbot.mouseClick(ws.view.viewport(), Qt.MouseButton.LeftButton, pos=view_point(ws, x + 2, y))
    assert "not lighter than biceps" in ws.messages[-1] and f"slice {k0 + 1}" in ws.messages[-1]
    # outside the image
    assert not ws.sample_tendon(-30.0, 5.0)
    assert "outside" in ws.messages[-1]
    qtbot.wait(50)
    assert ws.threshold_panel.tendon is None and ws.threshold_panel.tendon_swatch.isHidden()
    assert ws.current_outline(k0) == before
    assert outlines_path(study, m.name).read_bytes() == outline_file
    assert (study.root / "study.json").read_bytes() == study_file
    assert window.document.undo_stack.count() == count


def test_pipeline_slice_numbers_are_shown_from_one():
    from app.workspaces.slice_editor import one_based_message

    assert one_based_message("slice 0 is edited by hand: kept, stopped") == "slice 1 is edited by hand: kept, stopped"
    assert one_based_message("slice 3: interpolated between 2 and 5") == "slice 4: interpolated between 3 and 6"
    assert one_based_message("propagate from 7 to 15") == "propagate from 8 to 16"
    assert one_based_message("propagated (overlap 0.98, spill 0.00)") == "propagated (overlap 0.98, spill 0.00)"

"""The muscle list names each muscle once: study muscles in their catalogue rows, heads under them."""

from PySide6.QtCore import Qt

from widgets.muscle_catalogue import MuscleCatalogueWidget, match_catalogue

CATALOGUE = ["Biceps brachii", "Brachialis", "Pectoralis major", "Pectoralis minor", "Triceps brachii", "Deltoid"]
PHANTOM = ["biceps", "brachialis", "coracobrachialis", "deltoid", "triceps lateral", "triceps long", "triceps medial"]


def test_study_muscles_match_catalogue_muscles_and_their_heads():
    found = match_catalogue(CATALOGUE, [*PHANTOM, "pectoralis major clavicular", "pectoralis"])
    assert found["biceps"] == ("Biceps brachii", "")
    assert found["brachialis"] == ("Brachialis", "") and found["deltoid"] == ("Deltoid", "")
    assert found["triceps long"] == ("Triceps brachii", "long")
    assert found["pectoralis major clavicular"] == ("Pectoralis major", "clavicular")
    assert "coracobrachialis" not in found  # not in this catalogue
    assert "pectoralis" not in found  # two catalogue muscles start with it


def test_the_list_names_each_muscle_once_with_heads_under_their_muscle(qtbot):
    from app.workspaces.slice_editor import load_catalogue

    widget = MuscleCatalogueWidget(load_catalogue())
    qtbot.addWidget(widget)
    widget.set_study_muscles(PHANTOM)
    names = widget.muscle_names()
    assert len(names) == len(set(names)) == 31 + 3  # the catalogue's 31, the triceps' three heads
    shown = [widget.table.item(r, 0).text() for r in range(widget.table.rowCount())]
    assert "Biceps brachii (biceps)" in shown and "biceps" not in shown and "Biceps brachii" not in names
    t = names.index("Triceps brachii")
    assert names[t + 1 : t + 4] == ["triceps lateral", "triceps long", "triceps medial"]
    assert shown[t + 2].strip() == "long head (triceps long)"
    assert all(n in names for n in PHANTOM)
    selected = []
    widget.muscleSelected.connect(selected.append)
    rect = widget.table.visualItemRect(widget.table.item(names.index("biceps"), 0))
    widget.show()
    qtbot.waitExposed(widget)
    widget.table.scrollToItem(widget.table.item(names.index("biceps"), 0))
    rect = widget.table.visualItemRect(widget.table.item(names.index("biceps"), 0))
    qtbot.mouseClick(widget.table.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
    assert selected == ["biceps"]

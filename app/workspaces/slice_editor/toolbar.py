"""The slice editor's toolbars: the three steps, the muscle, the tools and the operations."""

from __future__ import annotations

from PySide6.QtGui import QActionGroup
from PySide6.QtWidgets import QButtonGroup, QCheckBox, QComboBox, QLabel, QToolBar, QToolButton, QVBoxLayout, QWidget

from pipeline.outline.refine import REFINEMENTS

#: Tools: name -> (button text, stroke mode of the StrokeItem or None).
TOOLS = {
    "seed": ("Seed", None),
    "tendon_colour": ("Tendon colour", None),
    "vertex": ("Vertices", None),
    "lasso_add": ("Lasso +", "lasso"),
    "lasso_subtract": ("Lasso −", "lasso"),
    "brush": ("Brush", "brush"),
    "brush_erase": ("Brush −", "brush"),
    "cut": ("Cut", "cut"),
    "tendon": ("Tendon", "lasso"),
}

STEPS = ("1  Reference", "2  Rough outline", "3  Refine")


def build_toolbar(ws) -> QWidget:
    """The step buttons, muscle chooser, tool and operation actions of the editor, as two rows; names them on ``ws``."""
    bar = QToolBar("Outline steps", ws)
    ws.step_buttons = QButtonGroup(ws)
    for i, text in enumerate(STEPS):
        button = QToolButton(bar)
        button.setText(f"Step {text}")
        button.setCheckable(True)
        ws.step_buttons.addButton(button, i)
        bar.addWidget(button)
    ws.step_buttons.idClicked.connect(ws.set_step)
    bar.addSeparator()
    bar.addWidget(QLabel(" Muscle ", bar))
    ws.muscle_box = QComboBox(bar)
    ws.muscle_box.setMinimumWidth(180)
    ws.muscle_box.setEditable(False)
    ws.muscle_box.addItems(ws.catalogue.muscle_names())
    ws.muscle_box.activated.connect(lambda i: ws.document.set_muscle(ws.muscle_box.itemText(i)))
    bar.addWidget(ws.muscle_box)
    bar.addSeparator()
    ws.show_all_box = QCheckBox("All muscles", bar)
    ws.show_all_box.setToolTip("Show every muscle's outline on this slice, each in its colour (A)")
    ws.show_all_box.toggled.connect(ws._refresh_overlays)
    ws._make_action("show_all", "All muscles", lambda: ws.show_all_box.toggle())
    bar.addWidget(ws.show_all_box)
    tools = QToolBar("Outline tools", ws)
    ws.tool_group = QActionGroup(ws)
    ws.tool_group.setExclusive(True)
    ws.tool_actions = {}
    for name, (text, _) in TOOLS.items():
        action = ws._make_action(name, text, lambda _=False, n=name: ws.set_tool(n), checkable=True)
        ws.tool_group.addAction(action)
        ws.tool_actions[name] = action
        tools.addAction(action)
    tools.addSeparator()
    ws.op_actions = {}
    for name, text, slot in (
        ("propagate_backward", "◀ Propagate", lambda: ws.propagate(-1)),
        ("propagate_forward", "Propagate ▶", lambda: ws.propagate(1)),
        ("interpolate", "Interpolate", ws.interpolate),
        *((r.name, r.label, lambda _=False, n=r.name: ws.apply_refinement(n)) for r in REFINEMENTS.values()),
        ("delete_outline", "Delete", ws.delete_outline),
    ):
        action = ws._make_action(name, text, slot)
        ws.op_actions[name] = action
        tools.addAction(action)
    ws.tools_bar = tools
    box = QWidget(ws)
    rows = QVBoxLayout(box)
    rows.setContentsMargins(0, 0, 0, 0)
    rows.setSpacing(0)
    rows.addWidget(bar)
    rows.addWidget(tools)
    return box

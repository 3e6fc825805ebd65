"""The threshold methods' registry: what a method is and how it describes its parameters.

A method is a frozen dataclass (its parameters, validated on creation) with
an ``accept`` method, registered with a :class:`ThresholdMethod` naming it and
describing each parameter (:class:`~pipeline.registry.Param`), from which the GUI builds its
sliders and the CLI its choices and help. A new method is one module in this
package that registers itself, imported by :mod:`pipeline.outline.threshold`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np

from pipeline.outline.colour import ColourReference
from pipeline.registry import Param, Registry


class Threshold(Protocol):
    """What every threshold method's dataclass offers."""

    __dataclass_fields__: ClassVar[dict[str, Any]]

    @property
    def kind(self) -> str: ...

    @property
    def needs_reference(self) -> bool: ...

    @property
    def prefilter(self) -> str: ...

    def accept(self, filtered: np.ndarray, reference: ColourReference | None) -> np.ndarray:
        """``(H, W)`` bool: the pixels of the pre-filtered image the threshold accepts."""
        ...


@dataclass(frozen=True)
class ThresholdMethod:
    """A registered threshold method.

    Attributes
    ----------
    kind : str
        Its name in files and on the command line.
    label : str
        Its name on a form.
    cls : type
        The dataclass; ``cls()`` is the method with its defaults.
    params : tuple of Param
        Its parameters other than the pre-filter.
    summary : str
        One line for the command line's help.
    """

    kind: str
    label: str
    cls: type[Any]
    params: tuple[Param, ...]
    summary: str = ""


#: The threshold methods, by kind.
THRESHOLD_METHODS: Registry[ThresholdMethod] = Registry("threshold kind")


def register_threshold(method: ThresholdMethod) -> ThresholdMethod:
    """Register ``method`` under its kind."""
    return THRESHOLD_METHODS.register(method.kind, method)

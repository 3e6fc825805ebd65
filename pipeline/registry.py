"""A registry: the named entries of one kind of extension (threshold methods,
refinement tools, export formats).

Code that offers a choice (a GUI form, a CLI option's choices and help, a
validation message) reads the registry instead of listing the entries, so an
entry added in its own module, and registered there, appears everywhere.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Generic, TypeVar

from pipeline.errors import MuscleBenchError

T = TypeVar("T")


class Registry(Generic[T]):
    """Entries of one kind, by name, in registration order.

    Parameters
    ----------
    what : str
        What an entry is, for messages (``"threshold kind"``).
    """

    def __init__(self, what: str):
        self.what = what
        self._entries: dict[str, T] = {}

    def register(self, name: str, entry: T) -> T:
        """Add ``entry`` under ``name`` and return it; a name is registered once."""
        if name in self._entries:
            raise ValueError(f"{self.what} {name!r} is already registered")
        self._entries[name] = entry
        return entry

    def unregister(self, name: str) -> None:
        """Remove the entry ``name`` (a plug-in unloaded, a test's own entry)."""
        del self._entries[name]

    def __getitem__(self, name: str) -> T:
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise MuscleBenchError(f"{self.what} must be one of {', '.join(self._entries)}, got {name!r}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._entries))

    def __len__(self) -> int:
        return len(self._entries)

    def names(self) -> tuple[str, ...]:
        """The registered names, in registration order."""
        return tuple(self._entries)

    def values(self) -> list[T]:
        """The registered entries, in registration order."""
        return list(self._entries.values())

    def items(self) -> list[tuple[str, T]]:
        return list(self._entries.items())


@dataclass(frozen=True)
class Param:
    """One numeric setting of a registered entry, as a form (a slider) and a command line show it.

    Attributes
    ----------
    name : str
        The dataclass field.
    label : str
        Its name on a form.
    lo, hi, step : float
        The range and step of its slider.
    unit : str
        Shown after the value ("px", "ΔE").
    integer : bool
        Whether the value is an integer.
    channels : int
        1, or 3 for a value per R, G, B channel.
    """

    name: str
    label: str
    lo: float
    hi: float
    step: float = 1.0
    unit: str = ""
    integer: bool = False
    channels: int = 1

    def value(self, raw: float) -> float | int:
        """A slider's or command line's number as the field's value."""
        return int(round(raw)) if self.integer else round(float(raw), 3)

"""The package's string enums: members that print, format and serialise as their text."""

from __future__ import annotations

from enum import Enum


class TextEnum(str, Enum):
    """A ``str`` enum whose ``str()`` and ``repr()`` are its value (the text reports and JSON show).

    Python 3.10 has no ``enum.StrEnum``; this is the package's one copy of that behaviour.
    """

    def __str__(self) -> str:
        return str(self.value)

    def __repr__(self) -> str:
        return repr(self.value)

"""How names and values are written: in clingo, and as the user wrote them."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from fractions import Fraction

from .symbols import Symbols, Value
from .syntax import Name, Number, Term


def clingo_name(name: str) -> str:
    """An object's clingo constant: its name with a lowercase first letter."""
    return name[0].lower() + name[1:] if name[0].isupper() else name


def number_text(value: Fraction) -> str:
    """A number as clingo reads it: an integer, or the string of a fraction ("1/3")."""
    return str(value.numerator) if value.denominator == 1 else f'"{value.numerator}/{value.denominator}"'


def known_note(names: Mapping[str, object] | Sequence[str]) -> str:
    """` (declared: a, b)` for a note that lists what is declared."""
    listed = sorted(names)
    return f" (declared: {', '.join(listed)})" if listed else ""


def shown_value(value: Value, symbols: Symbols) -> str:
    """A value as the user wrote it: true/false, the object's declared name, a number."""
    if isinstance(value, Fraction):
        return str(value)
    if value in ("t", "f"):
        return "true" if value == "t" else "false"
    written = next((w for w, c in symbols.object_names.items() if c == value), None)
    return written if written is not None else value


def value_text(value: Value) -> str:
    """A ground object as clingo text."""
    if isinstance(value, Fraction):
        return number_text(value)
    return value


def written_name(term: Term) -> str:
    """A term as the user wrote it."""
    if isinstance(term, Name):
        return term.name if not term.arguments else f"{term.name}({', '.join(written_name(a) for a in term.arguments)})"
    if isinstance(term, Number):
        return str(term.value)
    return "NA"


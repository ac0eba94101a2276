"""Markdown tables for the studies, as generated regions (``outputs.doc_regions``): every
number is a ``Num``, so ``--check-markdown`` holds a documented copy to a fresh run."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from aafo_bench.outputs.doc_regions import Line, Num


def ratio(a: float | None, b: float | None) -> float | None:
    """``a / b``, or None when either is missing (a failed run) or ``b`` is 0."""
    return a / b if a is not None and b else None


def mrad(x: float | None) -> float | None:
    """Radians as 1e-3 rad, None kept."""
    return None if x is None else x * 1e3


def within(*pairs: tuple[float | None, float]) -> bool:
    """Every ``(value, bound)`` has a value at most its bound (a missing value is not)."""
    return all(v is not None and v <= bound for v, bound in pairs)


def cell(value: Any, spec: str = ".3g") -> str | Num:
    """A cell: a number as a ``Num`` in ``spec``, a bool as yes/no, None as "-"."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "**no**"
    if isinstance(value, float | int):
        return Num(float(value), spec)
    return str(value)


def markdown(
    columns: Sequence[tuple[str, Callable[[dict], Any], str]], rows: Sequence[dict]
) -> list[Line]:
    """A table: ``columns`` are ``(heading, row -> value, format spec)``."""
    lines: list[Line] = [("| " + " | ".join(h for h, _, _ in columns) + " |",)]
    lines.append(("|" + "---|" * len(columns),))
    for r in rows:
        parts: list = ["| "]
        for k, (_, get, spec) in enumerate(columns):
            parts += [" | "] if k else []
            parts.append(cell(get(r), spec))
        parts.append(" |")
        lines.append(tuple(parts))
    return lines


def heading(text: str) -> list[Line]:
    """A heading and the blank line after it."""
    return [(text,), ("",)]

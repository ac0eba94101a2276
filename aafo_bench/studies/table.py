"""Markdown tables for the studies, as generated regions (``outputs.doc_regions``): every
number is a ``Num``, so ``--check-markdown`` holds a documented copy to a fresh run."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from aafo_bench.outputs.doc_regions import Line, Num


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

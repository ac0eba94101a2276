"""Generated regions of markdown files, and how a documented one is checked against a fresh one.

A region is the text between the lines ``<!-- reproduce NAME -->`` and
``<!-- /reproduce NAME -->`` (each a line of its own, so that a marker quoted in a
sentence is none) in a markdown file (README.md, docs/table1.md, ...). ``aafo-bench reproduce TABLE
--markdown-into FILE...`` rewrites the regions named ``TABLE`` or ``TABLE SECTION`` and
nothing else; ``--check-markdown FILE...`` compares them with a fresh computation.

A region is built as lines of parts: literal text and ``Num`` (a value, how it is printed,
and how far a documented copy of it may be off). The check matches each documented line
against the fresh line's text with every number left open, then holds each documented
number to the fresh value: ``|documented - fresh| <= tol * |fresh| + slack + half a unit
of the documented number's last digit`` (the rounding of the printed figure).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

NUMBER = r"(-?\d+(?:\.\d+)?(?:e[-+]?\d+)?)"
_MARK = re.compile(r"^<!-- (/?)reproduce ([a-z0-9][a-z0-9 ]*?) -->[ \t]*$", re.MULTILINE)


@dataclass(frozen=True)
class Num:
    """A number in a generated region.

    Attributes:
        value: the number.
        fmt: a format spec (``".2f"``) or a function of the value giving its text.
        tol: relative tolerance of the check (None: the check's own, ``--tolerance``).
        slack: an absolute allowance besides it (a count: the items near their threshold).
    """

    value: float
    fmt: str | Callable[[float], str] = ".3g"
    tol: float | None = None
    slack: float = 0.0

    def text(self) -> str:
        return self.fmt(self.value) if callable(self.fmt) else format(self.value, self.fmt)


Line = tuple  # of str and Num


def render(lines: list[Line]) -> str:
    """The region's markdown."""
    return "\n".join("".join(p if isinstance(p, str) else p.text() for p in ln) for ln in lines)


def find(text: str, where: str = "") -> dict[str, tuple[int, int]]:
    """Each region of ``text``: name -> (start, end) of its body (between the markers).

    Raises:
        ValueError: a marker without its pair, nested or repeated regions (naming ``where``).
    """
    out: dict[str, tuple[int, int]] = {}
    open_name, open_end = None, 0
    for m in _MARK.finditer(text):
        closing, name = m.group(1) == "/", m.group(2)
        line = text.count("\n", 0, m.start()) + 1
        if not closing:
            if open_name is not None:
                raise ValueError(f"{where}:{line}: region {name!r} opens inside {open_name!r}")
            if name in out:
                raise ValueError(f"{where}:{line}: a second region {name!r}")
            open_name, open_end = name, m.end()
        elif name != open_name:
            raise ValueError(f"{where}:{line}: closes region {name!r}, which is not open")
        else:
            out[name] = (open_end, m.start())
            open_name = None
    if open_name is not None:
        raise ValueError(f"{where}: region {open_name!r} is never closed")
    return out


def rewrite(text: str, fresh: dict[str, str], where: str = "") -> str:
    """``text`` with the body of every region named in ``fresh`` replaced, the rest as it was."""
    spans = sorted((s, e, n) for n, (s, e) in find(text, where).items() if n in fresh)
    out, at = [], 0
    for start, end, name in spans:
        out += [text[at:start], "\n\n", fresh[name].strip("\n"), "\n\n"]
        at = end
    return "".join([*out, text[at:]])


def body(text: str, name: str, where: str = "") -> str:
    start, end = find(text, where)[name]
    return text[start:end].strip("\n")


def _half_unit(token: str) -> float:
    """Half a unit of the last digit printed: '0.38' -> 0.005, '101' -> 0.5, '1.6e-05' -> 5e-7."""
    mantissa, _, exp = token.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (int(exp or 0) - decimals)


def _where(line: str, at: int, header: list[str]) -> str:
    """Where a position of a line is, for a person: the row's first cell and the column."""
    if not line.startswith("|"):
        return "text"
    cells = [c.strip() for c in line.strip("|").split("|")]
    k = line.count("|", 0, at) - 1
    column = header[k] if 0 <= k < len(header) else f"column {k}"
    return f"row {cells[0]!r}, {column!r}"


def compare(documented: str, lines: list[Line], tol: float, where: str = "") -> list[str]:
    """What differs between a documented region and a fresh one: one line per difference."""
    doc = documented.strip("\n").splitlines()
    fresh = render(lines).splitlines()
    if len(doc) != len(fresh):
        return [f"{where}: {len(doc)} lines documented, {len(fresh)} fresh; regenerate it"]
    problems, header = [], []
    for k, (got, parts, new) in enumerate(zip(doc, lines, fresh, strict=True), start=1):
        if got.startswith("|---") and k > 1:  # the line above is the table's header
            header = [c.strip() for c in doc[k - 2].strip("|").split("|")]
        pattern = "".join(re.escape(p) if isinstance(p, str) else NUMBER for p in parts)
        m = re.fullmatch(pattern, got)
        if m is None:
            problems.append(f"{where}, line {k}: documented {got!r}, fresh {new!r}")
            continue
        nums = [p for p in parts if not isinstance(p, str)]
        for g, num in enumerate(nums, start=1):
            token, v = m.group(g), num.value
            d = float(token)
            rel = tol if num.tol is None else num.tol
            allowed = rel * abs(v) + num.slack + _half_unit(token)
            if not math.isfinite(v) or abs(d - v) > allowed:
                problems.append(
                    f"{where}, line {k}, {_where(got, m.start(g), header)}: documented {token}, "
                    f"fresh {num.text()} ({v:.6g}), allowed +-{allowed:.3g}"
                )
    return problems

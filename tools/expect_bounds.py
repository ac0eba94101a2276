"""Write the shipped scenarios' `expect:` gates from a fresh run: 1.25 x ours, 2 s.f. up.

    aafo-bench run scenarios/table1 scenarios/table2 --out DIR --no-record --quiet
    python tools/expect_bounds.py DIR scenarios/table1 scenarios/table2

For every scenario file in the folders, each `expect:` line of the form
``  rmse_rad: {max: X}`` or ``  mean_abs_current_a: {max: X}`` gets X = 1.25 x the value
in ``DIR/<name>/metrics.json`` (a replicated scenario's mean), rounded up to two
significant figures; nothing else of the file changes (comments, order, the four-bar's
physical closure bound). A gate is a regression gate, not a claim: 1.25 x leaves room for
another machine's rounding and a deliberate change of a few per cent, and
``tests/test_expect_bounds.py`` holds every shipped gate to this rule. Needs the package
installed (``pip install -e .``).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

from aafo_bench.outputs.doc_tables import runs_from
from aafo_bench.outputs.files import write_text_atomic
from aafo_bench.scenario.loader import InputError, load_scenario

FACTOR = 1.25
GATED = ("rmse_rad", "mean_abs_current_a")  # the tables' metrics; the closure bound is physics


def gate(value: float) -> float:
    """``FACTOR x value`` rounded up to two significant figures."""
    x = FACTOR * value
    unit = 10.0 ** (math.floor(math.log10(x)) - 1)
    return math.ceil(round(x / unit, 9)) * unit


def text(bound: float) -> str:
    """Two significant figures as the files write them: 0.012, 0.0010, 0.25."""
    digits = max(0, 1 - math.floor(math.log10(bound)))
    return f"{bound:.{digits}f}"


def rewrite(path: Path, metrics: dict) -> tuple[str, list[str]]:
    """The file's text with its gated bounds replaced, and what changed."""
    src, changed = path.read_text(), []
    for key in GATED:
        pattern = re.compile(rf"^(\s+{key}: \{{max: )([^}}]+)(\}})", re.MULTILINE)
        match = pattern.search(src)
        if match is None:
            continue
        new = gate(metrics[key])
        if not math.isclose(float(match.group(2)), new, rel_tol=1e-9):
            changed.append(f"{path}: {key} {match.group(2)} -> {text(new)}")
            src = src[: match.start(2)] + text(new) + src[match.end(2) :]
    return src, changed


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", type=Path, help="a run's --out folder")
    ap.add_argument("folders", type=Path, nargs="+", help="scenario folders to rewrite")
    args = ap.parse_args()
    paths = [p for folder in args.folders for p in sorted(folder.glob("*.yaml"))]
    try:  # each run must be of the scenario as its file now reads
        runs = runs_from(args.runs, [load_scenario(p) for p in paths])
    except InputError as exc:
        sys.stderr.write(f"{exc}\n")
        return 2
    for path, metrics in zip(paths, runs, strict=True):  # every run read before any write
        src, changed = rewrite(path, metrics)
        if changed:
            write_text_atomic(path, src)
            print("\n".join(changed))
    return 0


if __name__ == "__main__":
    sys.exit(main())

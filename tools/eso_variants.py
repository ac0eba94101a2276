"""Regenerate docs/table1.md's observer variants (D2): Table 1's ESO rows under four observers.

    python tools/eso_variants.py docs/table1.md              # 4 x reproduce table1, minutes
    python tools/eso_variants.py docs/table1.md --check      # compare instead of writing
    python tools/eso_variants.py docs/table1.md --json DIR   # keep (or reuse) DIR/<k>.json

Each variant is `aafo-bench reproduce table1 --set ...` on the shipped scenarios; the table
goes between `<!-- reproduce eso variants -->` and `<!-- /reproduce eso variants -->` and
nothing else of the file changes. `--check` holds every documented number to the fresh one
as `reproduce --check-markdown` does (1 % relative beyond the printed rounding; exit 1 when
one is off). Needs the package installed (``pip install -e .``). CI does not run it: it
is four times Table 1's runs.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from aafo_bench.outputs.doc_regions import Num, body, compare, find, render, rewrite
from aafo_bench.outputs.doc_tables import cell_text

ROOT = Path(__file__).resolve().parents[1]

REGION = "eso variants"
VARIANTS = (  # column, --set overrides
    ("Han's fal, 10 kHz (shipped)", ()),
    ("linear, 10 kHz", ("eso.alphas=[1,1,1]",)),
    ("Han's fal, 200 Hz", ("eso.rate_hz=200",)),
    ("linear, 200 Hz (paper's rate)", ("eso.alphas=[1,1,1]", "eso.rate_hz=200")),
)


def run_variants(folder: Path) -> list[list[dict]]:
    """Each variant's reproduce rows, run unless ``folder/<k>.json`` is there."""
    out = []
    for k, (_, sets) in enumerate(VARIANTS):
        path = folder / f"{k}.json"
        if not path.exists():
            cmd = [sys.executable, "-m", "aafo_bench", "reproduce", "table1", "--quiet"]
            cmd += [x for s in sets for x in ("--set", s)] + ["--json", str(path)]
            subprocess.run(cmd, cwd=ROOT, check=False)  # a failed run is a "failed" cell
        out.append(json.loads(path.read_text())["rows"])
    return out


def region(variants: list[list[dict]]) -> list[tuple]:
    """The table: ESO rows, the paper's value and each variant's ours (ratio), 1e-3 rad;
    then per variant the range of ours / paper under disturbance."""
    head = " | ".join(name for name, _ in VARIANTS)
    lines: list[tuple] = [
        (f"| controller | disturbance | paper | {head} |",),
        ("|---" * (3 + len(VARIANTS)) + "|",),
    ]
    cells = [{(r["controller"], r["disturbance"]): r for r in rows} for rows in variants]
    keys = [k for k in cells[0] if "+ESO" in k[0]]
    for c, d in keys:
        parts: list = [f"| {c} | {d} | ", Num(cells[0][(c, d)]["paper"] * 1e3, cell_text, 0.0)]
        for v in cells:
            r = v[(c, d)]
            if r["ours"] is None:
                parts.append(" | failed")
            else:
                parts += [" | ", Num(r["ours"] * 1e3, cell_text), " (", Num(r["ratio"], ".2f"), ")"]
        lines.append((*parts, " |"))
    lines.append(("",))
    for (name, _), v in zip(VARIANTS, cells, strict=True):
        parts = [f"* {name}, ours / paper when disturbed:"]
        for k, family in enumerate(("PD+ESO", "MPC+ESO")):
            ratios = [
                r["ratio"]
                for (c, d), r in v.items()
                if c.startswith(family) and d != "none" and r["ratio"] is not None
            ]
            parts += [
                f"{';' * k} {family} rows ",
                Num(min(ratios), ".2f"),
                " to ",
                Num(max(ratios), ".2f"),
            ]
        lines.append((*parts, "."))
    return lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("doc", type=Path, help="the markdown file holding the region")
    p.add_argument("--check", action="store_true", help="compare instead of writing")
    p.add_argument("--json", type=Path, default=None, metavar="DIR", help="keep/reuse the runs")
    p.add_argument("--tolerance", type=float, default=0.01, metavar="REL")
    args = p.parse_args(argv)
    text = args.doc.read_text(encoding="utf-8")
    if REGION not in find(text, str(args.doc)):  # before anything runs
        sys.stderr.write(f"{args.doc}: no region <!-- reproduce {REGION} -->\n")
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.json or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        lines = region(run_variants(folder))
    if args.check:
        problems = compare(body(text, REGION), lines, args.tolerance, f"{args.doc}: {REGION}")
        print("\n".join(f"differs: {x}" for x in problems) or f"{args.doc}: {REGION} agrees")
        return 1 if problems else 0
    args.doc.write_text(rewrite(text, {REGION: render(lines)}, str(args.doc)), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())

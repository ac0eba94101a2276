"""``report``: figures and tables from run folders, and from sweep folders."""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path

from aafo_bench.cli.common import add_out, add_quiet, check_outputs, output_problems
from aafo_bench.scenario.loader import InputError

EPILOG = """\
examples:
  aafo-bench report runs/                       one PNG per run, table1.md/table2.md if complete
  aafo-bench report sweeps/pd_gains --out rep/  sweep_<metric>.png per metric and sweep.md
  aafo-bench report sweeps/plant_error --metric rmse_rad --metric timing_us.mpc.mean \\
      --mark PME1:plant.true_inertia_scale=1.33,plant.true_damping_scale=1
"""


def add_parsers(sub) -> None:
    """The ``report`` sub-command."""
    p_report = sub.add_parser(
        "report",
        help="PNG figures of runs (like the paper's Figs. 7 and 10) and of sweeps; "
        "tables as markdown",
        description=textwrap.fill(
            "Draw one PNG per run from its samples.npz and metrics.json: reference "
            "against actual angle, tracking error, estimated against true disturbance, motor "
            "current (or torque). RUN_DIR is a run folder (DIR/<name>), a sweep folder (with "
            "sweep.json and sweep.csv) or a folder searched for them. Each run's figure is "
            "named by its folder: DIR/<folder>.png, or its path below RUN_DIR for nested runs. "
            "When the runs of a paper table's shipped scenarios hold every cell of the table, "
            "also write <table>.md from them (naming any run whose scenario.json is not its "
            "shipped scenario, with the keys that differ). A sweep folder gives "
            "sweep_<metric>.png per "
            "metric (each metric against each swept key: medians and 10-90 % bands over seeds "
            "and Monte Carlo samples, failed points as crosses) and sweep.md, its table "
            "(in DIR/<sweep folder>/ when several sweeps are given).",
            88,
        ),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p_report.add_argument("paths", nargs="+", type=Path, metavar="RUN_DIR")
    add_out(p_report, Path("reports"), "output folder (default: reports)")
    p_report.add_argument(
        "--metric", dest="metrics", action="append", default=[], metavar="NAME",
        help="for sweeps: a column of sweep.csv to draw (repeatable; default rmse_rad, "
        "max_abs_error_rad, mean_abs_torque_nm and, where present, mean_abs_current_a and "
        "peak_spring_torque_nm)",
    )  # fmt: skip
    p_report.add_argument(
        "--mark", dest="marks", action="append", default=[], metavar="LABEL:KEY=V[,KEY=V]",
        help="for sweeps: a named point of the swept keys drawn on every figure (repeatable), "
        "e.g. PME2:plant.true_inertia_scale=0.67,plant.true_damping_scale=0.5",
    )  # fmt: skip
    add_quiet(p_report)


class _Files(dict):
    """The files to write, each from one source: a second source for a path is refused."""

    def __init__(self) -> None:
        super().__init__()
        self.source: dict[Path, str] = {}

    def put(self, path: Path, data: bytes, source: str) -> None:
        if path in self:
            raise InputError(
                f"{source} and {self.source[path]} would both be written to {path} "
                "(report them into separate --out folders)"
            )
        self[path], self.source[path] = data, source


def _sweeps(found, args, files: _Files) -> list[str]:
    """Draw every sweep into ``files``; the problems reading them, one line each."""
    from aafo_bench.outputs import sweep_report
    from aafo_bench.outputs.report_paths import sweep_dirs
    from aafo_bench.outputs.sweep_data import read_sweep

    marks = [sweep_report.parse_mark(text) for text in args.marks]
    problems, read = [], []
    for folder, _ in found.sweeps:
        try:
            sweep = read_sweep(folder)
            sweep_report.check(sweep, args.metrics, marks)
            read.append(sweep)
        except InputError as exc:
            problems.append(str(exc))
    if problems:
        return problems
    outs = sweep_dirs(found.sweeps, args.out)
    for sweep, (folder, _), out in zip(read, found.sweeps, outs, strict=True):
        metrics = args.metrics or sweep.metrics()
        for path, data in sweep_report.outputs(sweep, metrics, marks, out, str(folder)).items():
            files.put(path, data, f"sweep {folder}")
    return []


def cmd_report(args) -> int:
    """Read and check every run and sweep, draw everything, check the outputs, and only
    then write: anything that cannot be read or drawn leaves nothing written (exit 2)."""
    from aafo_bench.outputs.files import write_bytes_atomic
    from aafo_bench.outputs.report import (
        figure_png,
        load_runs,
        table_notes,
        table_problems,
        table_texts,
    )
    from aafo_bench.outputs.report_paths import discover, figure_paths

    check_outputs(args)
    found = discover(args.paths)
    if (args.metrics or args.marks) and not found.sweeps:
        flag = "--metric" if args.metrics else "--mark"
        raise InputError(
            f"{flag}: applies to sweep folders (with sweep.json and sweep.csv); "
            "there is none among the paths"
        )
    files = _Files()
    problems = _sweeps(found, args, files)
    runs = [run for run, _ in found.runs]
    try:
        loaded = load_runs(runs)  # every run readable before anything is drawn or written
    except InputError as exc:
        problems.append(str(exc))
    if problems:
        raise InputError("\n".join(problems))
    for run, path, (metrics, samples) in zip(
        runs, figure_paths(found.runs, args.out), loaded, strict=True
    ):
        files.put(path, figure_png(metrics, samples), f"run {run}")
    results = [metrics for metrics, _ in loaded]
    notes = table_notes(runs, results)
    for path, text in table_texts(results, args.out, notes).items():
        files.put(path, text.encode("utf-8"), "the paper table's runs")
    problems = output_problems([(str(path), path, "file") for path in files])
    if problems:
        raise InputError("\n".join(problems))
    for path, data in files.items():
        write_bytes_atomic(path, data)
        if not args.quiet:
            print(path)
    if not args.quiet:
        for table, why in table_problems(results).items():
            print(f"no {table}.md: {why}", file=sys.stderr)
    for table, lines in notes.items():  # a warning even with --quiet: the table is not the paper's
        for line in lines:
            print(f"aafo-bench: warning: {table}.md: not run as shipped: {line}", file=sys.stderr)
    return 0

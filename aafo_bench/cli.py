"""The ``aafo-bench`` command line.

Exit codes: 0 success, 2 invalid input (one message naming file, key and value; nothing
written). Anything else is a bug and shows its traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from aafo_bench import __version__
from aafo_bench.loader import InputError, load_all

EPILOG = """\
examples:
  aafo-bench run scenarios/table1/mpc_eso__gait.yaml
  aafo-bench run scenarios/table1 --out runs --set eso.alphas=[1,1,1]
  aafo-bench reproduce table1 --json table1.json

A scenario is a YAML file of plain data; every controller setting has the paper's value as
its default. See README.md for the fields, and docs/decisions.md for what the paper leaves
open.
"""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse exits 2 too; keep it to one line
        self.print_usage(sys.stderr)
        sys.stderr.write(f"aafo-bench: error: {message}\n")
        sys.exit(2)


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario field in every scenario, e.g. --set eso.rate_hz=200 "
        "(repeatable; VALUE is read as YAML)",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="worker processes (default: one per core)",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="aafo-bench",
        description="MuJoCo co-simulation testbench for active ankle-foot orthosis "
        "controllers: the MPC+ESO and PD+ESO of DeBoer, Hosseini & Rossa (2023).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"aafo-bench {__version__}")
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_Parser
    )

    p_run = sub.add_parser(
        "run",
        help="run scenario files and write DIR/<name>/metrics.json",
        description="Run scenarios. PATH is a YAML file or a folder of them. Every file is "
        "validated before anything runs. For each scenario, DIR/<name>/metrics.json holds "
        "rmse_rad, max_abs_error_rad, sim_time_s, wall_time_s and per-call controller "
        "timing_us (mean, std, max).",
    )
    p_run.add_argument("paths", nargs="+", type=Path, metavar="PATH")
    p_run.add_argument(
        "--out",
        type=Path,
        default=Path("runs"),
        metavar="DIR",
        help="output folder (default: runs)",
    )
    p_run.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="override duration_s (and clip metrics.settle_s) for quick looks",
    )
    _add_common(p_run)

    p_rep = sub.add_parser(
        "reproduce",
        help="regenerate a table of the paper beside the paper's values",
        description="Run every scenario of a paper table and print, per cell, our value, "
        "the paper's, and their ratio.",
    )
    p_rep.add_argument("table", choices=["table1"], help="which table")
    p_rep.add_argument(
        "--json", type=Path, default=None, metavar="FILE", help='write {"rows": [...]} to FILE'
    )
    p_rep.add_argument(
        "--scenarios",
        type=Path,
        default=None,
        metavar="DIR",
        help="scenario folder (default: the shipped scenarios/<table>)",
    )
    p_rep.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="also write each run's metrics.json under DIR",
    )
    _add_common(p_rep)
    return parser


def _load_with_duration(paths, overrides, duration):
    """Load scenarios; ``--duration`` shortens each run (a settle_s past the end becomes 0)."""
    scenarios = load_all(paths, overrides)
    if duration is None:
        return scenarios
    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"--duration: must be a positive number of seconds (got {duration!r})")
    out = []
    for sc in scenarios:
        data = sc.model_dump()
        data["duration_s"] = duration
        if data["metrics"]["settle_s"] >= duration:
            data["metrics"]["settle_s"] = 0.0
        out.append(type(sc).model_validate(data))
    return out


def _check_outputs(args) -> None:
    """Refuse output paths that cannot be written, before anything runs."""
    out = getattr(args, "out", None)
    if out is not None and out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
    json_path = getattr(args, "json", None)
    if json_path is not None and json_path.is_dir():
        raise InputError(f"--json {json_path}: is a folder, expected a file name")


def cmd_run(args) -> int:
    from aafo_bench.execute import run_many, summary_line

    scenarios = _load_with_duration(args.paths, args.overrides, args.duration)
    _check_outputs(args)
    t0 = time.perf_counter()
    n = len(scenarios)
    if not args.quiet:
        print(f"running {n} scenario{'s' * (n != 1)} -> {args.out}/", flush=True)
    for k, (_, metrics) in enumerate(run_many(scenarios, args.out, args.jobs), start=1):
        if not args.quiet:
            print(summary_line(k, n, metrics, t0), flush=True)
    return 0


def cmd_reproduce(args) -> int:
    from aafo_bench.execute import run_many, summary_line, write_json_atomic
    from aafo_bench.reproduce import check_grid, format_table, rows, timing_rows
    from aafo_bench.resources import scenarios_dir

    folder = args.scenarios or scenarios_dir() / args.table
    scenarios = load_all([folder], args.overrides)
    check_grid(args.table, scenarios)
    _check_outputs(args)
    t0 = time.perf_counter()
    results: list[dict] = [{}] * len(scenarios)
    for k, (i, metrics) in enumerate(run_many(scenarios, args.out, args.jobs), start=1):
        results[i] = metrics
        if not args.quiet:
            print(summary_line(k, len(scenarios), metrics, t0), file=sys.stderr, flush=True)
    table_rows = rows(args.table, results)
    t_rows = timing_rows(results)
    if not args.quiet:
        print(format_table(args.table, table_rows, t_rows))
        print(f"\n{len(scenarios)} scenarios in {time.perf_counter() - t0:.1f} s")
    if args.json is not None:
        write_json_atomic(
            args.json,
            {
                "table": args.table,
                "rows": table_rows,
                "timing_us": t_rows,
                "overrides": args.overrides,
            },
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "run":
            return cmd_run(args)
        return cmd_reproduce(args)
    except InputError as exc:
        sys.stderr.write(f"aafo-bench: error: {exc}\n")
        return 2


if __name__ == "__main__":
    sys.exit(main())

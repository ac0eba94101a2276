"""``bench``: what the controllers and the co-simulation cost on this machine."""

from __future__ import annotations

from pathlib import Path

from aafo_bench.cli.common import (
    add_duration,
    add_plugin,
    add_set,
    check_outputs,
    load_plugins,
    load_with_duration,
)
from aafo_bench.scenario.loader import InputError


def add_parsers(sub) -> None:
    """The ``bench`` sub-command."""
    p_bench = sub.add_parser(
        "bench",
        help="measure controller and co-simulation speed on this machine",
        description="A benchmark, not a test. Measures per-solve MPC time (the paper's "
        "solver, N 5, M 3, 50 iterations, on the states of a Table 1 run; compiled kernel and "
        "Python reference), per-update ESO and PD time, the paper solver's optimality gap "
        "against the exact solver, the co-simulation wall time of a Table 1 and a Table 2 "
        "scenario over bare MuJoCo stepping of the same model, and the time to regenerate "
        "Table 1 and Table 2 on every core. Prints them beside the paper's C++ figures and "
        "the targets. Method: per-call timings run pinned to one core, with BLAS on one "
        "thread and the garbage collector paused; each MPC stage is solved 3 times (the "
        "headline takes the fastest, the every-call row keeps all); each overhead ratio is "
        "the median of 5 interleaved co-simulation / bare pairs. Takes about 35 s on 2 "
        "cores (--quick: about 6 s). With --scenario, the per-call times are those of the "
        "runs themselves (garbage collector on, as in metrics.json). See "
        "docs/performance.md.",
    )
    p_bench.add_argument(
        "--json", type=Path, default=None, metavar="FILE", help="write the measurements to FILE"
    )
    p_bench.add_argument(
        "--markdown",
        type=Path,
        default=None,
        metavar="FILE",
        help="also write the results as markdown, laid out as the README's Speed section "
        "(not with --scenario)",
    )
    p_bench.add_argument(
        "--quick", action="store_true", help="fewer samples, no table regeneration (a smoke run)"
    )
    p_bench.add_argument(
        "--plot",
        type=Path,
        default=None,
        metavar="FILE",
        help="also draw the benchmark as a PNG: MPC solve times beside the paper's, the "
        "optimality gap's distribution, the overhead ratios (not with --scenario)",
    )
    p_bench.add_argument(
        "--compare",
        type=Path,
        default=None,
        metavar="OLD_JSON",
        help="also print each headline figure beside the same figure in OLD_JSON (an earlier "
        "--json) and their ratio: before and after a change",
    )
    p_bench.add_argument(
        "--scenario",
        type=Path,
        nargs="+",
        default=None,
        metavar="PATH",
        help="instead of the paper's set, measure these scenarios (files or folders): each "
        "one's co-simulation overhead over bare MuJoCo and its controllers' per-call time "
        "against their budget (their period)",
    )
    add_plugin(p_bench)
    add_set(p_bench, "with --scenario: override a field in every scenario (repeatable; YAML value)")
    add_duration(p_bench, "with --scenario: run S seconds")


def _read_bench_json(path: Path) -> dict:
    """An earlier ``bench --json``, checked before anything runs (``outputs.run_files``)."""
    from aafo_bench.outputs.run_files import read_json

    try:
        data = read_json(path)
    except InputError as exc:
        raise InputError(f"--compare {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("mpc_solve_us"), dict):
        raise InputError(f"--compare {path}: not a `bench --json` result (no mpc_solve_us)")
    return data


def _measured(fn, *args, **kw):
    """``fn(*args, **kw)``; a file the measurements themselves must write (numba's cache
    of a kernel compiled for the first time, on a full disk) is a failure, exit 1."""
    from aafo_bench.outputs.files import OutputError
    from aafo_bench.text import safe

    try:
        return fn(*args, **kw)
    except OSError as exc:
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        why = exc.strerror or str(exc)
        raise OutputError(safe(f"bench failed: cannot write{where}: {why}")) from None
    except RuntimeError as exc:  # a measurement's own run failed (an external client's)
        raise OutputError(safe(f"bench failed: {exc}")) from None


def cmd_bench(args) -> int:
    from aafo_bench.bench.format import format_bench, format_scenarios
    from aafo_bench.bench.measure import run_bench
    from aafo_bench.outputs.files import write_json_atomic

    check_outputs(args)
    if args.scenario is None and (args.overrides or args.duration is not None or args.plugins):
        raise InputError(
            "--set, --duration and --plugin need --scenario (the paper's set is fixed)"
        )
    if args.scenario is not None and (
        args.plot is not None or args.compare is not None or args.markdown is not None
    ):
        raise InputError("--plot, --compare and --markdown are for the paper's set, not --scenario")
    before = _read_bench_json(args.compare) if args.compare is not None else None
    if args.scenario is not None:
        from aafo_bench.bench.measure import bench_scenarios

        # every file is checked before anything runs
        load_plugins(args)
        scenarios, files = load_with_duration(args.scenario, args.overrides, args.duration)
        for f, sc in zip(files, scenarios, strict=True):
            if sc.duration_s < 1.0 / sc.controller.rate_hz:
                raise InputError(
                    f"{f}: duration_s = {sc.duration_s:g} s is shorter than one controller "
                    f"period ({1.0 / sc.controller.rate_hz:g} s): nothing to measure"
                )
        result = _measured(bench_scenarios, scenarios, quick=args.quick)
        print(format_scenarios(result))
    else:
        result = _measured(run_bench, args.quick)
        print(format_bench(result))
        if args.plot is not None:
            from aafo_bench.bench.plot import write_bench_figure

            write_bench_figure(args.plot, result)
        if args.markdown is not None:
            from aafo_bench.bench.format import format_markdown
            from aafo_bench.outputs.files import write_text_atomic

            write_text_atomic(args.markdown, format_markdown(result))
        if before is not None:
            from aafo_bench.bench.format import compare_bench

            print(f"\ncompared with {args.compare}:")
            print(compare_bench(before, result))
    if args.json is not None:
        write_json_atomic(args.json, result)
    return 0

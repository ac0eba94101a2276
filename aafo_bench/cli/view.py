"""``view``: the rerun viewer on recordings."""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path

from aafo_bench.cli.common import viewer_exit
from aafo_bench.scenario.loader import InputError
from aafo_bench.text import safe

WEB_PORT = 9090  # rerun's own defaults: the web viewer's page and its gRPC stream
GRPC_PORT = 9876


def add_parsers(sub) -> None:
    """The ``view`` sub-command."""
    p_view = sub.add_parser(
        "view",
        help="open the rerun viewer on a recording or a run folder (--web: in a browser)",
        description="Open the rerun viewer (the `rerun` executable shipped with rerun-sdk) "
        "on PATH: a .rrd file, a run folder (DIR/<name>/recording.rrd) or a folder of runs "
        "(all their recordings). On a machine without a display, --web serves rerun's web "
        "viewer instead and prints the address to open in a browser (Ctrl-C stops it).",
    )
    p_view.add_argument("paths", nargs="+", type=Path, metavar="PATH")
    p_view.add_argument(
        "--dry-run", action="store_true", help="print the viewer's command line, do not start it"
    )
    p_view.add_argument(
        "--web", action="store_true",
        help="serve rerun's web viewer over HTTP and print its URL, for a headless machine",
    )  # fmt: skip
    p_view.add_argument("--port", type=int, default=WEB_PORT, metavar="N",
                        help=f"with --web: the web page's port (default {WEB_PORT})")  # fmt: skip
    p_view.add_argument(
        "--grpc-port", type=int, default=GRPC_PORT, metavar="N",
        help=f"with --web: the port the recordings are streamed from (default {GRPC_PORT})",
    )  # fmt: skip
    p_view.add_argument(
        "--bind", default="127.0.0.1", metavar="ADDRESS",
        help="with --web: the address to listen on (default 127.0.0.1, this machine only; "
        "0.0.0.0 for every interface)",
    )  # fmt: skip


def _recordings(paths: list[Path]) -> tuple[list[Path], list[Path]]:
    """The .rrd files a ``view`` PATH names: a file, a run folder, or a folder of runs; and
    the runs of a folder of runs that have no recording (run with --no-record).

    Raises:
        InputError: a path that names no recording, or a file that is not one.
    """
    from aafo_bench.loop.execute import RECORDING
    from aafo_bench.outputs.run_files import check_recording

    files: list[Path] = []
    skipped: list[Path] = []
    problems = []
    for p in paths:
        if p.is_file():
            if p.suffix != ".rrd":
                problems.append(f"{p}: not a rerun recording (expected a .rrd file)")
            files.append(p)
        elif p.is_dir():
            if (p / RECORDING).is_file():
                found = [p / RECORDING]
            else:  # a folder of runs: those without a recording are skipped, and said so
                runs = sorted(d for d in p.iterdir() if (d / "metrics.json").is_file())
                found = sorted(d / RECORDING for d in p.iterdir() if (d / RECORDING).is_file())
                if found:
                    skipped += [d for d in runs if not (d / RECORDING).is_file()]
            if not found:
                hint = " (was it run with --no-record?)" if (p / "metrics.json").is_file() else ""
                problems.append(f"{p}: no {RECORDING} in it or its subfolders{hint}")
            files += found
        else:
            problems.append(f"{p}: no such file or folder")
    for f in files:
        if f.suffix == ".rrd":
            try:
                check_recording(f)
            except InputError as exc:
                problems.append(str(exc))
    if problems:
        raise InputError(safe("\n".join(problems)))
    return files, skipped


def viewer_executable() -> str | None:
    """The ``rerun`` viewer shipped with rerun-sdk (package ``rerun_cli``), else on PATH."""
    import importlib.util
    import shutil

    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin is not None:
        exe = Path(spec.origin).with_name("rerun" + (".exe" if sys.platform == "win32" else ""))
        if exe.is_file():
            return str(exe)
    return shutil.which("rerun")


def has_display() -> bool:
    """Whether a native window can open: on Linux, a DISPLAY or WAYLAND_DISPLAY is set."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def cmd_view(args) -> int:
    files, skipped = _recordings(args.paths)
    for run in skipped:
        sys.stderr.write(
            safe(f"aafo-bench: skipped {run}: no recording.rrd (run with --no-record)\n")
        )
    exe = viewer_executable() or "rerun"
    if args.web:
        from aafo_bench.cli.view_web import serve

        return serve(exe, files, args)
    cmd = [exe, *(str(f) for f in files)]
    if args.dry_run:
        print(shlex.join(cmd))
        return 0
    if not has_display():
        sys.stderr.write(
            "aafo-bench: error: no display to open the viewer on (neither DISPLAY nor "
            "WAYLAND_DISPLAY is set); serve it to a browser instead: aafo-bench view --web "
            + shlex.join(str(p) for p in args.paths) + "\n"
        )  # fmt: skip
        return 1
    try:
        return viewer_exit(subprocess.call(cmd))
    except FileNotFoundError:
        sys.stderr.write(f"aafo-bench: error: cannot start the rerun viewer ({exe})\n")
        return 1

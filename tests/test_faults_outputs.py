"""Issue 10, the classes about output paths, strict JSON and side effects, through the real
CLI in a fresh interpreter, against real file-system objects: symbolic links, a FIFO,
/dev/full, /proc, a folder made read-only for the child, and a file-size limit set in the
child (``RLIMIT_FSIZE``, a disk that fills during the run).

Output paths that cannot be written are exit 2 before anything runs; a write that fails
during the run is exit 1 ``cannot write PATH: <the system's reason>``, with no temporary
file left and no partial file under its final name.
"""

from __future__ import annotations

import ctypes
import json
import os
import resource
import stat
import subprocess
import sys
import threading
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from aafo_bench.outputs.files import OutputError, write_json_atomic, write_with
from tests.test_faults_input import cli, nothing_written, rejected, scenario

SETTINGS = ["--set", "duration_s=0.05", "--set", "metrics.settle_s=0"]


def check(tmp_path: Path, junit, *more, preexec_fn=None) -> subprocess.CompletedProcess:
    """``check`` of a 0.05 s PD run, its JUnit XML to ``junit``."""
    path = scenario(tmp_path / "s.yaml")
    return cli("check", path, "--junit", junit, "--out", tmp_path / "o", "--no-record", *more,
               cwd=tmp_path, preexec_fn=preexec_fn)  # fmt: skip


def junit_suite(text: str) -> str:
    return ET.fromstring(text).find("testsuite").get("name")


def strict_json(text: str):
    def refuse(word):
        raise ValueError(f"not JSON: {word}")

    return json.loads(text, parse_constant=refuse)


# Class 5: output paths.


def test_a_symlinked_output_is_written_through_to_its_target(tmp_path):
    (tmp_path / "target.xml").write_text("old")
    (tmp_path / "link.xml").symlink_to("target.xml")
    r = check(tmp_path, "link.xml")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "link.xml").is_symlink()
    assert junit_suite((tmp_path / "target.xml").read_text()) == "t1_pd_none"


def test_reproduce_writes_json_and_markdown_through_symlinks(tmp_path):
    for name in ("t.json", "t.md"):
        (tmp_path / f"link_{name}").symlink_to(name)
    r = cli("reproduce", "table1", "--json", "link_t.json", "--markdown", "link_t.md", "--quiet",
            *SETTINGS, cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "link_t.json").is_symlink() and (tmp_path / "link_t.md").is_symlink()
    assert len(strict_json((tmp_path / "t.json").read_text())["rows"]) == 24
    assert (tmp_path / "t.md").read_text().startswith("# table1")


def test_a_dangling_symlink_is_written_to_where_it_points(tmp_path):
    (tmp_path / "j.xml").symlink_to("made/j.xml")
    (tmp_path / "made").mkdir()
    (tmp_path / "runs").symlink_to("elsewhere/runs")  # a folder whose parent exists
    (tmp_path / "elsewhere").mkdir()
    r = cli("check", scenario(tmp_path / "s.yaml"), "--junit", "j.xml", "--out", "runs",
            "--no-record", cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "j.xml").is_symlink() and (tmp_path / "runs").is_symlink()
    assert junit_suite((tmp_path / "made" / "j.xml").read_text()) == "t1_pd_none"
    assert (tmp_path / "elsewhere" / "runs" / "t1_pd_none" / "metrics.json").is_file()


def test_a_fifo_is_written_directly(tmp_path):
    fifo = tmp_path / "j.xml"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    r = check(tmp_path, fifo)
    reader.join(timeout=60)
    assert r.returncode == 0, r.stderr
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert junit_suite(got[0].decode()) == "t1_pd_none"


def test_stdout_through_a_symlink_gets_the_xml_after_the_table(tmp_path):
    (tmp_path / "out.xml").symlink_to("/dev/stdout")  # a link here: never /dev/stdout itself
    r = check(tmp_path, "out.xml")
    assert r.returncode == 0, r.stderr
    table, xml = r.stdout.split('<?xml version="1.0" encoding="utf-8"?>\n')
    assert "PASS" in table and junit_suite(xml) == "t1_pd_none"
    assert (tmp_path / "out.xml").is_symlink()


def test_a_full_device_is_exit_1_with_the_reason(tmp_path):
    (tmp_path / "full.xml").symlink_to("/dev/full")  # a link here: never /dev/full itself
    r = check(tmp_path, "full.xml")
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.strip().splitlines()[-1] == (
        "aafo-bench: cannot write full.xml: No space left on device"
    )
    assert "PASS" in r.stdout  # the run and its bounds came first
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode) and (tmp_path / "full.xml").is_symlink()


def without_dac_override() -> None:
    """In the child: root without the right to ignore a folder's permissions."""
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH; PR_CAPBSET_DROP = 24
        if libc.prctl(24, cap, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def test_a_read_only_out_is_refused_before_anything_runs(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        r = check(tmp_path, tmp_path / "j.xml", "--out", ro,
                  preexec_fn=without_dac_override if os.geteuid() == 0 else None)  # fmt: skip
    except subprocess.SubprocessError as exc:  # no CAP_SETPCAP to drop the capability
        pytest.skip(f"cannot make a folder read-only for root here: {exc}")
    finally:
        ro.chmod(0o755)
    rejected(r, f"--out {ro}: cannot create files in {ro} (Permission denied)")
    assert list(ro.iterdir()) == [] and not (tmp_path / "j.xml").exists()


@pytest.mark.parametrize(
    ("flag", "path", "needle"),
    [
        ("--out", "/proc/aafo-bench-out", "cannot create files in /proc"),
        ("--junit", "/proc/version", "cannot create files in /proc"),
        ("--junit", "{tmp}", "is a folder, expected a file name"),
        ("--junit", "{tmp}/s.yaml/j.xml", "it is not a folder"),
        ("--junit", "{tmp}/loop.xml", "Too many levels of symbolic links"),
    ],
)
def test_paths_that_cannot_be_written_are_refused_before_anything_runs(
    tmp_path, flag, path, needle
):
    (tmp_path / "loop.xml").symlink_to("loop.xml")
    path = path.format(tmp=tmp_path)
    r = check(tmp_path, tmp_path / "j.xml", flag, path)
    rejected(r, f"{flag} {path}: ", needle)
    assert not (tmp_path / "j.xml").exists()
    nothing_written(tmp_path / "o")


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda run: run.write_text("keep"), "run t1_pd_none's folder {run}: exists and is not"),
        (lambda run: (run / "metrics.json").mkdir(parents=True), "metrics.json: is a folder"),
        (lambda run: (run / "samples.npz").mkdir(parents=True), "samples.npz: is a folder"),
    ],
)
def test_each_runs_folder_and_files_are_checked_before_anything_runs(tmp_path, make, needle):
    run = tmp_path / "o" / "t1_pd_none"
    run.parent.mkdir()
    make(run)
    before = sorted(p.name for p in (tmp_path / "o").rglob("*"))
    r = cli("run", scenario(tmp_path / "s.yaml"), "--out", tmp_path / "o", cwd=tmp_path)
    rejected(r, needle.format(run=run))
    assert sorted(p.name for p in (tmp_path / "o").rglob("*")) == before


def file_size_limit(limit: int):
    def set_limit() -> None:  # writing past it is EFBIG: Python ignores SIGXFSZ
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return set_limit


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_disk_that_fills_during_the_run_is_exit_1_and_leaves_no_partial_file(tmp_path, jobs):
    for name in ("a", "b"):  # the Python loop: no compiled kernel to cache
        scenario(tmp_path / f"{name}.yaml", name=name, plant__loop_backend="python")
    out = tmp_path / "o"
    r = cli("run", tmp_path / "a.yaml", tmp_path / "b.yaml", "--out", out, "--no-record",
            "--jobs", jobs, cwd=tmp_path, preexec_fn=file_size_limit(3000))  # fmt: skip
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert "/samples.npz: File too large" in r.stderr.strip().splitlines()[-1]
    left = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert not [p for p in left if ".tmp" in p]
    assert not [p for p in left if p.endswith("samples.npz")]
    for p in left:  # what is there is whole
        strict_json((out / p).read_text())


def test_the_writers_remove_their_temporary_file_on_any_error(tmp_path):
    """Errors raised inside a write (an interrupt, the system's ENOSPC), in-process."""
    import errno

    def interrupted(f):
        f.write(b"half")
        raise KeyboardInterrupt

    def no_space(f):
        f.write(b"half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(KeyboardInterrupt):
        write_with(tmp_path / "a.bin", interrupted)
    with pytest.raises(OutputError, match=r"a\.bin: No space left on device"):
        write_with(tmp_path / "a.bin", no_space)
    assert list(tmp_path.iterdir()) == []


# Class 10: metrics.json is always JSON.


def test_a_step_of_1e308_rad_gives_strict_json(tmp_path):
    path = scenario(tmp_path / "s.yaml", reference={"kind": "step", "amplitude_rad": 1e308})
    r = cli("run", path, "--out", tmp_path / "o", "--no-record", cwd=tmp_path)
    assert r.returncode in (0, 1) and "Traceback" not in r.stderr, r.stderr
    m = strict_json((tmp_path / "o" / "t1_pd_none" / "metrics.json").read_text())
    assert m["scenario"] == "t1_pd_none"


def test_scores_that_overflow_fail_the_run_with_a_message(tmp_path):
    # The controller does nothing, so the error is the step itself: finite (1e308 rad)
    # but its square is not. The run is not a success whose RMSE is missing.
    path = scenario(tmp_path / "s.yaml", reference={"kind": "step", "amplitude_rad": 1e308},
                    controller__kp_nm_per_rad=0.0, controller__kd_nms_per_rad=0.0)  # fmt: skip
    r = cli("run", path, "--out", tmp_path / "o", "--no-record", cwd=tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and "RuntimeWarning" not in r.stderr, r.stderr
    m = strict_json((tmp_path / "o" / "t1_pd_none" / "metrics.json").read_text())
    assert m["status"] == "error" and m["rmse_rad"] is None
    assert m["failed_at_s"] == 0.05 and "rmse_rad" in m["message"]
    assert m["max_abs_error_rad"] == 1e308  # what does have a value keeps it
    assert "rmse_rad has no finite value" in r.stderr


def test_the_json_writer_refuses_what_json_cannot_say(tmp_path):
    for bad in (float("nan"), float("inf"), -float("inf")):
        with pytest.raises(OutputError, match="not JSON compliant"):
            write_json_atomic(tmp_path / "m.json", {"rmse_rad": bad})
    assert list(tmp_path.iterdir()) == []


# Class 12: side effects.


def test_a_file_name_that_is_not_utf8_makes_valid_junit(tmp_path):
    src = scenario(tmp_path / "s.yaml")
    path = Path(os.fsdecode(os.fsencode(tmp_path) + b"/s\xff.yaml"))
    src.rename(path)
    r = cli("check", path, "--junit", "j.xml", "--out", "o", cwd=tmp_path)  # with a recording
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    suite = ET.parse(tmp_path / "j.xml").getroot().find("testsuite")
    assert suite.get("file").endswith("/s\\xff.yaml")
    assert (tmp_path / "o" / "t1_pd_none" / "recording.rrd").stat().st_size > 0


RAISING = """\
from pydantic import BaseModel
from aafo_bench.api import register_controller


class Nothing(BaseModel):
    pass


@register_controller("raising", Nothing)
class Raising:
    def __init__(self, config, plant, period_s):
        pass

    def reset(self, angle_rad, velocity_rad_s):
        pass

    def step(self, obs):
        raise ValueError("colour " + chr(27) + "[31mred, bell " + chr(7))
"""


def test_a_plugin_message_with_control_characters_makes_valid_junit(tmp_path):
    (tmp_path / "raising.py").write_text(RAISING)
    path = scenario(tmp_path / "s.yaml", controller={"kind": "raising", "rate_hz": 1000})
    r = cli("check", path, "--plugin", "raising.py", "--junit", "j.xml", "--out", "o",
            "--no-record", cwd=tmp_path)  # fmt: skip
    assert r.returncode == 1, r.stderr  # a failed run (its message holds the plug-in's own)
    error = ET.parse(tmp_path / "j.xml").getroot().find(".//testcase/error")
    assert "ValueError: colour \\x1b[31mred, bell \\x07" in error.text


def test_view_says_which_runs_it_skipped(tmp_path):
    path = scenario(tmp_path / "s.yaml", name="recorded")
    assert cli("run", path, "--out", "runs", "--quiet", cwd=tmp_path).returncode == 0
    path = scenario(tmp_path / "s.yaml", name="unrecorded")
    assert cli("run", path, "--out", "runs", "--no-record", "--quiet", cwd=tmp_path).returncode == 0
    r = cli("view", "runs", "--dry-run", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().endswith("runs/recorded/recording.rrd")
    assert (
        r.stderr == "aafo-bench: skipped runs/unrecorded: no recording.rrd (run with --no-record)\n"
    )
    (tmp_path / "runs" / "recorded" / "recording.rrd").write_bytes(b"")
    rejected(cli("view", "runs", "--dry-run", cwd=tmp_path), "recording.rrd: not a rerun recording")


@pytest.mark.parametrize("command", ["schema", "view", "run"])
def test_a_closed_stdout_ends_any_command_quietly(tmp_path, command):
    rrd = tmp_path / "r.rrd"
    rrd.write_bytes(b"RRF2" + bytes(16))
    args = {
        "schema": ["schema"],
        "view": ["view", rrd, "--dry-run"],
        "run": ["run", scenario(tmp_path / "s.yaml"), "--out", tmp_path / "o"],
    }[command]
    cmd = [sys.executable, "-m", "aafo_bench", *map(str, args)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    proc.stdout.close()  # before the child writes: its first write finds no reader
    err = proc.stderr.read().decode()
    said = [line for line in err.splitlines() if "aafo-bench: warning:" not in line]
    assert proc.wait(timeout=120) == 141 and said == [], err
    nothing_written(tmp_path / "o")  # run stops at its first line, before running anything

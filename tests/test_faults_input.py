"""Issue 10, the classes about input: adversarial scenario files and values, through the real
CLI in a fresh interpreter. Each is exit 2 with one message per problem that names the file,
the key and the value (cut to about 100 characters), no traceback, and nothing written.

The references are the inputs themselves (their size, their keys), the YAML 1.1 grammar,
the documented limits, and, for the buffer estimate, the arrays a real run writes.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from aafo_bench.scenario import limits
from aafo_bench.scenario.loader import MAX_SCENARIO_BYTES, InputError, load_scenario
from tests.conftest import SCENARIOS

TABLE1 = SCENARIOS / "table1"
MEMORY_GUARD = 6 * 2**30  # address space of the child: a regression fails, it does not swap


def cli(*args, cwd: Path, preexec_fn=None, stdout=subprocess.PIPE) -> subprocess.CompletedProcess:
    """The real CLI in a fresh interpreter (undecodable bytes in its output kept visible)."""
    cmd = [sys.executable, "-m", "aafo_bench", *map(str, args)]
    return subprocess.run(
        cmd, stdout=stdout, stderr=subprocess.PIPE, text=True, errors="backslashreplace",
        cwd=cwd, timeout=300, preexec_fn=preexec_fn,
    )  # fmt: skip


def guard_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_GUARD, MEMORY_GUARD))


def scenario(path: Path, src: str = "pd__none", **edits) -> Path:
    """A shipped scenario, 0.05 s long, with dotted ``edits`` (``eso__rate_hz`` for
    ``eso.rate_hz``)."""
    data = yaml.safe_load((TABLE1 / f"{src}.yaml").read_text())
    data["duration_s"], data["metrics"]["settle_s"] = 0.05, 0.0
    for key, value in edits.items():
        *parents, last = key.split("__")
        node = data
        for k in parents:
            node = node.setdefault(k, {})
        node[last] = value
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def rejected(r: subprocess.CompletedProcess, *needles: str, lines: int = 1) -> str:
    """Exit 2, ``lines`` messages (one per problem), each short, no traceback, nothing on
    stdout; returns stderr."""
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    got = r.stderr.strip().splitlines()
    assert len(got) == lines, r.stderr
    assert r.stdout == ""
    for needle in needles:
        assert needle in r.stderr, f"{needle!r} not in {r.stderr!r}"
    return r.stderr


def nothing_written(folder: Path) -> None:
    assert not folder.exists(), sorted(folder.rglob("*"))


# Class 3: YAML that is valid but not plain data, big files, long echoed values.

# Nine levels of nine aliases: 396 bytes that expand to 9^9 (387 million) items.
LEVELS = [("a", "lol")] + [(k, f"*{p}") for p, k in zip("abcdefgh", "bcdefghi", strict=True)]
ALIAS_BOMB = "".join(f"{k}: &{k} [{', '.join([item] * 9)}]\n" for k, item in LEVELS)


def test_an_alias_bomb_is_one_short_message(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text(ALIAS_BOMB)
    assert len(ALIAS_BOMB) == 396 and ALIAS_BOMB.count("*") == 72
    r = cli("run", path, "--out", tmp_path / "o", cwd=tmp_path, preexec_fn=guard_memory)
    err = rejected(r, str(path), "line 1, column 4", "anchor &a", "never needs")
    assert len(err) < 300
    nothing_written(tmp_path / "o")


PLAIN_DATA = {  # the text appended to a valid file, and what the message names
    "anchor": ("extra: &x 1\n", "anchor &x"),
    "alias": ("description: *x\n", "alias *x"),  # an alias to an undefined anchor
    "!!binary": ("description: !!binary aGVsbG8=\n", "tag !!binary"),
    "!!int": ("description: !!int 3\n", "tag !!int"),
    "!!str": ("description: !!str x\n", "tag !!str"),
    "local tag": ("description: !mine x\n", "tag !mine"),
    "non-specific tag": ("description: ! x\n", "tag !"),
    "python object": ('x: !!python/object/apply:os.system ["echo hi"]\n', "python/object"),
    "deep nesting": ("deep: " + "[" * 40 + "]" * 40 + "\n", "32 levels"),
}


@pytest.mark.parametrize("case", sorted(PLAIN_DATA))
def test_only_plain_data(tmp_path, case):
    tail, needle = PLAIN_DATA[case]
    path = scenario(tmp_path / "s.yaml")
    path.write_text(path.read_text() + tail)
    r = cli("run", path, "--out", tmp_path / "o", cwd=tmp_path)
    rejected(r, str(path), needle, "plain data" if "nesting" not in case else "deep")
    nothing_written(tmp_path / "o")


def test_a_scenario_file_is_at_most_1_mib(tmp_path):
    path = scenario(tmp_path / "s.yaml")
    text = path.read_text()
    pad = MAX_SCENARIO_BYTES - len(text.encode()) - 3
    path.write_text(text + "#" + "x" * pad + "\n")  # exactly the limit: read
    assert path.stat().st_size == MAX_SCENARIO_BYTES - 1
    assert load_scenario(path).name == "t1_pd_none"
    path.write_text(text + "#" + "x" * (pad + 10) + "\n")
    r = cli("run", path, "--out", tmp_path / "o", cwd=tmp_path)
    rejected(r, str(path), "1048576 bytes (1 MiB)")
    nothing_written(tmp_path / "o")


LONG = "k" * 20_000
LONG_VALUES = {  # edit of the file (or CLI arguments), and what the message must still name
    "unknown key": (lambda t: t + f"? {LONG}\n: 1\n", [], "unknown key"),
    "duplicate key": (lambda t: t + f"? {LONG}\n: 1\n? {LONG}\n: 2\n", [], "given twice"),
    "tag": (lambda t: t + f"x: !{LONG} 1\n", [], "is not allowed"),
    "list value": (lambda t: t + "sensors: {angle_noise_rad: [" + "1, " * 5000 + "]}\n", [],
                   "sensors.angle_noise_rad"),
    "kind": (lambda t: t.replace("kind: pd", f"kind: {LONG}"), [], "unknown controller kind"),
    "--set value": (None, ["--set", "eso.alphas=[1" + ",1" * 10_000], "--set eso.alphas"),
    "--set key": (None, ["--set", f"{LONG}=1"], "unknown key"),
    "--set no equals": (None, ["--set", LONG], "KEY=VALUE"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(LONG_VALUES))
def test_echoed_values_are_cut_to_about_100_characters(tmp_path, case):
    edit, args, needle = LONG_VALUES[case]
    path = scenario(tmp_path / "s.yaml")
    if edit is not None:
        path.write_text(edit(path.read_text()))
    r = cli("run", path, "--out", tmp_path / "o", *args, cwd=tmp_path)
    err = rejected(r, needle)
    # the path, the key, about 100 characters of the value and the message's own words
    assert len(err) < len(str(path)) + 450, err
    assert "..." in err
    nothing_written(tmp_path / "o")


# Class 7: values that pass their field's check but could not be scheduled or computed.

OVERFLOWING = {  # --set, the key and value the message must name
    "controller.rate_hz=1e-310": ("pd__none", "controller.rate_hz = 1e-310 Hz"),
    "controller.rate_hz=1e-300": ("pd__none", "controller.rate_hz = 1e-300 Hz"),
    "controller.rate_hz=1e308": ("pd__none", "controller.rate_hz = 1e+308 Hz"),
    "eso.rate_hz=1e-310": ("pd_eso__none", "eso.rate_hz = 1e-310 Hz"),
    "eso.output_hz=1e-310": ("pd_eso__none", "eso.output_hz = 1e-310 Hz"),
    "metrics.sample_hz=1e-310": ("pd__none", "metrics.sample_hz = 1e-310 Hz"),
    "metrics.sample_hz=1e-300": ("pd__none", "metrics.sample_hz = 1e-300 Hz"),
    "metrics.frame_hz=1e-310": ("pd__none", "metrics.frame_hz = 1e-310 Hz"),
    "metrics.disturbance_hz=1e-310": ("pd__none", "metrics.disturbance_hz = 1e-310 Hz"),
    "eso.omega0_rad_s=1e308": ("pd_eso__none", "eso.omega0_rad_s"),
    "duration_s=1e-310": ("pd__none", "duration_s = 1e-310 s is shorter than one physics step"),
    "duration_s=1e308": ("pd__none", "duration_s = 1e+308 s at plant.timestep_s = 0.0001 s is inf"),
}


@pytest.mark.parametrize("setting", sorted(OVERFLOWING))
def test_values_that_used_to_overflow_are_input_errors(tmp_path, setting):
    src, needle = OVERFLOWING[setting]
    path = scenario(tmp_path / "s.yaml", src)
    r = cli("run", path, "--out", tmp_path / "o", "--set", setting, cwd=tmp_path)
    rejected(r, str(path), needle)
    nothing_written(tmp_path / "o")


def test_an_mpc_prediction_step_of_1e_300_s_is_an_input_error(tmp_path):
    path = scenario(tmp_path / "s.yaml", "mpc__none", controller__prediction_dt_s=1e-300)
    r = cli("run", path, "--out", tmp_path / "o", cwd=tmp_path)
    rejected(r, str(path), "controller.prediction_dt_s", "1e-300")
    nothing_written(tmp_path / "o")


def test_one_such_scenario_in_a_folder_stops_every_run(tmp_path):
    folder = tmp_path / "f"
    folder.mkdir()
    scenario(folder / "a.yaml", "pd__none")
    bad = scenario(folder / "b.yaml", "pd__sine", controller__rate_hz=1e-310)
    scenario(folder / "c.yaml", "pd__gait")
    r = cli("run", folder, "--out", tmp_path / "o", "--jobs", "2", cwd=tmp_path)
    rejected(r, str(bad), "controller.rate_hz = 1e-310 Hz")
    nothing_written(tmp_path / "o")


@pytest.mark.parametrize("command", ["run", "check"])
def test_a_run_cut_by_duration_keeps_its_periods(tmp_path, command):
    """``--duration 0.005`` of 100 Hz MPCs: one call each, at t = 0, as documented; in
    worker processes (``--jobs 2``: the scenarios are pickled) and in check's probe."""
    import json

    for name in ("a", "b"):
        scenario(tmp_path / f"{name}.yaml", "mpc__none", name=name)
    r = cli(command, tmp_path / "a.yaml", tmp_path / "b.yaml", "--duration", "0.005",
            "--jobs", "2", "--out", tmp_path / "o", "--no-record", cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    for name in ("a", "b"):
        m = json.loads((tmp_path / "o" / name / "metrics.json").read_text())
        assert m["timing_us"]["mpc"]["calls"] == 1  # floor(0.005 s / 0.01 s) + 1
    r = cli("run", tmp_path / "a.yaml", "--set", "duration_s=0.005", "--out", tmp_path / "p",
            cwd=tmp_path)  # fmt: skip
    rejected(r, "controller.rate_hz = 100 Hz is slower than once per run")


@pytest.mark.parametrize(
    ("key", "ok", "bad"),
    [("eso.omega0_rad_s", 1e6, 1.01e6), ("controller.prediction_dt_s", 1e-6, 0.9e-6)],
)
def test_the_new_bounds_are_where_the_docs_say(tmp_path, key, ok, bad):
    src = "mpc_eso__none" if "prediction" in key else "pd_eso__none"
    section, field = key.split(".")
    load_scenario(scenario(tmp_path / "ok.yaml", src, **{f"{section}__{field}": ok}))
    with pytest.raises(InputError, match=key.replace(".", r"\.")):
        load_scenario(scenario(tmp_path / "bad.yaml", src, **{f"{section}__{field}": bad}))


# Class 8: runs whose buffers would not fit.


def test_a_run_that_needs_17_gb_of_buffers_is_refused_naming_its_fields(tmp_path):
    path = scenario(tmp_path / "s.yaml", "pd_eso__gait", duration_s=20, plant__timestep_s=1e-7,
                    metrics__sample_hz=1e7, controller__rate_hz=1e4, eso__rate_hz=1e4,
                    metrics__disturbance_hz=1e4)  # fmt: skip
    r = cli("run", path, "--out", tmp_path / "o", cwd=tmp_path, preexec_fn=guard_memory)
    # 2e8 + 1 samples of 32 signals of 8 bytes: 51.2 GB (of the 11 signals it records: 17.6)
    rejected(r, str(path), "51.2 GB", "2 GiB", "metrics.sample_hz = 1e+07 Hz", "duration_s = 20")
    nothing_written(tmp_path / "o")


@pytest.mark.parametrize("src", ["mpc_eso__gait", "table2/mpc_eso__heavy"])
def test_the_estimate_bounds_what_a_real_run_keeps(tmp_path, src):
    """The samples a real run writes, against the estimate's samples term."""
    from aafo_bench.loop.execute import run_many

    base = SCENARIOS / (src if "/" in src else f"table1/{src}")
    sc = load_scenario(base.with_suffix(".yaml"), ["duration_s=0.2", "metrics.settle_s=0"])
    list(run_many([sc], tmp_path, jobs=1))
    with np.load(tmp_path / sc.name / "samples.npz") as npz:
        real = sum(npz[k].nbytes for k in npz.files)
        n_signals = len(npz.files)
    periods = {k: sc.ticks(hz) for k, hz in [
        ("metrics.sample_hz", sc.metrics.sample_hz), ("metrics.frame_hz", sc.metrics.frame_hz),
        ("controller.rate_hz", sc.controller.rate_hz), ("eso.rate_hz", sc.eso.rate_hz),
        ("metrics.disturbance_hz", sc.metrics.disturbance_hz)]}  # fmt: skip
    terms = limits.buffer_terms(sc.duration_s, sc.plant.timestep_s, periods, noise=False)
    samples = next(b for b, what in terms if "samples" in what)
    assert n_signals <= limits.SIGNALS and real <= samples


# Class 11: small gaps.


@pytest.mark.parametrize("key", ["seed", "gait__harmonics"])
def test_a_boolean_is_not_a_whole_number(tmp_path, key):
    path = scenario(tmp_path / "s.yaml", **{key: True})
    r = cli("run", path, "--out", tmp_path / "o", cwd=tmp_path)
    rejected(r, str(path), key.split("__")[-1], "boolean")
    nothing_written(tmp_path / "o")


@pytest.mark.parametrize("name", ["-rf", "_x", ".x", "x/y", ""])
def test_a_name_starts_with_a_letter_or_digit(tmp_path, name):
    path = scenario(tmp_path / "s.yaml", name=name)
    r = cli("run", path, "--out", tmp_path / "o", cwd=tmp_path)
    rejected(r, str(path), "name")
    nothing_written(tmp_path / "o")


def test_names_that_are_fine(tmp_path):
    for name in ("a", "9", "t1_pd-none.v2"):
        assert load_scenario(scenario(tmp_path / "s.yaml", name=name)).name == name


def test_an_empty_out_is_refused(tmp_path):
    path = scenario(tmp_path / "s.yaml")
    before = sorted(os.listdir(tmp_path))
    r = cli("run", path, "--out", "", cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--out: an empty path" in r.stderr
    assert sorted(os.listdir(tmp_path)) == before  # nothing in the current folder


def test_a_csv_series_with_a_long_header_is_echoed_short(tmp_path):
    (tmp_path / "long.csv").write_text("t_s," + "k" * 20_000 + ",x\n0,0\n1,1\n")
    path = scenario(tmp_path / "s.yaml", reference={"kind": "file", "path": "long.csv"})
    r = cli("run", path, "--out", tmp_path / "o", cwd=tmp_path)
    err = rejected(r, "long.csv: row 1: the header must be 't_s,<value column>'", "...")
    assert len(err) < len(str(path)) + len(str(tmp_path)) + 300, err
    nothing_written(tmp_path / "o")


# The command line's own combinations, refused before anything runs or is written.


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["reproduce", "delay", "--figure", "delay.txt"], "--figure delay.txt: must end in .png"),
        (
            ["reproduce", "delay", "--figure", "/proc/aafo-bench/d.png"],
            "--figure /proc/aafo-bench/d.png",
        ),
        (
            ["reproduce", "table1", "--from-runs", "runs", "--out", "runs"],
            "--from-runs reads runs and --out writes them",
        ),
        (
            ["reproduce", "table1", "--tolerance", "-1", "--check-markdown", "README.md"],
            "--tolerance: must be a number >= 0",
        ),
        (
            ["bench", "--scenario", str(TABLE1 / "pd__none.yaml"), "--plot", "b.png"],
            "--plot, --compare and --markdown are for the paper's set",
        ),
    ],
    ids=["figure-suffix", "figure-unwritable", "from-runs-and-out", "tolerance", "bench-plot"],
)
def test_option_combinations_that_cannot_work_are_exit_2(tmp_path, args, needle):
    r = cli(*args, cwd=tmp_path)
    rejected(r, needle)
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing written

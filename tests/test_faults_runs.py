"""Issue 10, corrupt run folders: ``report`` (and ``bench --compare``) on files damaged the
ways a disk, an editor or a hand-made file damages them, through the real CLI.

The runs are real (``aafo-bench run``); each case damages one file of the second run with
numpy, zipfile or plain bytes. Every case is exit 2, one message naming the file and what
is wrong, and nothing written: not even the first run's figure.
"""

from __future__ import annotations

import io
import json
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tests.test_faults_input import cli, nothing_written, rejected, scenario


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("runs")
    paths = [scenario(base / f"{name}.yaml", name=name) for name in ("a_good", "b_bad")]
    r = cli("run", *paths, "--out", base / "runs", "--no-record", "--quiet", cwd=base)
    assert r.returncode == 0, r.stderr
    return base / "runs"


@pytest.fixture
def runs(two_runs, tmp_path) -> Path:
    shutil.copytree(two_runs, tmp_path / "runs")
    return tmp_path / "runs"


def samples_edit(edit):
    """Rewrite samples.npz with ``edit(arrays)`` applied (numpy writes the file)."""

    def apply(run: Path) -> None:
        with np.load(run / "samples.npz") as npz:
            arrays = {k: npz[k] for k in npz.files}
        edit(arrays)
        np.savez(run / "samples.npz", **arrays)

    return apply


def metrics_edit(edit):
    def apply(run: Path) -> None:
        m = json.loads((run / "metrics.json").read_text())
        (run / "metrics.json").write_text(json.dumps(edit(m)))

    return apply


def lying_header(run: Path) -> None:
    """``u.npy`` whose header claims 10^10 values (80 GB) over the 51 it holds."""
    with zipfile.ZipFile(run / "samples.npz") as zf:
        members = {i.filename: zf.read(i) for i in zf.infolist()}
    head = io.BytesIO()
    fmt = {"descr": "<f8", "fortran_order": False, "shape": (10**10,)}
    np.lib.format.write_array_header_1_0(head, fmt)
    u = members["u.npy"]
    members["u.npy"] = head.getvalue() + u[u.index(b"\n") + 1 :]
    with zipfile.ZipFile(run / "samples.npz", "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)


def replace_bytes(name: str, make):
    def apply(run: Path) -> None:
        (run / name).write_bytes(make((run / name).read_bytes()))

    return apply


def flip_bit(data: bytes) -> bytes:
    """One bit of an array's data flipped (past the first member's header), as bit rot."""
    at = data.index(b"\n", data.index(b"{'descr'")) + 9
    return data[:at] + bytes([data[at] ^ 1]) + data[at + 1 :]


def put(d: dict, key: str, value) -> dict:
    *parents, last = key.split(".")
    node = d
    for k in parents:
        node = node[k]
    node[last] = value
    return d


CORRUPT = {  # how the second run is damaged, its file, and what the message says
    "truncated npz": (replace_bytes("samples.npz", lambda b: b[:200]), "samples.npz",
                      "truncated or damaged"),
    "empty npz": (replace_bytes("samples.npz", lambda b: b""), "samples.npz", "truncated"),
    "npz is text": (replace_bytes("samples.npz", lambda b: b"t,ref\n0,0\n"), "samples.npz",
                    "not a readable .npz"),
    "flipped bit": (replace_bytes("samples.npz", flip_bit), "samples.npz", "damaged"),
    "mismatched lengths": (samples_edit(lambda a: a.update(angle=a["angle"][:5])), "samples.npz",
                           "signal 'angle' has 5 samples, t has 51"),
    "2-D array": (samples_edit(lambda a: a.update(ref=np.stack([a["ref"]] * 2, axis=1))),
                  "samples.npz", "signal 'ref' has shape (51, 2); expected 1-D"),
    "NaN in t": (samples_edit(lambda a: a["t"].__setitem__(3, np.nan)), "samples.npz",
                 "t has 1 of 51 values that are not finite"),
    "t backwards": (samples_edit(lambda a: a.update(t=a["t"][::-1].copy())), "samples.npz",
                    "t does not increase"),
    "no t": (samples_edit(lambda a: a.pop("t")), "samples.npz", "no t signal"),
    "strings": (samples_edit(lambda a: a.update(u=a["u"].astype(str))), "samples.npz",
                "signal 'u' holds <U"),
    "npy header claims 1e10": (lying_header, "samples.npz",
                               "signal 'u': its header claims 10000000000 values"),
    "metrics a list": (replace_bytes("metrics.json", lambda b: b"[1, 2]"), "metrics.json",
                       "must be a JSON object of metrics, got a list"),
    "metrics null": (replace_bytes("metrics.json", lambda b: b"null"), "metrics.json",
                     "got null"),
    "metrics empty": (replace_bytes("metrics.json", lambda b: b""), "metrics.json",
                      "not a JSON file"),
    "metrics NaN": (replace_bytes("metrics.json", lambda b: b'{"rmse_rad": NaN}'),
                    "metrics.json", "NaN is not JSON"),
    "metrics deep": (replace_bytes("metrics.json", lambda b: b"[" * 100_000 + b"]" * 100_000),
                     "metrics.json", "nested too deeply"),
    "metrics not UTF-8": (replace_bytes("metrics.json", lambda b: b"\xff" + b), "metrics.json",
                          "not UTF-8"),
    "scenario escapes": (metrics_edit(lambda m: put(m, "scenario", "../escaped")),
                         "metrics.json", "scenario: '../escaped' is not a scenario name"),
    "window a string": (metrics_edit(lambda m: put(m, "rmse_window_s", "x")), "metrics.json",
                        "rmse_window_s: expected a list, got a string 'x'"),
    "rmse a string": (metrics_edit(lambda m: put(m, "rmse_rad", "0.1")), "metrics.json",
                      "rmse_rad: expected a number or null"),
    "timing calls": (metrics_edit(lambda m: put(m, "timing_us.pd.calls", "51")), "metrics.json",
                     "timing_us.pd.calls: '51' is not a number"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(CORRUPT))
def test_a_corrupt_run_is_one_message_and_nothing_is_drawn(runs, tmp_path, case):
    damage, name, needle = CORRUPT[case]
    damage(runs / "b_bad")
    r = cli("report", runs, "--out", tmp_path / "rep", cwd=tmp_path)
    rejected(r, f"{runs / 'b_bad' / name}: ", needle)
    nothing_written(tmp_path / "rep")  # the good run's figure neither
    assert not (tmp_path / "escaped.png").exists()


def test_every_corrupt_run_is_named_at_once(runs, tmp_path):
    CORRUPT["metrics null"][0](runs / "a_good")
    CORRUPT["empty npz"][0](runs / "b_bad")
    r = cli("report", runs, "--out", tmp_path / "rep", cwd=tmp_path)
    rejected(r, "a_good/metrics.json", "b_bad/samples.npz", lines=2)


def test_a_failed_run_is_drawn(runs, tmp_path):
    """A run that failed before it was scored has null metrics: drawn, not refused."""
    metrics_edit(lambda m: {**m, "rmse_rad": None, "status": "diverged"})(runs / "b_bad")
    r = cli("report", runs, "--out", tmp_path / "rep", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for name in ("a_good", "b_bad"):
        assert (tmp_path / "rep" / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_two_runs_of_one_name_are_not_drawn_over_each_other(runs, tmp_path):
    """Each figure is named by its folder, with as many parents as tell them apart."""
    shutil.copytree(runs / "a_good", tmp_path / "again" / "a_good")
    r = cli("report", runs / "a_good", tmp_path / "again" / "a_good", "--out", "rep", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["rep/runs/a_good.png", "rep/again/a_good.png"]
    for png in r.stdout.split():
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_figure_that_cannot_be_written_is_found_before_drawing(runs, tmp_path):
    (tmp_path / "rep" / "b_bad.png").mkdir(parents=True)
    r = cli("report", runs, "--out", tmp_path / "rep", cwd=tmp_path)
    rejected(r, "b_bad.png: is a folder")
    assert sorted(p.name for p in (tmp_path / "rep").iterdir()) == ["b_bad.png"]


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        ('{"mpc_solve_us": NaN}', "NaN is not JSON"),
        ('{"mpc_solve_us": [1, 2]}', "not a `bench --json` result"),
    ],
)
def test_bench_compare_reads_a_checked_file(tmp_path, text, needle):
    (tmp_path / "old.json").write_text(text)
    r = cli("bench", "--compare", "old.json", "--quick", "--json", "b.json", cwd=tmp_path)
    rejected(r, "--compare old.json: " if "result" not in needle else "--compare old.json", needle)
    assert not (tmp_path / "b.json").exists()

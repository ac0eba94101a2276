"""Rerun recordings of a run: every sampled signal, the model's bodies in 3D, the metadata.

A recording is written after the run from the buffers the runner already keeps, one
``send_columns`` call per signal, so it never touches the simulation loop. Rerun encodes it
in memory (``encode``); this module writes the bytes to a temporary name and renames it, so
no reader sees half a recording, and a failed write (a full disk) is an ``OSError`` here.
Rerun's own file sink (``save``) is not used: in rerun 0.41, when its writer thread stops
on a failed write while a flush is already queued behind that write, the flush is neither
answered nor dropped, and ``flush()`` (or ``save()`` itself) waits forever. A loaded machine
queues the flush early enough about once in 25 full-disk runs; the command then hung.

Layout of ``recording.rrd`` (timeline ``sim_time``, the simulated time):

* ``angle/reference``, ``angle/actual`` [rad], ``error/tracking`` = reference - actual [rad];
* ``velocity/actual`` [rad/s]; ``torque/u``, ``torque/tau_a`` [N m];
* ``disturbance/estimated_u_d`` (the ESO's) and ``disturbance/true_tau_dist`` [N m], one plot;
* ``eso/z1``, ``eso/z2``, ``eso/z3`` (observer states, if the run recorded them);
* ``mpc/cost``, ``mpc/iterations``, ``timing/<part>_us`` (per-call solve time);
* ``motor/...``, ``spring/...``, ``sea/...`` (test stand); any other signal ``signals/<key>``;
* ``world/<body>`` animated ``Transform3D``, ``world/<body>/<geom>`` static shapes;
* ``meta/scenario.yaml``, ``meta/metrics.json``, ``meta/parameters.json``, ``meta/version``.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from aafo_bench import __version__, signals
from aafo_bench.outputs.blueprint import COLORS, blueprint
from aafo_bench.outputs.scene import (
    TIMELINE,
    _log_model,
    _model_parameters,
    body_paths,
    model_geoms,
)

if TYPE_CHECKING:  # keep this module light: the CLI imports it before anything heavy
    from aafo_bench.results import RunResult


@dataclass(frozen=True)
class Series:
    """One scalar series of a recording."""

    entity: str
    label: str
    t: np.ndarray  # [s]
    values: np.ndarray
    points: bool = False  # drawn as points (per-call timings), else as a line


def entity_path(key: str, groups: tuple[str, ...] = ()) -> tuple[str, str]:
    """Entity path and legend name of a sample key (``aafo_bench.signals``)."""
    sig = signals.get(key, groups)
    return sig.path, sig.label


def _markdown_code(text: str, lang: str) -> str:
    return f"```{lang}\n{text.rstrip()}\n```\n"


def payload(result: RunResult, metrics: dict, scenario_yaml: str) -> dict[str, Any]:
    """Everything a recording holds, as plain data (numbers, arrays, text).

    The writer process unpickles it without importing MuJoCo or the bench's runner.
    """
    sc = result.scenario
    model = result.model
    frames = result.frames or {}
    frame_t = np.asarray(frames.get("t", np.empty(0)), dtype=float)
    bodies = []
    if model is not None and frame_t.size:
        paths = body_paths(model)
        bodies = [
            (paths[b], frames["xpos"][:, b, :], frames["xquat"][:, b, :])
            for b in range(1, model.nbody)
        ]
    params = {"scenario": sc.model_dump(mode="json"), "model": _model_parameters(model)}
    digest = hashlib.sha256(sc.model_dump_json().encode())
    for key, values in result.samples.items():
        digest.update(key.encode())
        digest.update(np.ascontiguousarray(values).tobytes())
    return {
        "name": sc.name,
        # The viewer merges recordings that share an id: one per run, from its content.
        "recording_id": f"{sc.name}-{digest.hexdigest()[:16]}",
        "components": {
            f"{role}_{key}": json.dumps(value) if isinstance(value, dict) else str(value)
            for role, c in result.components.items()
            for key, value in c.items()
        },
        "series": _series(result),
        "has_model": model is not None,
        "geoms": model_geoms(model) if model is not None else [],
        "frame_t": frame_t,
        "bodies": bodies,
        "docs": {
            "meta/scenario.yaml": _markdown_code(scenario_yaml, "yaml"),
            "meta/metrics.json": _markdown_code(json.dumps(metrics, indent=2), "json"),
            "meta/parameters.json": _markdown_code(json.dumps(params, indent=2), "json"),
            "meta/version": f"aafo-bench {__version__}\n",
        },
    }


def write_recording(path: Path, result: RunResult, metrics: dict, scenario_yaml: str) -> None:
    """Write ``result`` as a rerun recording at ``path`` (atomically: temporary name, rename).

    Args:
        path: the ``.rrd`` file to write.
        result: the run, with its samples, per-call timings, model and body frames.
        metrics: the run's metrics.json content.
        scenario_yaml: the scenario's YAML text, stored as-is.
    """
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_payload(path, payload(result, metrics, scenario_yaml))


def write_payload(path: Path, data: dict[str, Any]) -> None:
    """Write a recording from ``payload(...)`` (atomically: temporary name, rename).

    Raises:
        OSError: it could not be written (nothing is left under the temporary name).
    """
    import rerun as rr

    def log(rec) -> None:
        rec.send_recording_name(data["name"])
        _log_signals(rec, rr, data["series"])
        if data["has_model"]:
            _log_model(rec, rr, data)
        for entity, text in data["docs"].items():
            rec.log(entity, rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True)
        rec.send_property(
            "aafo_bench",
            rr.AnyValues(version=__version__, scenario=data["name"], **data["components"]),
        )

    bp = blueprint(data["series"], data["has_model"])
    write_rrd(path, encode("aafo_bench", data["recording_id"], bp, log))


def encode(application_id: str, recording_id: str, default_blueprint, log: Callable) -> bytes:
    """The bytes of an ``.rrd`` file: ``log(rec)`` logs into a stream kept in memory.

    The blueprint is the recording's default one, as ``rec.save(default_blueprint=...)``
    would store it; nothing here touches a file (see the module docstring).
    """
    import rerun as rr

    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    try:
        memory = rec.memory_recording()
        rec.send_blueprint(default_blueprint, make_active=False, make_default=True)
        log(rec)
        return memory.drain_as_bytes()
    finally:
        rec.disconnect()


def temporary_path(path: Path, pid: int | None = None) -> Path:
    """Where process ``pid`` (default: this one) writes ``path`` before renaming it."""
    return path.with_name(f".{path.name}.tmp{os.getpid() if pid is None else pid}")


def write_rrd(path: Path, data: bytes) -> None:
    """Write an encoded recording at ``path``: to a temporary name, then renamed over it.

    The folder must exist: a recording whose run was cancelled, its staging folder
    removed, fails here rather than create that folder again.

    Raises:
        OSError: it could not be written whole; the temporary file is removed.
    """
    path = Path(path)
    tmp = temporary_path(path)
    try:
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _series(result: RunResult) -> list[Series]:
    """Every per-sample signal, the tracking error, and the per-call solve times."""
    s = result.samples
    t = np.asarray(s["t"], dtype=float)
    groups = tuple(c["kind"] for role, c in result.components.items() if role != "plant")
    out = []
    for key, values in s.items():
        values = np.asarray(values, dtype=float)
        if key != "t" and values.shape == t.shape:
            out.append(Series(*entity_path(key, groups), t, values))
    if "ref" in s and "angle" in s:
        err = signals.ERROR
        out.append(Series(err.path, err.label, t, s["ref"] - s["angle"]))
    for part, ns in result.timing_ns.items():
        ts = result.timing_t.get(part)
        if ts is not None and len(ts) == len(ns) and len(ns) > 0:
            us = np.asarray(ns, dtype=float) / 1e3
            sig = signals.timing(part)
            out.append(Series(sig.path, sig.label, ts, us, points=True))
    return out


def _log_signals(rec, rr, series: list[Series]) -> None:
    for sr in series:
        if sr.points:
            style = rr.SeriesPoints(names=sr.label, marker_sizes=1.0)
        else:
            colors = [COLORS[sr.entity]] if sr.entity in COLORS else None
            style = rr.SeriesLines(names=sr.label, colors=colors)
        rec.log(sr.entity, style, static=True)
        rec.send_columns(
            sr.entity,
            indexes=[rr.TimeColumn(TIMELINE, duration=sr.t)],
            columns=rr.Scalars.columns(scalars=sr.values),
        )

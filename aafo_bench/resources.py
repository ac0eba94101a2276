"""Where the shipped files live: in a wheel under ``aafo_bench/_shipped``, else the checkout."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _shipped(name: str) -> Path:
    inside = _PACKAGE / "_shipped" / name
    return inside if inside.is_dir() else _PACKAGE.parent / name


def models_dir() -> Path:
    """The folder of MJCF models."""
    return _shipped("models")


def scenarios_dir() -> Path:
    """The folder of shipped scenario YAML files."""
    return _shipped("scenarios")

"""Read scenario YAML into validated ``Scenario`` objects, or fail with one clear message.

Every failure raises ``InputError`` whose text names the file, the key and the bad value.
The CLI prints it and exits with code 2 before anything is written.
"""

from __future__ import annotations

from collections.abc import Hashable
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from aafo_bench.scenario.models import REGISTRIES, Scenario, union_tags
from aafo_bench.text import cut, short


class InputError(Exception):
    """Bad user input: a missing file, malformed YAML or an invalid scenario."""


MAX_SCENARIO_BYTES = 1 << 20  # 1 MiB: the shipped scenarios are about 1 kB
MAX_DEPTH = 32  # levels of nesting; the schema's deepest value is 5 levels down
PLAIN = "scenario files hold plain data only"
YAML_TAGS = "tag:yaml.org,2002:"  # what ``!!`` stands for


class _PlainDataError(yaml.MarkedYAMLError):
    """YAML that is valid but not plain data: an anchor, an alias, a tag, deep nesting."""


class _PlainDataLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` for plain data: no anchors or aliases (the schema never needs
    them, and nested aliases expand exponentially), no explicit tags (``!!binary``,
    ``!!int``, ...: a value's type is the schema's), no key given twice, and no nesting
    deeper than ``MAX_DEPTH``."""

    _depth = 0

    def compose_node(self, parent, index):
        event = self.peek_event()
        mark = event.start_mark
        no_alias = "the schema never needs anchors or aliases; write the value out"
        if isinstance(event, yaml.AliasEvent):
            name = cut(event.anchor)
            raise _PlainDataError(None, None, f"YAML alias *{name} is not allowed: {PLAIN} "
                                  f"({no_alias})", mark)  # fmt: skip
        if event.anchor is not None:
            name = cut(event.anchor)
            raise _PlainDataError(None, None, f"YAML anchor &{name} is not allowed: {PLAIN} "
                                  f"({no_alias})", mark)  # fmt: skip
        tag = getattr(event, "tag", None)
        if tag is not None:
            tag = cut("!!" + tag.removeprefix(YAML_TAGS) if tag.startswith(YAML_TAGS) else tag)
            raise _PlainDataError(None, None, f"YAML tag {tag} is not allowed: {PLAIN} (no "
                                  "tags: the schema gives each value its type)", mark)  # fmt: skip
        if self._depth >= MAX_DEPTH:
            raise _PlainDataError(None, None, f"nested more than {MAX_DEPTH} levels deep; no "
                                  "scenario key is that deep", mark)  # fmt: skip
        self._depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _construct_mapping(loader: _PlainDataLoader, node: yaml.MappingNode, deep: bool = False):
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if not isinstance(key, Hashable):
            continue  # a list or a mapping as a key: SafeLoader says so below
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"key {short(key)} is given twice", key_node.start_mark
            )
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_PlainDataLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _where(err: yaml.YAMLError) -> str:
    mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
    return f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""


def _problem(err: yaml.YAMLError) -> str:
    """What is wrong, without the snippet PyYAML quotes (it may be a long line)."""
    problem = getattr(err, "problem", None) or cut(str(err).splitlines()[0] if str(err) else "")
    return cut(problem, 300)


def parse_yaml(text: str) -> Any:
    """Plain data from YAML text (``_PlainDataLoader``).

    Raises:
        InputError: without the file's name, which the caller puts in front.
    """
    try:
        return yaml.load(text, Loader=_PlainDataLoader)
    except _PlainDataError as exc:
        raise InputError(f"{_where(exc)}{exc.problem}") from None
    except yaml.constructor.ConstructorError as exc:
        raise InputError(f"{_where(exc)}{_problem(exc)}") from None
    except yaml.YAMLError as exc:
        raise InputError(f"malformed YAML: {_where(exc)}{_problem(exc)}") from None


def read_yaml(path: Path) -> dict[str, Any]:
    """Parse a scenario file as plain data (no anchors, aliases or tags, no duplicate keys,
    at most ``MAX_SCENARIO_BYTES``)."""
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if not path.is_file():
        raise InputError(f"{path}: not a regular file")
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_SCENARIO_BYTES + 1)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    if len(raw) > MAX_SCENARIO_BYTES:
        raise InputError(
            f"{path}: larger than {MAX_SCENARIO_BYTES} bytes (1 MiB), the limit of a scenario "
            "file (CSV series go in files of their own: kind: file)"
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    try:
        data = parse_yaml(text)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    if not isinstance(data, dict):
        got = type(data).__name__ if data is not None else "an empty file"
        raise InputError(f"{path}: a scenario must be a mapping of keys to values, got {got}")
    return data


def parse_override(text: str) -> tuple[list[str], Any]:
    """Parse ``--set a.b.c=value``; the value is read as YAML (``0.5``, ``true``, ``[1, 2]``)."""
    key, sep, raw = text.partition("=")
    if not sep or not key or any(not part for part in key.split(".")):
        raise InputError(f"--set {short(text)}: expected KEY=VALUE, for example eso.rate_hz=1000")
    if len(text) > MAX_SCENARIO_BYTES:
        raise InputError(f"--set {cut(key)}: longer than {MAX_SCENARIO_BYTES} bytes")
    try:
        value = parse_yaml(raw) if raw.strip() else ""
    except InputError as exc:
        raise InputError(f"--set {cut(key)}: cannot read the value {short(raw)}: {exc}") from None
    return key.split("."), value


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """A copy of ``data`` with each ``KEY=VALUE`` override set (nested keys by dots)."""
    import copy

    out = copy.deepcopy(data)
    for text in overrides:
        keys, value = parse_override(text)
        node = out
        for k in keys[:-1]:
            child = node.get(k)
            if not isinstance(child, dict):
                child = {}
                node[k] = child
            node = child
        node[keys[-1]] = value
    return out


def dotted(data: Any, prefix: str = "") -> dict[str, Any]:
    """A nested mapping as ``{dotted key: leaf value}``, the keys ``--set`` takes (the
    inverse of ``apply_overrides``); a value that is not a mapping is itself, under
    ``prefix`` without its final dot."""
    if not isinstance(data, dict):
        return {prefix[:-1]: data}
    out: dict[str, Any] = {}
    for k, v in data.items():
        out.update(dotted(v, f"{prefix}{k}."))
    return out


def _format_loc(loc: tuple) -> str:
    tags = union_tags()
    parts: list[str] = []
    for item in loc:
        if isinstance(item, int):
            parts.append(f"[{item}]")
        elif item in tags and parts:
            continue  # pydantic's tag of the union member, not a key of the file
        else:
            parts.append(("." if parts else "") + cut(str(item), 60))
    return "".join(parts) or "(top level)"


def _kind_problem(err: dict) -> str | None:
    """An unknown or missing ``kind`` of a registered slot, said with the kinds there are."""
    loc = err["loc"]
    slot = loc[0] if loc else None
    reg = next((r for r in REGISTRIES if r.slot == slot), None)
    if reg is None:
        return None
    kinds = ", ".join(reg.kinds())
    where = "--plugin FILE.py or an installed package (README: Test your own controller)"
    if err["type"] == "union_tag_not_found":
        return f"{slot}.kind: required key is missing (one of: {kinds})"
    got = err["input"].get("kind") if isinstance(err["input"], dict) else err["input"]
    if err["type"] == "union_tag_invalid" or (
        err["type"] == "literal_error" and loc == (slot, "kind")
    ):
        return (
            f"{slot}.kind: unknown {reg.role} kind {short(got)} (registered: {kinds}); "
            f"a plug-in's kind comes from {where}"
        )
    return None


def format_validation(path: Path, exc: ValidationError) -> str:
    """One line per problem, each naming the file (or source), the key and the value."""
    lines = []
    for err in exc.errors(include_url=False):
        loc = _format_loc(err["loc"])
        msg = err["msg"]
        kind = _kind_problem(err)
        if kind is not None:
            lines.append(f"{path}: {kind}")
        elif err["type"] == "extra_forbidden":
            lines.append(f"{path}: {loc}: unknown key (value {short(err['input'])})")
        elif err["type"] == "missing":
            lines.append(f"{path}: {loc}: required key is missing")
        elif err["type"] == "value_error" and isinstance(err["input"], dict):
            # A model's own check; its message starts with the key it is about, relative to
            # that model, so prefix the model's place (controller + horizon_m ...).
            msg = cut(msg.removeprefix("Value error, "), 400)
            lines.append(f"{path}: {loc}.{msg}" if err["loc"] else f"{path}: {msg}")
        else:
            msg = cut(msg.removeprefix("Value error, "), 400)
            lines.append(f"{path}: {loc}: {msg} (got {short(err['input'])})")
    return "\n".join(lines)


def load_scenario(path: Path, overrides: list[str] | None = None) -> Scenario:
    """Read and validate one scenario file.

    Args:
        path: a ``.yaml`` file.
        overrides: ``KEY=VALUE`` strings applied before validation.

    Raises:
        InputError: with every problem found, each naming the file, key and value.
    """
    data = apply_overrides(read_yaml(path), overrides or [])
    try:  # paths in the file (kind: file) are relative to its folder
        return Scenario.model_validate(data, context={"base_dir": path.parent})
    except ValidationError as exc:
        raise InputError(format_validation(path, exc)) from None


def scenario_files(paths: list[Path]) -> list[Path]:
    """Expand folders into their ``*.yaml`` / ``*.yml`` files, sorted; keep files as given."""
    out: list[Path] = []
    for p in paths:
        if p.is_dir():
            found = sorted([*p.glob("*.yaml"), *p.glob("*.yml")])
            if not found:
                raise InputError(f"{p}: folder holds no .yaml scenario files")
            out.extend(found)
        elif p.exists():
            out.append(p)
        else:
            raise InputError(f"{p}: no such file or folder")
    return out


def load_all(paths: list[Path], overrides: list[str] | None = None) -> list[Scenario]:
    """Load every scenario first, so that a bad file stops the run before anything is written.

    Raises:
        InputError: all problems in all files, or two scenarios sharing a name.
    """
    for text in overrides or []:
        parse_override(text)  # a malformed --set is one message, not one per file
    errors: list[str] = []
    scenarios: list[Scenario] = []
    origin: dict[str, Path] = {}
    for f in scenario_files(paths):
        try:
            sc = load_scenario(f, overrides)
        except InputError as exc:
            errors.append(str(exc))
            continue
        if sc.name in origin:
            errors.append(f"{f}: name: {short(sc.name)} is already used by {origin[sc.name]}")
        origin[sc.name] = f
        scenarios.append(sc)
    if errors:
        raise InputError("\n".join(errors))
    return scenarios


def with_duration(sc: Scenario, duration: float, settle_s: float | None = None) -> Scenario:
    """``sc`` run for ``duration`` [s], validated again (may raise ``ValidationError``).

    A run cut short keeps its scenario's rates: one whose period is longer than the new
    duration falls once, at t = 0 (its period is checked against the longer of the two).

    Args:
        sc: a validated scenario.
        duration: the new ``duration_s`` [s].
        settle_s: the new ``metrics.settle_s`` [s]; by default kept, or 0 when it would
            fall at or past the new end.
    """
    data = sc.model_dump()
    data["duration_s"] = duration
    if settle_s is not None:
        data["metrics"]["settle_s"] = settle_s
    elif data["metrics"]["settle_s"] >= duration:
        data["metrics"]["settle_s"] = 0.0
    return type(sc).model_validate(data, context={"cut_from_s": sc.period_span_s})

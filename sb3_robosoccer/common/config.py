"""Configs as data: YAML read safely (``yaml.SafeLoader``) into typed, validated dataclasses.

One mechanism serves every config of the project (domains, training runs): a frozen
dataclass declares the keys, their types and defaults; :func:`build_config` checks a
mapping against it and raises :class:`ConfigError` with a one-line message that names
the source (a file) and the dotted key. Supported field types: ``int``, ``float``,
``bool``, ``str``, ``Literal[...]``, ranges ``tuple[float, float]``, nested dataclasses,
``dict[str, Any]`` (a free mapping, checked by its user), lists ``list[X]``, ``X | None``
and ``str | dict``.
"""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import yaml

__all__ = ["ConfigError", "apply_overrides", "build_config", "plain", "read_yaml"]


class _Loader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads ``1e-3`` as a float (YAML 1.1 wants ``1.0e-3``)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _safe_load(text: str) -> Any:
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass


class ConfigError(ValueError):
    """A config could not be read or validated. The message is one line.

    :param key: the dotted key the message is about, when there is one
    """

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.key = key


ErrorFactory = Callable[[str, str], ConfigError]
Minima = Mapping[str, tuple[float, bool]]


def _check(value: Any, hint: Any, key: str, err: ErrorFactory, minima: Minima) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if dataclasses.is_dataclass(hint):
        return _build(hint, value, key, err, minima)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for option in (a for a in args if a is not type(None)):
            try:
                return _check(value, option, key, err, minima)
            except ConfigError as exc:
                errors.append(exc)
        raise errors[0]
    if origin is Literal:
        if value not in args:
            raise err(key, f"must be one of {', '.join(map(str, args))}, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise err(key, f"must be true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise err(key, f"must be an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise err(key, f"must be a number, got {value!r}")
        if not math.isfinite(value):
            raise err(key, f"must be finite, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str) or not value:
            raise err(key, f"must be a non-empty string, got {value!r}")
        return value
    if origin is tuple and args == (float, float):
        if isinstance(value, bool) or isinstance(value, (int, float)):
            value = [value, value]
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise err(key, f"must be a range [lo, hi], got {value!r}")
        lo, hi = (_check(v, float, key, err, minima) for v in value)
        if lo > hi:
            raise err(key, f"range is inverted: lo {lo} > hi {hi}")
        return (lo, hi)
    if origin is list:
        if not isinstance(value, (list, tuple)):
            raise err(key, f"must be a list, got {type(value).__name__}")
        return [_check(v, args[0], f"{key}[{i}]", err, minima) for i, v in enumerate(value)]
    if origin is dict or hint is dict:
        if not isinstance(value, Mapping):
            raise err(key, f"must be a mapping, got {type(value).__name__}")
        return dict(value)
    raise TypeError(f"unsupported config type {hint!r} for {key}")  # pragma: no cover


def _build(cls: Any, data: Any, prefix: str, err: ErrorFactory, minima: Minima) -> Any:
    if isinstance(data, cls):
        data = dataclasses.asdict(data)
    if not isinstance(data, Mapping):
        raise err(prefix or "(top level)", f"must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    for key in data:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else str(key)
            raise err(where, f"unknown key (expected one of {', '.join(sorted(names))})")
    values = {}
    for name in names:
        if name not in data:
            continue
        key = f"{prefix}.{name}" if prefix else name
        values[name] = _check(data[name], hints[name], key, err, minima)
        if key in minima and values[name] is not None:
            minimum, inclusive = minima[key]
            parts = values[name] if isinstance(values[name], tuple) else (values[name],)
            if any(p < minimum or (p == minimum and not inclusive) for p in parts):
                bound = f">= {minimum}" if inclusive else f"> {minimum}"
                raise err(key, f"must be {bound}, got {data[name]!r}")
    return cls(**values)


def build_config(cls: type, data: Any, source: str, minima: Minima | None = None) -> Any:
    """Validate ``data`` (as read from YAML) into the dataclass ``cls``.

    :param source: where the data came from (a file name), the first word of every error
    :param minima: lower bounds by dotted key: ``(minimum, inclusive)``
    :raises ConfigError: an unknown key, a wrong type or a value out of range
    """

    def err(key: str, message: str) -> ConfigError:
        return ConfigError(f"{source}: {key}: {message}", key=key)

    return _build(cls, data, "", err, minima or {})


def read_yaml(path: str | Path, text: str | None = None, source: str | None = None) -> Any:
    """Parse a YAML file (or ``text`` said to come from it) with ``yaml.safe_load``.

    :raises ConfigError: the file is missing or unreadable, or is not valid YAML
    """
    source = source or str(path)
    if text is None:
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"{path}: no such file")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{path}: cannot read: {exc}") from None
    try:
        return _safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{source}: invalid YAML{where}: {problem}") from None


def plain(value: Any) -> Any:
    """A dataclass (or nested values) as plain YAML-ready data: dicts, lists, scalars."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = dataclasses.asdict(value)
    if isinstance(value, Mapping):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [plain(v) for v in value]
    return value


def apply_overrides(
    data: Mapping[str, Any], overrides: Sequence[str], source: str = "--set"
) -> dict[str, Any]:
    """Apply ``key.sub=value`` overrides to a mapping; values are parsed as YAML scalars.

    :raises ConfigError: an override without ``=`` or with an empty key
    """
    result = plain(dict(data))
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"{source}: expected key=value, got {item!r}")
        try:
            value = _safe_load(raw) if raw.strip() else raw
        except yaml.YAMLError:
            value = raw
        node = result
        parts = key.strip().split(".")
        for part in parts[:-1]:
            child = node.get(part)
            if not isinstance(child, dict):
                child = {} if child is None or not isinstance(child, Mapping) else dict(child)
                node[part] = child
            node = child
        node[parts[-1]] = value
    return result

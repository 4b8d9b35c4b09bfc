"""Typed configuration files read strictly: one reader for rssim's and jcd's configs.

`read_mapping` reads a TOML, YAML or JSON file's top-level table; `build` turns a table
into a frozen dataclass, checking every value against the field's annotation:

* unknown keys are refused, naming the known ones;
* ``bool`` takes only true/false; ``int`` only integers (not 2.7, not true);
  ``float`` any finite number (not true, not inf or NaN; integers stay integers); ``str`` only strings;
* ``tuple[T, T]`` a list of exactly that length, ``tuple[T, ...]`` a list of any length,
  each item checked as T (a dataclass T takes a list of tables, ``[[name]]`` in TOML);
* a dataclass field takes a table (recursively); ``dict`` takes a table as it is.

Errors are `ConfigError` with one line naming the file, the table and the key.  rssim and
jcd share this package and nothing else (jcd imports nothing from rssim).
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")

#: the largest config file read (a config is a few kB; /dev/zero or a video is refused)
MAX_BYTES = 1 << 20
#: the most values a config may hold once YAML's aliases are expanded (400 bytes of nested
#: anchors otherwise expand to billions), and how deep its tables and lists may nest
MAX_VALUES = 100_000
MAX_DEPTH = 64


class ConfigError(ValueError):
    pass


def read_mapping(path: str | Path) -> dict:
    """A .toml, .yaml/.yml or .json file's top-level table; one-line errors for files
    that cannot be read, are not text, or do not parse."""
    path = Path(path)
    if path.suffix not in (".toml", ".yaml", ".yml", ".json"):
        raise ConfigError(f"{path}: use a .toml, .yaml/.yml or .json config")
    try:
        if not path.is_file():
            raise ConfigError(f"{path}: cannot read config (not a regular file)")
        with open(path, "rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except OSError as e:
        raise ConfigError(f"{path}: cannot read config ({e.strerror})") from None
    if len(raw) > MAX_BYTES:
        raise ConfigError(f"{path}: larger than {MAX_BYTES >> 10} KiB: not a config")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a text file (not UTF-8)") from None
    try:
        if path.suffix == ".toml":
            import tomllib

            data = tomllib.loads(text)  # TOML itself refuses duplicate keys
        elif path.suffix == ".json":
            data = json.loads(text, object_pairs_hook=_unique_keys)
        else:
            data = _load_yaml(text) or {}
    except _DuplicateKey as e:
        raise ConfigError(f"{path}: key {e.args[0]!r} given twice in one table") from None
    except RecursionError:
        raise ConfigError(f"{path}: nested deeper than {MAX_DEPTH} tables or lists") from None
    except Exception as e:  # each parser's own error type: one line
        raise ConfigError(
            f"{path}: cannot parse config: {' '.join(str(e).split())[:300]}"
        ) from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a table at the top level")
    _check_shape(data, str(path))
    return data


class _DuplicateKey(Exception):
    pass


def _unique_keys(pairs: list) -> dict:
    """json's object_pairs_hook: a key given twice is an error (json keeps the last)."""
    out: dict = {}
    for k, v in pairs:
        if k in out:
            raise _DuplicateKey(k)
        out[k] = v
    return out


def _load_yaml(text: str):
    """yaml.safe_load, with a key given twice in one mapping refused (PyYAML keeps the last)."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    def mapping(loader, node, deep=False):
        loader.flatten_mapping(node)
        keys = [loader.construct_object(k, deep=deep) for k, _ in node.value]
        for i, k in enumerate(keys):
            if isinstance(k, (str, int, float, bool)) and k in keys[:i]:
                raise _DuplicateKey(k)
        return loader.construct_mapping(node, deep=deep)

    Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, mapping)
    return yaml.load(text, Loader=Loader)  # noqa: S506  # a SafeLoader subclass


def _check_shape(data: Any, where: str) -> None:
    """Every table's keys are strings; at most `MAX_VALUES` values once aliases are
    expanded and `MAX_DEPTH` levels of nesting (walked without recursion)."""
    count, stack = 0, [(data, 0)]
    while stack:
        value, depth = stack.pop()
        count += 1
        if count > MAX_VALUES:
            raise ConfigError(
                f"{where}: more than {MAX_VALUES} values (YAML aliases expanding?): not a config"
            )
        if depth > MAX_DEPTH:
            raise ConfigError(f"{where}: nested deeper than {MAX_DEPTH} tables or lists")
        if isinstance(value, dict):
            for k, v in value.items():
                if not isinstance(k, str):
                    raise ConfigError(f"{where}: key {k!r} is not a string (quote it)")
                stack.append((v, depth + 1))
        elif isinstance(value, list):
            stack.extend((v, depth + 1) for v in value)


def build(cls: type[T], data: Any, where: str) -> T:
    """``cls(**data)`` with every key and value checked against ``cls``'s fields."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a table, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(fields)})")
    hints = typing.get_type_hints(cls)
    return cls(**{name: _value(hints[name], value, where, name) for name, value in data.items()})


def _value(kind: Any, value: Any, table: str, key: str) -> Any:
    """``value`` of key ``key`` in table ``table`` (for messages), checked as ``kind``."""
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    where = f"{table} {key}"
    if dataclasses.is_dataclass(kind):
        return build(kind, value, f"{table} [{key}]")  # type: ignore[arg-type]
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if kind is int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if kind is float:
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise ConfigError(f"{where}: expected a number, got {_short(value)}")
        if isinstance(value, int) and abs(value) > 1e300:  # a float could not hold it
            raise ConfigError(f"{where}: {_short(value)} is out of range")
        if not math.isfinite(value):
            raise ConfigError(f"{where}: must be a finite number, got {value}")
        return value  # an integer stays one (counts in [low, high] ranges)
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if kind is tuple or origin is tuple:
        fixed = bool(args) and args[-1] is not Ellipsis
        if not isinstance(value, (list, tuple)) or (fixed and len(value) != len(args)):
            raise ConfigError(
                f"{where}: expected a list{f' of {len(args)}' if fixed else ''}, got {value!r}"
            )
        items = [
            args[0] if args and args[-1] is Ellipsis else (args[i] if args else Any)
            for i in range(len(value))
        ]
        return tuple(
            _value(k, v, table, f"{key}[{i}]") for i, (k, v) in enumerate(zip(items, value))
        )
    if kind is dict or origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a table, got {value!r}")
        check_finite(value, where)
        return value
    if origin in (typing.Union, types.UnionType):
        errors = []
        for option in args:
            try:
                return _value(option, value, table, key)
            except ConfigError as e:
                errors.append(str(e))
        raise ConfigError(errors[0])
    if kind is type(None):
        if value is not None:
            raise ConfigError(f"{where}: expected nothing, got {value!r}")
        return value
    check_finite(value, where)
    return value


def check_finite(value: Any, where: str) -> None:
    """NaN and infinity are nowhere valid, even in untyped values (JSON and YAML spell them)."""
    if isinstance(value, dict):
        for k, v in value.items():
            check_finite(v, f"{where} {k}")
    elif isinstance(value, (list, tuple)):
        for v in value:
            check_finite(v, where)
    elif isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{where}: must be a finite number, got {value}")


def _short(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters: error lines echo values, briefly."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."

"""Typed configuration: frozen dataclasses loaded from YAML or keyword arguments, strictly validated.

Every config class is a frozen dataclass whose fields carry a ``doc`` and, where it applies, a
``choices`` tuple or ``low``/``high`` bounds in their metadata. :func:`build` turns a nested mapping
into such a dataclass and raises :class:`ConfigError` naming the dotted field and the allowed values
for an unknown key, a wrong type or an out-of-range value. A preset file may start from another
preset of its group (``extends: NAME`` or a relative ``.yaml`` path) and override some of its keys
(:func:`load_preset`).
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value that is unknown, of the wrong type or out of range."""


def param(
    default: Any,
    doc: str,
    *,
    choices: tuple[Any, ...] | None = None,
    low: float | None = None,
    high: float | None = None,
) -> Any:
    """A dataclass field with documentation and validation metadata."""
    meta = {"doc": doc, "choices": choices, "low": low, "high": high}
    if isinstance(default, (list, dict)) or dataclasses.is_dataclass(default):
        return dataclasses.field(default_factory=lambda: default, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def nested(cls: type, doc: str) -> Any:
    """A dataclass field holding another config dataclass, defaulting to its defaults."""
    return dataclasses.field(default_factory=cls, metadata={"doc": doc})


def _coerce(value: Any, tp: Any, name: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, name)
            except ConfigError as err:
                errors.append(str(err))
        raise ConfigError(f"{name}: {value!r} does not match {tp}")
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(f"{name}: expected a mapping of {tp.__name__} fields, got {value!r}")
        return build(tp, value, prefix=name + ".")
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{name}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{name}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{name}: expected {len(args)} values, got {len(value)}: {value!r}")
        return tuple(_coerce(v, a, f"{name}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{name}: expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{name}: expected an integer, got {value!r}")
        return int(value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}: expected a string, got {value!r}")
        return value
    return value


def _check(value: Any, f: dataclasses.Field, name: str) -> None:
    choices = f.metadata.get("choices")
    if choices is not None and value not in choices:
        raise ConfigError(f"{name}: {value!r} is not allowed; allowed values: {', '.join(map(str, choices))}")
    low, high = f.metadata.get("low"), f.metadata.get("high")
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            continue
        if low is not None and v < low:
            raise ConfigError(
                f"{name}: {v!r} is below the allowed range [{low}, {high if high is not None else 'inf'}]"
            )
        if high is not None and v > high:
            raise ConfigError(
                f"{name}: {v!r} is above the allowed range [{low if low is not None else '-inf'}, {high}]"
            )


def build(cls: type[T], data: Mapping[str, Any] | None = None, prefix: str = "") -> T:
    """Build config dataclass ``cls`` from a (nested) mapping, validating every key and value."""
    data = dict(data or {})
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"unknown config key {prefix}{unknown[0]!s}; allowed keys: {', '.join(sorted(fields))}")
    kwargs = {}
    for key, value in data.items():
        name = prefix + key
        coerced = _coerce(value, hints[key], name)
        _check(coerced, fields[key], name)
        kwargs[key] = coerced
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{prefix.rstrip('.') or cls.__name__}: {err}") from err


def merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """Recursively merge ``override`` into ``base`` (mappings merge, everything else replaces)."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def to_dict(config: Any) -> dict[str, Any]:
    """A plain, YAML-serialisable dict of a config dataclass (tuples become lists)."""

    def plain(v: Any) -> Any:
        if isinstance(v, tuple):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return v

    return plain(dataclasses.asdict(config))


def configs_dir() -> Path:
    """The folder of the shipped YAML configs (installed package data, or the source checkout)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "configs", here.parent / "configs"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"no configs folder next to {here}")


def load_yaml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a YAML mapping; an empty file is an empty mapping."""
    with open(path, encoding="utf-8") as fh:
        data = yaml.safe_load(fh) or {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return dict(data)


def resolve_preset(name_or_path: str | os.PathLike[str], group: str) -> Path:
    """A shipped preset name (``configs/<group>/<name>.yaml``) or a path to a YAML file."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        if not path.is_file():
            raise ConfigError(f"config file {path} does not exist")
        return path
    folder = configs_dir() / group
    preset = folder / f"{name_or_path}.yaml"
    if not preset.is_file():
        names = sorted(p.stem for p in folder.glob("*.yaml"))
        raise ConfigError(
            f"unknown {group} preset {name_or_path!r}; allowed values: {', '.join(names)} or a .yaml path"
        )
    return preset


EXTENDS_KEY = "extends"
"""The preset key naming another preset (or YAML path) of the same group that this one overrides."""


def load_preset(name_or_path: str | os.PathLike[str], group: str) -> dict[str, Any]:
    """A preset's mapping (:func:`resolve_preset`), with ``extends: OTHER`` resolved: the other preset of
    the same group (name, or path relative to this file) is loaded first (itself maybe extending one) and
    this file's keys are merged over it (:func:`merge`). A preset that extends itself, directly or through
    others, is a :class:`ConfigError` naming the chain."""
    chain: list[Path] = []
    path = resolve_preset(name_or_path, group)
    layers: list[dict[str, Any]] = []
    while True:
        path = path.resolve()
        if path in chain:
            names = " -> ".join(str(p) for p in [*chain, path])
            raise ConfigError(f"{EXTENDS_KEY}: presets extend each other in a cycle: {names}")
        chain.append(path)
        data = load_yaml(path)
        parent = data.pop(EXTENDS_KEY, None)
        layers.append(data)
        if parent is None:
            break
        if not isinstance(parent, str):
            raise ConfigError(f"{path}: {EXTENDS_KEY} must be a preset name or a .yaml path, got {parent!r}")
        relative = path.parent / parent
        path = resolve_preset(relative if relative.suffix in (".yaml", ".yml") else parent, group)
    out: dict[str, Any] = {}
    for data in reversed(layers):
        out = merge(out, data)
    return out


def new_file_mode() -> int:
    """The permission bits ``open()`` gives a new file under the process's umask (``0o666 & ~umask``):
    :func:`tempfile.mkstemp` creates its files ``0o600``, which a rename would carry to the result."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename), with the
    permissions of a plain ``open(path, "wb")`` (:func:`new_file_mode`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, new_file_mode())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically as UTF-8 (see :func:`atomic_write_bytes`)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def save_yaml(config: Any, path: str | os.PathLike[str]) -> None:
    """Save a config dataclass (or mapping) as YAML, atomically."""
    data = to_dict(config) if dataclasses.is_dataclass(config) else dict(config)
    atomic_write_text(path, yaml.safe_dump(data, sort_keys=False))

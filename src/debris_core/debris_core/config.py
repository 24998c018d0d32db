"""Typed configuration dataclasses: one per node, the defaults defined once (no ROS).

Every node of the graph reads its parameters into one frozen dataclass. A field is declared
with :func:`setting`, which records what a parameter needs beyond its default: an inclusive
``range`` (shown by ``ros2 param describe`` and enforced by rclpy at start), the allowed
``choices``, and whether it may change at run time (``dynamic``; everything else is read-only).
The field's docstring (the string literal after it, PEP 257 attribute docstring) is its
description. Nested dataclasses are parameter groups: under ``name.`` (``apf.step_size``), or
at the top level with ``setting(..., flatten=True)`` (groups shared by several nodes).

The same dataclasses are read from a parameter file without ROS by :func:`from_mapping`
(the headless loop), with the same rules: unknown keys are refused, values are checked by the
dataclass. A user mistake is a :class:`ConfigError` (a ``ValueError``), reported as one line.
"""
from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import textwrap
from typing import Any, Iterator, Mapping, Sequence, Type, TypeVar

from debris_core.checks import is_real

T = TypeVar('T')
META_KEY = 'debris_config'


class ConfigError(ValueError):
    """A mistake in the user's configuration (a file, a parameter): one line, exit status 2."""


def key_name(key: Any) -> str:
    """A key of a user's file as a one-line message names it: as written if it is a printable
    string without surrounding blanks, else its ``repr`` (a key may hold a newline)."""
    if isinstance(key, str) and key and key.isprintable() and key.strip() == key:
        return key
    return repr(key)


@dataclasses.dataclass(frozen=True)
class SettingInfo:
    """What a configuration field declares beyond its default."""

    range: tuple[float, float] | None = None
    """Inclusive (low, high) bounds of a number (both ends allowed), or None."""
    choices: tuple[Any, ...] | None = None
    """The allowed values (strings or integers), or None."""
    dynamic: bool = False
    """True if a change at run time is applied (else the parameter is read-only)."""
    flatten: bool = False
    """For a nested dataclass: declare its fields at this level, not under ``name.``."""


def setting(default: Any = dataclasses.MISSING, *, default_factory: Any = dataclasses.MISSING,
            range: tuple[float, float] | None = None, choices: Sequence[Any] | None = None,
            dynamic: bool = False, flatten: bool = False) -> Any:
    """A dataclass field with its parameter information (see the module docstring)."""
    info = SettingInfo(range=None if range is None else (float(range[0]), float(range[1])),
                       choices=None if choices is None else tuple(choices),
                       dynamic=dynamic, flatten=flatten)
    return dataclasses.field(default=default, default_factory=default_factory,
                             metadata={META_KEY: info})


def setting_info(field: dataclasses.Field) -> SettingInfo:
    """The :class:`SettingInfo` of a field (defaults for a plain ``dataclasses.field``)."""
    return field.metadata.get(META_KEY, SettingInfo())


@functools.lru_cache(maxsize=None)
def field_docs(cls: type) -> dict[str, str]:
    """The attribute docstrings of a dataclass and its bases, one line each (field -> text)."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        try:
            source = textwrap.dedent(inspect.getsource(klass))
        except (OSError, TypeError):
            continue
        body = ast.parse(source).body[0].body
        for node, after in zip(body, body[1:]):
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                    and isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
                    and isinstance(after.value.value, str)):
                docs[node.target.id] = ' '.join(after.value.value.split())
    return docs


def default_of(field: dataclasses.Field) -> Any:
    """The default value of a dataclass field (``TypeError`` if it has none)."""
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    raise TypeError(f'field {field.name} needs a default to be a parameter')


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One parameter of a configuration dataclass, flattened to its ROS name."""

    name: str
    """Full parameter name (``apf.step_size``)."""
    path: tuple[str, ...]
    """Field names from the top dataclass to this field."""
    default: Any
    """Default value (a tuple default is given as a list, the ROS array form)."""
    description: str
    """The field's docstring."""
    info: SettingInfo
    """Range, choices, dynamic."""
    annotation: str = ''
    """The field's type annotation as written (``tuple[str, ...]``: an array of strings)."""


def parameters(cls: type, prefix: str = '') -> Iterator[Parameter]:
    """Every parameter of dataclass ``cls``, nested groups expanded, in field order.

    Fields whose default is None or a mapping have no ROS parameter type and are skipped (the
    dataclass default applies).
    """
    yield from _parameters(cls, prefix, ())


def _parameters(cls: type, prefix: str, path: tuple[str, ...]) -> Iterator[Parameter]:
    docs = field_docs(cls)
    for field in dataclasses.fields(cls):
        if not field.init:
            continue
        default = default_of(field)
        info = setting_info(field)
        if dataclasses.is_dataclass(default):
            sub = prefix if info.flatten else f'{prefix}{field.name}.'
            yield from _parameters(type(default), sub, path + (field.name,))
            continue
        if default is None or isinstance(default, dict):
            continue
        if isinstance(default, tuple):
            default = list(default)
        yield Parameter(f'{prefix}{field.name}', path + (field.name,), default,
                        docs.get(field.name, ''), info, str(field.type))


def values_of(obj: Any) -> dict[tuple[str, ...], Any]:
    """The parameter values of a configuration object, keyed by field path (see build)."""
    out = {}
    for param in parameters(type(obj)):
        value = obj
        for name in param.path:
            value = getattr(value, name)
        out[param.path] = list(value) if isinstance(value, tuple) else value
    return out


def build(cls: Type[T], values: Mapping[tuple[str, ...], Any], where: str = '') -> T:
    """Build dataclass ``cls`` from values keyed by field path; ``ConfigError`` naming ``where``.

    Missing fields keep their defaults. Lists are given back as tuples where the default is a
    tuple. Each value is checked against its field's ``choices`` and ``range`` first; then the
    dataclass's own ``__post_init__`` checks the whole; its ``ValueError`` (or a ``TypeError``
    of a wrong type) becomes a one-line ``ConfigError``.
    """
    return _build(cls, values, (), where)


def _build(cls: type, values: Mapping[tuple[str, ...], Any], path: tuple[str, ...],
           where: str) -> Any:
    kwargs = {}
    label = '.'.join(path)
    for field in dataclasses.fields(cls):
        if not field.init:
            continue
        key = path + (field.name,)
        default = default_of(field)
        if dataclasses.is_dataclass(default):
            kwargs[field.name] = _build(type(default), values, key, where)
        elif key in values:
            value = values[key]
            _check_setting(field, value, f'{where}{label + "." if label else ""}')
            kwargs[field.name] = tuple(value) if isinstance(default, tuple) else value
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f'{where}{label + ": " if label else ""}{exc}') from None


def _check_setting(field: dataclasses.Field, value: Any, prefix: str) -> None:
    """Check a value against the field's declared ``choices`` and ``range``."""
    info = setting_info(field)
    if info.choices is not None and value not in info.choices:
        raise ConfigError(f'{prefix}{field.name}: must be one of {list(info.choices)}, '
                          f'got {value!r}')
    if info.range is not None:
        low, high = info.range
        items = value if isinstance(value, (list, tuple)) else [value]
        if not all(is_real(item) and low <= item <= high for item in items):
            raise ConfigError(f'{prefix}{field.name}: must be a number in [{low:g}, '
                              f'{high:g}], got {value!r}')


def from_mapping(cls: Type[T], data: Mapping[str, Any], where: str = '') -> T:
    """Build ``cls`` from a ``ros__parameters`` mapping (nested groups or dotted names).

    The rules of a node: unknown names are refused (a typo would otherwise fly with the
    default), values are checked by the dataclass. ``where`` prefixes every error (``file:
    node: ``).
    """
    known = {p.name: p for p in parameters(cls)}
    values: dict[tuple[str, ...], Any] = {}
    for name, value in _flatten(data):
        if name not in known:
            raise ConfigError(f'{where}{key_name(name)}: unknown parameter (typo? known: '
                              f'{", ".join(sorted(known))})')
        values[known[name].path] = value
    return build(cls, values, where)


def _flatten(data: Mapping[str, Any], prefix: str = '') -> Iterator[tuple[str, Any]]:
    """``{'apf': {'step_size': 0.01}}`` -> ``('apf.step_size', 0.01)``, as ROS reads YAML."""
    for key, value in data.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            yield from _flatten(value, f'{name}.')
        else:
            yield name, value

"""Message types as rosbag2 names and describes them: ``pkg/msg/Type``, definitions, hashes.

* :func:`normalize_type_name`: ``pkg/Type`` or ``pkg/msg/Type`` to ``pkg/msg/Type``.
* :class:`MessageDefinitionSource`: the schema data of a bag, i.e. the ``.msg`` text of a type
  followed by every dependency, each after a line of 80 ``=`` and a line ``MSG: pkg/Type``
  (depth first, dependencies of one file in sorted order, each type once), exactly as
  ``rosbag2_cpp::LocalMessageDefinitionSource`` builds it from the ``.msg`` files found
  through the ament index; and the ``RIHS01_...`` type hashes rosidl installed.
* :func:`message_class`: the Python class of a type, for the nodes that subscribe or
  publish serialized messages.

This module does not import rclpy (only :func:`message_class` imports message packages).
"""
from __future__ import annotations

import importlib
import json
from pathlib import Path
import re

DEFINITION_SEPARATOR = '=' * 80
MAX_DEFINITION_DEPTH = 50                # rosbag2's recursion limit for nested definitions

# Field types in .msg text: "pkg/Type[] name" -> pkg/Type (rosbag2's MSG_FIELD_TYPE_REGEX).
_MSG_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string'})
_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_RE = re.compile(rf'^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$')


def normalize_type_name(type_name: str) -> str:
    """Return ``pkg/msg/Type`` for ``pkg/Type`` or ``pkg/msg/Type``; ValueError otherwise."""
    match = _TYPE_RE.match(type_name) if isinstance(type_name, str) else None
    if match is None:
        raise ValueError(f'message type {type_name!r} is not of the form pkg/msg/Type')
    package, namespace, name = match.groups()
    return f'{package}/{namespace or "msg"}/{name}'


def message_class(type_name: str):
    """Import the Python class of ``pkg/msg/Type``; ValueError if it is not installed."""
    package, namespace, name = normalize_type_name(type_name).split('/')
    try:
        return getattr(importlib.import_module(f'{package}.{namespace}'), name)
    except (ImportError, AttributeError):
        raise ValueError(f'message type {type_name} is not installed') from None


class MessageDefinitionSource:
    """Full message definition texts and type hashes from the installed ``.msg`` files.

    Packages are found with ``ament_index_python`` (``AMENT_PREFIX_PATH`` must list the
    prefix holding ``share/<pkg>/msg/<Type>.msg``). Results are cached per type.
    """

    def __init__(self) -> None:
        """Create an empty cache."""
        self._texts: dict[str, str] = {}
        self._full: dict[str, str] = {}
        self._hashes: dict[str, str] = {}

    @staticmethod
    def _share_file(type_name: str, suffix: str) -> Path:
        from ament_index_python.packages import (PackageNotFoundError,
                                                 get_package_share_directory)
        package, namespace, name = normalize_type_name(type_name).split('/')
        try:
            share = get_package_share_directory(package)
        except (PackageNotFoundError, ValueError, LookupError):
            raise ValueError(f'package {package!r} of {type_name} is not in the ament index '
                             '(is AMENT_PREFIX_PATH set?)') from None
        return Path(share) / namespace / f'{name}{suffix}'

    def message_text(self, type_name: str) -> str:
        """Return the text of the ``.msg`` file of ``type_name`` (``pkg/Type`` or full)."""
        key = normalize_type_name(type_name)
        if key not in self._texts:
            path = self._share_file(key, '.msg')
            try:
                self._texts[key] = path.read_text(encoding='utf-8')
            except OSError:
                raise ValueError(f'no .msg definition for {key} ({path})') from None
        return self._texts[key]

    @staticmethod
    def dependencies(text: str, package: str) -> list[str]:
        """Return the sorted ``pkg/Type`` names a ``.msg`` text refers to (rosbag2 rules)."""
        deps = set()
        for match in _MSG_FIELD_TYPE_RE.finditer(text):
            field_type = match.group(1)
            if field_type in _PRIMITIVE_TYPES:
                continue
            deps.add(field_type if '/' in field_type else f'{package}/{field_type}')
        return sorted(deps)

    def full_text(self, type_name: str) -> str:
        """Return the concatenated definition of ``type_name`` with all its dependencies."""
        root = normalize_type_name(type_name)
        if root in self._full:
            return self._full[root]
        seen: set[str] = set()

        def append(name: str, depth: int) -> str:
            if depth <= 0:
                raise ValueError(f'definition of {root} nests deeper than '
                                 f'{MAX_DEFINITION_DEPTH} levels')
            text = self.message_text(name)
            result = text
            for dep in self.dependencies(text, name.split('/')[0]):
                if dep not in seen:
                    seen.add(dep)
                    result += f'\n{DEFINITION_SEPARATOR}\nMSG: {dep}\n'
                    result += append(dep, depth - 1)
            return result

        self._full[root] = append(root, MAX_DEFINITION_DEPTH)
        return self._full[root]

    def type_hash(self, type_name: str) -> str:
        """Return the ``RIHS01_...`` type description hash rosidl generated for the type."""
        key = normalize_type_name(type_name)
        if key not in self._hashes:
            path = self._share_file(key, '.json')
            try:
                data = json.loads(path.read_text(encoding='utf-8'))
                hashes = {h['type_name']: h['hash_string'] for h in data['type_hashes']}
                self._hashes[key] = hashes[key]
            except (OSError, ValueError, KeyError, TypeError):
                raise ValueError(f'no type description hash for {key} ({path})') from None
        return self._hashes[key]

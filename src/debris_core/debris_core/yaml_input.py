"""Reading a user's YAML file (a world, a parameter file) so that any byte stream gives one line.

:func:`load_yaml_file` is the one reader of every YAML file the project reads: worlds, the
launcher's and the headless loop's parameter files (so the bench inputs), each node's
``--params-file`` (checked by the runner before rcl parses it) and a bag's ``metadata.yaml``
(:func:`parse_yaml_text` for the QoS profiles embedded in a bag). Whatever the file holds,
it returns the parsed data or raises :class:`~debris_core.config.ConfigError` with one line
naming the file and what is wrong:

* unreadable (missing, a folder, no permission): the OS reason;
* larger than :data:`MAX_FILE_BYTES` (a world or parameter file is a few kB): refused before
  it is read whole;
* not UTF-8 (a binary file, a Latin-1 text): the offset of the first bad byte;
* not YAML, or YAML with more than one document: the parser's reason and line;
* an alias (``*name``): refused, as ROS's parameter-file parser (``rcl_yaml_param_parser``:
  "Will not support aliasing") refuses it; this also makes "billion laughs" anchor bombs
  impossible;
* nested deeper than :data:`MAX_DEPTH` collections: refused while composing (no Python
  recursion limit is reached);
* a key twice in one mapping (YAML requires unique keys; PyYAML would keep the last value
  silently): refused, naming the key and both lines;
* a scalar no Python value can hold (an integer of more than 4300 digits, a timestamp of
  month 13): the constructor's reason.

Safe YAML only (``yaml.SafeLoader``: no Python objects are built). No ROS here.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from yaml.composer import ComposerError
from yaml.constructor import ConstructorError

from debris_core.config import ConfigError

MAX_FILE_BYTES = 4 * 1024 * 1024  # bytes; the default world is 1.5 kB, the mission file 4 kB
MAX_DEPTH = 32                    # nested mappings/sequences; the parameter files use 3


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader without aliases and with a nesting limit (see the module docstring)."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise ComposerError(None, None, f'alias *{event.anchor} is not supported (ROS '
                                f'parameter files have none): write the value out',
                                event.start_mark)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise ComposerError(None, None, f'nested deeper than {MAX_DEPTH} levels',
                                    self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        if isinstance(node, yaml.MappingNode):
            first_line: dict[Any, int] = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    seen = key in first_line
                except TypeError:  # unhashable: the base constructor says so
                    continue
                if seen:
                    raise ConstructorError(
                        None, None, f'duplicate key {key!r} (first on line '
                        f'{first_line[key]}): a key appears once per mapping',
                        key_node.start_mark)
                first_line[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


def load_yaml_file(path: str | Path, what: str) -> Any:
    """Parse the YAML file ``path`` (``what`` names it: 'world file', 'parameter file').

    Returns the data (None for an empty file); ConfigError with one line otherwise.
    """
    path = Path(path)
    try:
        with open(path, 'rb') as stream:
            raw = stream.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read {what}: {exc.strerror}') from None
    if len(raw) > MAX_FILE_BYTES:
        raise ConfigError(f'{path}: larger than {MAX_FILE_BYTES // (1024 * 1024)} MiB: not a '
                          f'{what}')
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise ConfigError(f'{path}: not UTF-8 text (byte {exc.start}): a {what} is YAML') \
            from None
    return parse_yaml_text(text, str(path), what)


def parse_yaml_text(text: str, source: str, what: str) -> Any:
    """Parse YAML ``text`` by the rules of :func:`load_yaml_file` (``source`` names it in the
    one-line ConfigError): for YAML embedded in another file (a bag's QoS profiles)."""
    try:
        loader = _StrictLoader(text)
        try:
            return loader.get_single_data()
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' (line {mark.line + 1})' if mark is not None else ''
        problem = getattr(exc, 'problem', None)
        reason = f': {_one_line(problem)}' if problem else ''
        raise ConfigError(f'{source}: not valid YAML{where}{reason}') from None
    except (ValueError, OverflowError, RecursionError) as exc:  # a scalar Python cannot hold
        raise ConfigError(f'{source}: not a valid {what}: {_one_line(str(exc))}') from None


def _one_line(text: str) -> str:
    return ' '.join(str(text).split())

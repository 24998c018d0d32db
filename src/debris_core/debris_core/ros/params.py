"""Declare a tuning dataclass as ROS parameters, one parameter per field.

``declare_config(node, 'apf', ApfConfig)`` declares ``apf.step_size``, ``apf.max_steps``, ...
with the dataclass defaults, so the parameter types are the field types (a YAML value of the
wrong type is rejected by rclpy), and builds the dataclass, whose ``__post_init__`` validates
the values in one place. Errors name the parameter. Fields whose default is None or a dict
have no ROS parameter type and are not exposed (the dataclass default applies).
"""
from __future__ import annotations

import dataclasses
from typing import Type, TypeVar

from rclpy.node import Node

T = TypeVar('T')


def declare_config(node: Node, prefix: str, cls: Type[T]) -> T:
    """Declare one parameter per field of dataclass ``cls`` under ``prefix`` and build it.

    An empty ``prefix`` declares the fields as top-level parameters (``name``, not ``.name``).
    """
    values = {}
    for field in dataclasses.fields(cls):
        if not field.init:
            continue
        if field.default is not dataclasses.MISSING:
            default = field.default
        elif field.default_factory is not dataclasses.MISSING:
            default = field.default_factory()
        else:
            raise TypeError(f'{cls.__name__}.{field.name} needs a default to be a parameter')
        if default is None or isinstance(default, dict):
            continue  # no ROS parameter type for None or a mapping: not exposed, default kept
        if isinstance(default, tuple):
            default = list(default)
        name = f'{prefix}.{field.name}' if prefix else field.name
        values[field.name] = node.declare_parameter(name, default).value
    try:
        return cls(**values)
    except ValueError as exc:
        raise ValueError(f'parameters {prefix}.*: {exc}' if prefix else f'parameter {exc}') \
            from None


def reject_unknown_parameters(node: Node) -> None:
    """Raise ``ValueError`` if a parameter file or ``-p`` set a parameter the node never declared.

    rclpy silently ignores overrides of undeclared parameters, so a typo in a YAML file
    (``a_maxx: 0.3``) would fly with the default. The overrides are read from rclpy's node
    (``_parameter_overrides``: there is no public accessor in Jazzy).
    """
    overrides = getattr(node, '_parameter_overrides', {})
    unknown = sorted(set(overrides) - set(node._parameters))
    if unknown:
        raise ValueError(f'parameter {unknown[0]}: unknown to node {node.get_name()!r} '
                         f'(typo? declared: {", ".join(sorted(node._parameters))})')

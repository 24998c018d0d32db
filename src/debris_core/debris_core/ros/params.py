"""Declare a configuration dataclass as ROS parameters, one parameter per field.

``declare_config(node, '', PlannerParams)`` declares every field of the dataclass (nested
groups as ``apf.step_size``, ...; see :mod:`debris_core.config`) with its default, a
``ParameterDescriptor`` (the field's docstring as description, its range, read-only unless
the field is ``dynamic``), and builds the dataclass from the values, whose checks then run in
one place. The parameter types are the default's types, so a YAML value of the wrong type is
rejected by rclpy; errors name the parameter.
"""
from __future__ import annotations

from typing import Callable, Type, TypeVar

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter

from debris_core.config import build, ConfigError, Parameter, parameters, values_of

T = TypeVar('T')
_EMPTY_ARRAY_TYPES = {'tuple[str, ...]': RosParameter.Type.STRING_ARRAY,
                      'tuple[float, ...]': RosParameter.Type.DOUBLE_ARRAY,
                      'tuple[int, ...]': RosParameter.Type.INTEGER_ARRAY}


def descriptor(param: Parameter) -> ParameterDescriptor:
    """The ``ParameterDescriptor`` of one configuration parameter."""
    desc = ParameterDescriptor(name=param.name, description=param.description,
                               read_only=not param.info.dynamic)
    if param.info.choices is not None:
        desc.additional_constraints = f'one of {", ".join(map(str, param.info.choices))}'
    if param.info.range is not None:
        low, high = param.info.range
        sample = param.default[0] if isinstance(param.default, list) and param.default \
            else param.default
        if isinstance(sample, bool):
            pass
        elif isinstance(sample, int):
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
        elif isinstance(sample, float):
            desc.floating_point_range = [FloatingPointRange(from_value=low, to_value=high,
                                                            step=0.0)]
    return desc


def declare_config(node: Node, prefix: str, cls: Type[T]) -> T:
    """Declare one parameter per field of dataclass ``cls`` under ``prefix`` and build it.

    An empty ``prefix`` declares the fields as top-level parameters (``name``, not ``.name``).
    A value the dataclass refuses is a :class:`~debris_core.config.ConfigError` naming the
    parameter.
    """
    values = {}
    for param in parameters(cls, f'{prefix}.' if prefix else ''):
        # an empty array default has no ROS type of its own: the annotation gives it
        default = (_EMPTY_ARRAY_TYPES.get(param.annotation, RosParameter.Type.STRING_ARRAY)
                   if param.default == [] else param.default)
        try:
            value = node.declare_parameter(param.name, default, descriptor(param)).value
            if value is None:  # an array declared by its type, not overridden
                value = param.default
        except InvalidParameterValueException:  # outside the descriptor's range
            low, high = param.info.range
            raise ConfigError(f'parameter {param.name}: must be in [{low:g}, {high:g}], got '
                              f'{_override(node, param.name)!r}') from None
        except InvalidParameterTypeException:
            raise ConfigError(f'parameter {param.name}: must be of the type of its default '
                              f'{param.default!r} ({type(param.default).__name__}), got '
                              f'{_override(node, param.name)!r}') from None
        values[param.path] = value
    return build(cls, values, f'parameters {prefix}.*: ' if prefix else 'parameter ')


def _override(node: Node, name: str) -> object:
    """The value a parameter file or ``-p`` gave ``name`` (rclpy keeps no public accessor)."""
    override = getattr(node, '_parameter_overrides', {}).get(name)
    return None if override is None else override.value


def apply_changes(node: Node, prefix: str, current: Callable[[], T],
                  apply: Callable[[T], None]) -> None:
    """Apply run-time changes of the dynamic parameters of ``current()`` through ``apply``.

    ``ros2 param set`` of a dynamic field is checked with the same rules as at start (the
    dataclass is built again with the new value); a value it refuses is reported back with
    the one-line reason and nothing changes. Read-only fields are refused by rclpy itself
    (their descriptors). The new configuration reaches ``apply`` before the next callback of
    the node's executor, so it takes effect at the node's next step.
    """
    cls = type(current())
    known = {p.name: p for p in parameters(cls, f'{prefix}.' if prefix else '')}

    def on_set(changes) -> SetParametersResult:
        values = values_of(current())
        ours = [c for c in changes if c.name in known]
        if not ours:
            return SetParametersResult(successful=True)
        for change in ours:
            values[known[change.name].path] = change.value
        try:
            new = build(cls, values, 'parameter ')
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        apply(new)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def reject_unknown_parameters(node: Node) -> None:
    """Raise ``ConfigError`` if a parameter file or ``-p`` set a parameter the node never declared.

    rclpy silently ignores overrides of undeclared parameters, so a typo in a YAML file
    (``a_maxx: 0.3``) would fly with the default. The overrides are read from rclpy's node
    (``_parameter_overrides``: there is no public accessor in Jazzy).
    """
    overrides = getattr(node, '_parameter_overrides', {})
    unknown = sorted(set(overrides) - set(node._parameters))
    if unknown:
        raise ConfigError(f'parameter {unknown[0]}: unknown to node {node.get_name()!r} '
                          f'(typo? declared: {", ".join(sorted(node._parameters))})')

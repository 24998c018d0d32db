"""Topic remapping rules ``FROM:=TO`` (as ``--ros-args -r`` and ``ros2 bag play --remap``).

Both names must be absolute, expanded topic names; they are checked with rclpy's own
validation, and a bad rule is a one-line ``ValueError`` naming it.
"""
from __future__ import annotations

from rclpy.exceptions import InvalidTopicNameException
from rclpy.validate_full_topic_name import validate_full_topic_name

EXAMPLE = '/chaser/odom:=/fc/nav/odom'


def parse_remap_rule(rule: str) -> tuple[str, str]:
    """Split ``'FROM:=TO'`` into ``(FROM, TO)``, both valid absolute topic names.

    ValueError with one line naming the rule (and the bad name) otherwise.
    """
    source, sep, target = str(rule).partition(':=')
    if not sep:
        raise ValueError(f'{rule!r}: must be FROM:=TO (e.g. {EXAMPLE})')
    for what, name in (('FROM', source), ('TO', target)):
        try:
            validate_full_topic_name(name)
        except InvalidTopicNameException as exc:  # its message spans three lines
            reason = str(exc).splitlines()[0].replace('Invalid topic name: ', '').rstrip(':')
            raise ValueError(f'{rule!r}: {what} {name!r}: {reason}') from None
    return source, target

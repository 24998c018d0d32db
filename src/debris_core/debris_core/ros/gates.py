"""Start gates: wait for the subscribers that must hear a publisher, by node name.

A node's first message on a stream must not be lost: the lockstep simulator's first
odometry, the planner's first status, the NMPC's first command. Before publishing it, the node
checks that every node it awaits has a subscription on the topic, found by name in the
graph (``get_subscriptions_info_by_topic``) and matched (``get_subscription_count``). The
names are the contract's consumers of the topic (:data:`debris_core.topics.CONSUMERS`,
``await_consumers``) plus any listed in ``await_nodes`` (a recorder, a monitor): relative
names are in the node's own namespace, absolute ones as given.
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.publisher import Publisher

from debris_core.topics import CONSUMERS


def awaited(node: Node, topic: str, await_consumers: bool,
            await_nodes: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """Fully qualified names of the nodes that must subscribe to ``topic`` (contract name)."""
    names = list(CONSUMERS.get(topic, ())) if await_consumers else []
    names += [n for n in await_nodes if n not in names]
    return tuple(qualified(node.get_namespace(), n) for n in names)


def qualified(namespace: str, name: str) -> str:
    """``name`` in ``namespace`` (absolute names are kept)."""
    if name.startswith('/'):
        return name
    return f'{namespace.rstrip("/")}/{name}'


def missing_subscribers(node: Node, publisher: Publisher, names: tuple[str, ...]) -> list[str]:
    """The awaited nodes not yet subscribed (and matched) to ``publisher``'s topic."""
    if not names:
        return []
    present = {qualified(info.node_namespace, info.node_name)
               for info in node.get_subscriptions_info_by_topic(publisher.topic_name)}
    missing = [n for n in names if n not in present]
    if not missing and publisher.get_subscription_count() < len(names):
        missing = ['(discovered, not yet matched)']
    return missing

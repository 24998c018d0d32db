"""The ROS 2 network a run uses: isolated (a free domain, localhost discovery) or the caller's.

Every participant on the same ``ROS_DOMAIN_ID`` that discovery reaches can publish on the
graph's topics (acceleration commands included): DDS Security is not available with the PyPI
wheels (README, "Security"). A simulator run needs nobody else, so by default it is isolated:

* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: discovery stays on this machine;
* ``ROS_STATIC_PEERS`` cleared: no peer outside it is contacted;
* ``ROS_DOMAIN_ID``: a domain no participant on this machine uses (:func:`free_domain_id`),
  so the run neither hears nor disturbs another run, a test or a user's nodes.

A flight-computer run (and a simulator run with ``--open-network``) takes the caller's
environment as it is: the flight computer must be on the same domain, and on another machine
discovery needs ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (or ``ROS_STATIC_PEERS``).
"""
from __future__ import annotations

import contextlib
import os
import socket
from typing import Iterator, Mapping

# Fast DDS's default port mapping (RTPS 2.x): the unicast discovery (metatraffic) port of
# participant i on domain d is PB + DG * d + D1 + PG * i.
PORT_BASE, DOMAIN_GAIN, PARTICIPANT_GAIN, UNICAST_OFFSET = 7400, 250, 2, 10
PROBED_PARTICIPANTS = 4  # a domain is in use if one of its first participants' ports is taken
# Domains 0-101 keep every port below Linux's ephemeral range (ROS 2 docs); 0 is everybody's
# default, so never picked.
DOMAIN_RANGE = range(1, 102)
NETWORK_VARIABLES = ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS')


def domain_in_use(domain: int) -> bool:
    """True if a DDS participant on this machine holds one of the domain's first ports."""
    for index in range(PROBED_PARTICIPANTS):
        port = PORT_BASE + DOMAIN_GAIN * domain + UNICAST_OFFSET + PARTICIPANT_GAIN * index
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind(('', port))
            except OSError:
                return True
    return False


def free_domain_id(start: int | None = None) -> int:
    """A domain no participant on this machine uses, searched from ``start`` (default: from
    the process id, so two launchers started together try different domains first)."""
    span = len(DOMAIN_RANGE)
    offset = (os.getpid() if start is None else start - DOMAIN_RANGE.start) % span
    for k in range(span):
        domain = DOMAIN_RANGE.start + (offset + k) % span
        if not domain_in_use(domain):
            return domain
    raise OSError(f'every ROS domain in {DOMAIN_RANGE.start}-{DOMAIN_RANGE.stop - 1} is in '
                  f'use on this machine')


def isolated_network() -> dict[str, str]:
    """The environment of an isolated run (module docstring); '' clears a variable."""
    return {'ROS_DOMAIN_ID': str(free_domain_id()),
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': ''}


def describe(env: Mapping[str, str]) -> str:
    """One phrase: the domain and discovery range an environment gives the nodes."""
    return (f'ROS domain {env.get("ROS_DOMAIN_ID") or "0"}, discovery '
            f'{env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "SUBNET (default)"}'
            + (f', static peers {env["ROS_STATIC_PEERS"]}' if env.get('ROS_STATIC_PEERS')
               else ''))


def with_network(base: Mapping[str, str], network: Mapping[str, str]) -> dict[str, str]:
    """``base`` with the network variables of ``network`` (an empty value removes one)."""
    env = dict(base)
    for key, value in network.items():
        if value:
            env[key] = value
        else:
            env.pop(key, None)
    return env


@contextlib.contextmanager
def process_network(network: Mapping[str, str]) -> Iterator[None]:
    """Set the network variables in this process (rclpy reads them at ``init``), then restore
    them: for the launcher's own node."""
    saved = {key: os.environ.get(key) for key in network}
    try:
        for key, value in network.items():
            if value:
                os.environ[key] = value
            else:
                os.environ.pop(key, None)
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value

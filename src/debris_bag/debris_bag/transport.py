"""The recorder's middleware transport, chosen before rclpy creates its participant.

A best-effort sample (a flight computer's odometry) the recorder's middleware did not take in
time is gone: nobody resends it. With Fast DDS's defaults a recorder whose threads did not run
for about two seconds (a loaded host, CPU steal, a debugger; reproduced with SIGSTOP) lost
*every* best-effort sample of that time, although its queues had room: every process that has
a shared-memory port open checks the port's listeners about once per health-check time-out
(1 s by default), and a listener that did not wait again since the last check is taken for
dead: the port is marked failed and what is queued in it dropped. Its port also holds only
512 messages, 1.8 s of what a flight sends the recorder. :data:`PROFILE_FILE`
(``recorder_transport.xml``, which says what each value buys and costs) keeps Fast DDS's
built-in transports (shared memory and UDPv4) with a 3 s health check and an 8192-message
port, for the recorder's participant only (the port's creator sets both for every process).

It is used only where the user made no choice of their own (:func:`choose_transport`): a
profile named in ``FASTRTPS_DEFAULT_PROFILES_FILE``, a ``DEFAULT_FASTRTPS_PROFILES.xml`` in the
working directory (Fast DDS loads it), ``FASTDDS_BUILTIN_TRANSPORTS`` or another middleware
(``RMW_IMPLEMENTATION``) are left alone, and the recorder logs which one it runs with.

Measured side by side (``make bench-stall``, README "Reliability"): a 2.5 s stall lost the
whole stall in 5 of 8 trials with the defaults and 3 of 8 with the profile, idle or beside
two busy loops: no significant difference, so something else drops the queue too, not
found. What this cannot fix either: a stall longer than the health check (3 s); a sender's own
shared-memory segment (512 KB by default, its choice) recycles the oldest buffers a stalled
recorder has not read yet, so a recorder stalled longer than that segment holds of the
sender's traffic (about 2.9 s of the flight-computer stand-in's ~180 messages/s) loses samples
of it; over UDP (a flight computer on another machine) a stall of more than about 2 s lost
every best-effort sample of it in trials here, for a reason not found. The recorder counts
such losses from the publishers' sequence numbers, and the launcher then claims no success
from the bag.
"""
from __future__ import annotations

from pathlib import Path
from typing import MutableMapping

PROFILE_FILE = Path(__file__).with_name('recorder_transport.xml')
PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'  # Fast DDS 2.x: the XML profile file to load
BUILTIN_TRANSPORTS_ENV = 'FASTDDS_BUILTIN_TRANSPORTS'  # Fast DDS 2.13+: built-in choice
CWD_PROFILE = 'DEFAULT_FASTRTPS_PROFILES.xml'  # loaded from the working directory if present
RMW_ENV = 'RMW_IMPLEMENTATION'
FASTDDS_RMWS = ('rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')  # Jazzy's default is the first


class TransportProfileMissing(ValueError):
    """The profile file is not where the package installs it (a broken installation)."""


def choose_transport(environ: MutableMapping[str, str], cwd: Path) -> str:
    """Name :data:`PROFILE_FILE` in ``environ`` unless the user chose a transport; describe it.

    Call before ``rclpy.init`` (Fast DDS reads the variable when the participant is created).
    Returns one line for the log saying which transport configuration the recorder runs with;
    raises :class:`TransportProfileMissing` if the profile is needed but not installed.
    """
    rmw = environ.get(RMW_ENV, '')
    if rmw and rmw not in FASTDDS_RMWS:
        return f'transport: the defaults of {rmw} ({RMW_ENV})'
    if environ.get(PROFILE_ENV):
        return f'transport: the profile {environ[PROFILE_ENV]} ({PROFILE_ENV})'
    if (cwd / CWD_PROFILE).is_file():
        return f'transport: the profile {cwd / CWD_PROFILE} (working directory)'
    if environ.get(BUILTIN_TRANSPORTS_ENV):
        return f'transport: {environ[BUILTIN_TRANSPORTS_ENV]} ({BUILTIN_TRANSPORTS_ENV})'
    if not PROFILE_FILE.is_file():
        raise TransportProfileMissing(f'{PROFILE_FILE} is missing: the debris_bag installation '
                                      'is incomplete (rebuild it)')
    environ[PROFILE_ENV] = str(PROFILE_FILE)
    return f'transport: {PROFILE_FILE.name} (stall-tolerant shared memory, UDPv4)'

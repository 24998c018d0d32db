"""Processes the tests and benchmarks start on their own (outside the launcher)."""
from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys
from typing import Mapping

import yaml

RECORDER_NODE = 'recorder'  # the recorder's node name (its parameter-file section)


def start_recorder(params: dict, work: Path, name: str = 'recorder',
                   domain: int | None = None,
                   env: Mapping[str, str] | None = None) -> tuple[subprocess.Popen, Path]:
    """Start the recorder alone in its own process, as benchmarks and tests need it.

    ``params`` are its ``ros__parameters`` (written to ``work/<name>.yaml``); its output goes
    to ``work/<name>.log``; ``env`` is its environment (default: this process's), in which
    ``domain`` sets ``ROS_DOMAIN_ID`` (default: the environment's).
    Returns the process and the log path.
    """
    params_file = work / f'{name}.yaml'
    params_file.write_text(yaml.safe_dump({RECORDER_NODE: {'ros__parameters': params}}))
    log = work / f'{name}.log'
    env = dict(os.environ if env is None else env)
    if domain is not None:
        env['ROS_DOMAIN_ID'] = str(domain)
    with open(log, 'wb') as out:
        proc = subprocess.Popen(
            [sys.executable, '-m', 'debris_bag.recorder_node', '--ros-args',
             '--params-file', str(params_file)],
            stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env)
    return proc, log

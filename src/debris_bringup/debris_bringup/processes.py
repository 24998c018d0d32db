"""The child processes of one run: start as ``ros2 run`` would, stop, respawn."""
from __future__ import annotations

import os
from pathlib import Path
import shlex
import signal
import subprocess
import time

from ament_index_python.packages import get_package_prefix, PackageNotFoundError

from debris_bringup.params import NodeSpec, UserError

STOP_GRACE_S = 10.0  # s, wall: SIGINT, then SIGKILL after this


def executable(package: str, name: str) -> Path:
    """Return the installed executable of a package, as ``ros2 run`` finds it."""
    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise UserError(f'package {package!r} not found on AMENT_PREFIX_PATH '
                        f'(run `make build` and `source scripts/env.sh`)') from None
    path = prefix / 'lib' / package / name
    if not os.access(path, os.X_OK):
        raise UserError(f'{path}: executable missing (rebuild with `make build`)')
    return path


class Graph:
    """The child processes of one run."""

    def __init__(self, logs: Path, commands_file: Path | None = None,
                 env: dict[str, str] | None = None) -> None:
        self.logs = logs
        self.base_env = dict(env) if env is not None else dict(os.environ)  # network etc.
        self.commands_file = commands_file
        self.procs: dict[str, subprocess.Popen] = {}
        self.commands: dict[str, list[str]] = {}
        self.env: dict[str, dict] = {}
        self.respawns: dict[str, int] = {}
        self.hosts: dict[str, str] = {}  # node -> the process it runs in (composed), by name

    def start(self, spec: NodeSpec) -> None:
        """Start one node process as ``ros2 run`` would, with the spec's arguments."""
        self.commands[spec.name] = [str(executable(spec.package, spec.executable)),
                                    *spec.arguments, '--ros-args', *spec.ros_arguments]
        self.env[spec.name] = dict(os.environ, **dict(spec.env))
        if self.commands_file is not None:
            with open(self.commands_file, 'a', encoding='utf-8') as f:
                f.write(f'{spec.name}: {shlex.join(self.commands[spec.name])}\n')
        self._spawn(spec.name, 'wb')

    def restart(self, name: str, extra: list[str] | None = None) -> None:
        """Start a process again with the same command and ``extra`` ROS arguments (e.g.
        ``['-p', 'start_leg:=2']``, after the parameter file: they take precedence); its log
        is appended to."""
        self.respawns[name] = self.respawns.get(name, 0) + 1
        if extra:
            with open(self.commands_file or os.devnull, 'a', encoding='utf-8') as f:
                f.write(f'{name} (restart {self.respawns[name]}): '
                        f'{shlex.join(self.commands[name] + extra)}\n')
        self._spawn(name, 'ab', extra or [])

    def _spawn(self, name: str, mode: str, extra: list[str] | None = None) -> None:
        log = open(self.logs / f'{name}.log', mode)
        proc = subprocess.Popen(self.commands[name] + list(extra or []), stdout=log,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True, env=self.env[name])
        log.close()
        self.procs[name] = proc
        (self.logs / f'{name}.pid').write_text(f'{proc.pid}\n', encoding='utf-8')

    def host(self, name: str, nodes: list[str]) -> None:
        """The process ``name`` runs the ``nodes`` (the composed graph): a node's name then
        stands for that process in :meth:`alive`, :meth:`stop` and :meth:`last_line`."""
        self.hosts.update({node: name for node in nodes})

    def alive(self, name: str) -> bool:
        """True while the named process (or the process of the named node) runs."""
        name = self.hosts.get(name, name)
        return name in self.procs and self.procs[name].poll() is None

    def dead(self) -> list[tuple[str, int]]:
        """Return the processes that exited, with their exit codes."""
        return [(n, p.returncode) for n, p in self.procs.items() if p.poll() is not None]

    def stop(self, names: list[str]) -> None:
        """SIGINT the named processes, wait for them, SIGKILL any that hang."""
        names = list(dict.fromkeys(self.hosts.get(n, n) for n in names))
        live = [self.procs[n] for n in names if n in self.procs and self.procs[n].poll() is None]
        for p in live:
            p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + STOP_GRACE_S
        for p in live:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()

    def last_line(self, name: str) -> str:
        """Return the last non-empty output line of a process (its error, if it failed)."""
        log = self.logs / f'{self.hosts.get(name, name)}.log'
        lines = log.read_text(errors='replace').strip().splitlines()
        return lines[-1] if lines else '(no output)'

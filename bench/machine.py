"""What every benchmark records about the machine it ran on (imported by the bench scripts)."""
from __future__ import annotations

import platform


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (``platform.processor()`` elsewhere)."""
    cpu = platform.processor() or 'unknown'
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as handle:
            return next((line.split(':', 1)[1].strip() for line in handle
                         if line.startswith('model name')), cpu)
    except OSError:
        return cpu

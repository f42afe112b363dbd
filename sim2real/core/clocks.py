"""The CPU clock that set-up and compile times are reported on."""

from __future__ import annotations

import resource


def process_cpu_s() -> float:
    """CPU seconds (user + system) of this process, all threads, plus those of its finished child processes (the
    C++ compiler that torch.compile runs): what a span of set-up costs the machine."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime

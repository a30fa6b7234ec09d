"""Work that would not fit in memory is refused before anything is allocated.

:func:`check_memory` compares an estimate of the bytes a piece of work needs with the
memory available now and raises :class:`MemoryNeedError` (a ``ValueError``: one line from
every command) that says how much it would need.
"""

from __future__ import annotations

import os

__all__ = ["MemoryNeedError", "available_memory", "check_memory", "gigabytes"]

#: The share of the available memory one piece of work may plan to use.
USABLE_SHARE = 0.8
#: Work of at most this many bytes is taken to fit without asking the system (reading
#: the available memory costs tens of microseconds, paid at every reset of a VecEnv).
ALWAYS_FITS = 64 * 2**20


class MemoryNeedError(ValueError):
    """The work would need more memory than is available."""


def available_memory() -> int | None:
    """Bytes of memory available now (``MemAvailable`` on Linux), or ``None`` if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def gigabytes(n_bytes: float) -> str:
    """``12.3 GB`` (at least two significant digits for small sizes)."""
    gb = n_bytes / 1e9
    return f"{gb:,.1f} GB" if gb >= 0.1 else f"{gb:.2g} GB"


def check_memory(needed: float, what: str, hint: str = "", free: int | None = None) -> None:
    """Refuse work whose estimate ``needed`` (bytes) exceeds the usable memory (work of
    at most :data:`ALWAYS_FITS` bytes is never refused).

    :param what: the work, for the message (``"domain 'x': one world"``)
    :param hint: what to change, appended after a colon
    :param free: the memory available (default: :func:`available_memory`; unknown: no check)
    :raises MemoryNeedError: the estimate does not fit
    """
    if needed <= ALWAYS_FITS:
        return
    free = available_memory() if free is None else free
    if free is not None and needed > USABLE_SHARE * free:
        message = (
            f"{what} needs about {gigabytes(needed)} of memory, but about {gigabytes(free)} is available"
        )
        raise MemoryNeedError(message + (f": {hint}" if hint else ""))

"""Sizes: bytes written for people, and the memory this process may still use."""

from __future__ import annotations

import os
import resource

__all__ = ["human_bytes", "memory_available"]


def memory_available() -> int | None:
    """Bytes of memory available to a new allocation by this process, or
    None when unknown: the least of the machine's free memory (Linux's
    MemAvailable; elsewhere the free physical pages), what this process's
    address-space limit (``RLIMIT_AS``, ``ulimit -v``) leaves above its
    current size, and what its cgroup's ``memory.max`` leaves (containers)."""
    known = [b for b in (_machine_available(), _rlimit_left(), _cgroup_left()) if b is not None]
    return min(known) if known else None


def _rlimit_left() -> int | None:
    """Bytes the address-space limit leaves above this process's current
    virtual size, or None when there is no limit."""
    try:
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (ValueError, OSError, AttributeError):
        return None
    if soft == resource.RLIM_INFINITY:
        return None
    used = 0
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    used = int(line.split()[1]) * 1024
    except OSError:
        pass
    return max(0, soft - used)


def _cgroup_left() -> int | None:
    """Bytes this process's cgroup (v2) may still use, or None without a limit."""
    try:
        with open("/proc/self/cgroup") as f:
            rel = next(
                (line.split(":", 2)[2].strip() for line in f if line.startswith("0::")), None
            )
        if rel is None:
            return None
        base = os.path.join("/sys/fs/cgroup", rel.lstrip("/"))
        with open(os.path.join(base, "memory.max")) as f:
            limit = f.read().strip()
        if limit == "max":
            return None
        with open(os.path.join(base, "memory.current")) as f:
            current = int(f.read().strip())
        return max(0, int(limit) - current)
    except (OSError, ValueError):
        return None


def _machine_available() -> int | None:
    """Linux's MemAvailable, else the free physical pages, else None."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def human_bytes(n: float) -> str:
    """``n`` bytes in decimal units, three significant digits: ``"1.5 GB"``."""
    for unit in ("bytes", "KB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} PB"

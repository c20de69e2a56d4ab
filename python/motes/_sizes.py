"""Sizes: bytes written for people, and the memory this machine has free."""

from __future__ import annotations

import os

__all__ = ["human_bytes", "memory_available"]


def memory_available() -> int | None:
    """Bytes of memory available to a new allocation (Linux's MemAvailable;
    elsewhere the free physical pages), or None when unknown."""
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

"""Freed memory kept for reuse: large arrays allocated and freed every frame without a page fault per page.

glibc's malloc serves a request above its mmap threshold (128 KB at first, raised as such blocks are freed) with
a fresh mapping and unmaps it on free, so the next frame's array faults in every 4 KB page again. The harsh
camera took 4200 faults a frame that way, in 50 ms a frame; from the heap, 0 faults and 30 ms
(docs/experiments/realtime.md). Arrays up to `MMAP_THRESHOLD_BYTES` now come from the heap, and the heap is
trimmed only when `TRIM_THRESHOLD_BYTES` lie free at its top.
"""

from __future__ import annotations

import ctypes
import ctypes.util

MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024  # glibc's largest on 64-bit; a float64 frame is 6 MB
TRIM_THRESHOLD_BYTES = 256 * 1024 * 1024
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's malloc.h


def retain_freed_memory() -> bool:
    """Set this process's malloc to keep freed blocks for reuse; False where the C library is not glibc."""
    name = ctypes.util.find_library("c")
    try:
        mallopt = ctypes.CDLL(name).mallopt
    except (OSError, AttributeError, TypeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(
        mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))

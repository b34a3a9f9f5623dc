"""Keeping freed memory for reuse: a learning step allocates and frees the same temporaries thousands of times a second.

glibc's allocator gives the top of its heap back to the system once more than ``M_TRIM_THRESHOLD`` (128 KiB) lies
free there, and takes it back, page by page, at the next allocation.  A learning step's temporaries (a (128, 128)
float32 activation is 64 KiB; a step makes hundreds) sit at the top of the heap, so a fresh process pays page faults
at every step: measured on the Fig. 7 set-up, a stack of 3 took 9.5 ms per step in a fresh process and 7.2 ms in one
that had trained before (whose heap holds other blocks above them).  :func:`keep_freed_memory` asks glibc to keep
``pad`` bytes at the top when it trims (``mallopt(M_TOP_PAD)``): every process then runs at the warm speed, with the
same numbers (the allocator decides where arrays live, not what is computed in them).  Elsewhere (macOS, Windows,
musl) it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import sys

M_TOP_PAD = -2  # glibc's mallopt parameter: bytes to keep at the heap's top when trimming, and to add when growing
PAD = 64 * 1024 * 1024
"""What a process keeps at its heap's top: 64 MiB (a Fig. 7 step's temporaries are a few MiB)."""


@functools.cache
def keep_freed_memory(pad: int = PAD) -> bool:
    """Ask glibc to keep ``pad`` bytes of freed memory at the top of the heap; whether it could (once a process)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(M_TOP_PAD, int(pad)))

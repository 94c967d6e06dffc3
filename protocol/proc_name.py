"""Name a helper process so that ``top``, ``ps -o comm`` and the benchmarks can tell it apart.

Processes started with multiprocessing's ``spawn`` method all show the same command line
(``python -c 'from multiprocessing.spawn import spawn_main...'``); the kernel's short process
name (``/proc/PID/comm``, 15 bytes) is the one thing that can say which is which.
"""

from __future__ import annotations

import ctypes
import ctypes.util

_PR_SET_NAME = 15


def set_process_name(name: str) -> bool:
    """Set this process's short name (Linux); return whether it worked (elsewhere: no-op)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        return bool(libc.prctl(_PR_SET_NAME, name.encode()[:15], 0, 0, 0) == 0)
    except (OSError, AttributeError):
        return False

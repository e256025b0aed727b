"""Child processes that must not outlive their parent (live-evaluation and sweep workers)."""

import ctypes
import os
import signal

PR_SET_PDEATHSIG = 1
"""prctl option (linux/prctl.h): the signal a process gets when its parent dies."""


def die_with_parent(parent_pid: int) -> None:
    """Have the kernel kill this process when its parent ``parent_pid`` dies (Linux), so a
    parent killed outright leaves nothing running or idling; exit at once if it is gone
    already. Elsewhere nothing is done (a worker then ends when its input closes)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux
        return
    if os.getppid() != parent_pid:
        os._exit(1)

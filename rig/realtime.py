"""Real-time scheduling for the 1 kHz loop: SCHED_FIFO at a priority, asked for by `--realtime PRIO`.

With the default scheduler a woken process can wait milliseconds behind other busy ones, longer than a
1 ms cycle (docs/simulator.md, hardware in the loop). A lab PC running the rig, like ros2_control's
controller manager, runs its loop SCHED_FIFO. The process needs the right to (root, CAP_SYS_NICE, or an
`rtprio` limit in /etc/security/limits.conf); without it the command stops with that said, before it
touches anything.
"""

from __future__ import annotations

import os

from rig.errors import RigError

PRIORITY_MIN, PRIORITY_MAX = 1, 99  # SCHED_FIFO's range on Linux


def enter_realtime(priority: int) -> str:
    """Make this process SCHED_FIFO at `priority`; return one line saying so, or raise RigError why not."""
    if not hasattr(os, "sched_setscheduler"):
        raise RigError("--realtime: this platform has no SCHED_FIFO (os.sched_setscheduler is Linux only)")
    top = os.sched_get_priority_max(os.SCHED_FIFO)
    if not PRIORITY_MIN <= priority <= top:
        raise RigError(f"--realtime: priority {priority} is outside SCHED_FIFO's {PRIORITY_MIN}..{top}")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        raise RigError(f"--realtime {priority}: not permitted to use SCHED_FIFO; run as root, grant "
                       "CAP_SYS_NICE (setcap cap_sys_nice+ep on the interpreter), or set an rtprio limit "
                       "in /etc/security/limits.conf") from None
    except OSError as exc:
        raise RigError(f"--realtime {priority}: SCHED_FIFO refused: {exc.strerror or exc}") from None
    return f"scheduling: SCHED_FIFO priority {priority}"

"""What a stopped run tells the operator: its place in Table 4, and for a loop that fell behind, the hint.

A run that did not complete has no indices to stand beside the paper's (they would cover a part of the
trajectory as if it were the experiment): its row says where and why it stopped instead. A run stopped
by overruns is the machine's doing, not the controller's: its stop line names what to look at.
"""

from __future__ import annotations

from rig.runlog import StopReason

OVERRUN_HINT = ("the loop could not keep its rate on this machine: `rig doctor` says what the host lacks "
                "(PREEMPT_RT, the governor, SCHED_FIFO rights), and `rig run --realtime PRIO [--cpu N]` "
                "runs the loop SCHED_FIFO with its memory locked")


def summary(stop: StopReason) -> str:
    """"STOPPED at t = 1.234 s (frames_missing)": what Table 4 shows for a run that did not complete."""
    when = f"at t = {stop.t:.3f} s" if stop.t is not None else "before the first cycle"
    return f"STOPPED {when} ({stop.check or 'error'})"


def line(stop: StopReason) -> str:
    """The stop's one line, with the hint when overruns stopped it."""
    text = stop.line()
    return f"{text}; {OVERRUN_HINT}" if stop.check == "loop_overrun" else text

"""µs per call of the serial framing a 1 kHz cycle does, C core against the Python reference, one run.

One cycle on a serial line: the host frames SYNC and TORQUE_CMD (encode_frame twice) and decodes the rig's
burst of five answers (3 x ENC_STATE, DAQ_A, DAQ_B: FrameDecoder.feed); the simulated rig decodes the
host's two frames (feed) and frames its five answers in one write (encode_frames). The payloads are the
codec's real frames. Each figure is the median of 15 repeats of a timeit loop, C and Python taking turns
within every repeat so a burst of load on this shared machine hits both; the ratio is Python / C. The
machine figure (bench/machine.py) is printed before and after.
    .venv/bin/python bench/framing.py
"""

from __future__ import annotations

import statistics
import timeit

import machine

from firmware_protocol import codec, cores, framing

REPEATS = 15
NUMBER = 5_000


def cycle() -> tuple[list[tuple[int, bytes]], list[tuple[int, bytes]]]:
    """(host -> rig frames, rig -> host frames) of one control cycle."""
    m = codec.messages
    down = [codec.encode(m.SYNC(counter=5)),
            codec.encode(m.TORQUE_CMD(torque_1=0.1234, torque_2=-0.0567, torque_3=0.0089, counter=5))]
    up = [codec.encode(m.ENC_STATE(node=n, count=-1234 * n, enabled=True, brake_engaged=False, fault=False,
                                   watchdog_tripped=False, counter=5)) for n in (1, 2, 3)]
    up.append(codec.encode(m.DAQ_A(node=4, ch_1=1200, ch_2=-3400, ch_3=560, sat_1=False, sat_2=False,
                                   sat_3=False, counter=5)))
    up.append(codec.encode(m.DAQ_B(node=4, ch_4=-70, ch_5=8900, ch_6=-1000, sat_4=False, sat_5=True,
                                   sat_6=False, counter=5)))
    return down, up


def timed(stmt: str, env: dict, core: str) -> float:
    """µs per call of stmt, once, with `core` the framing's automatic choice (what UARM_PURE_PYTHON picks)."""
    with cores.forcing(core, "framing"):
        return timeit.Timer(stmt, globals=env).timeit(NUMBER) / NUMBER * 1e6


def main() -> None:
    if not cores.built("framing"):
        raise SystemExit(f"the C framing is not built ({cores.automatic('framing')}): nothing to compare")
    print(f"machine before: {machine.line()}")
    down, up = cycle()
    down_wire = b"".join(framing.encode_frame(*f) for f in down)
    burst = framing.encode_frames(up)
    decoders = {"c": framing.FrameDecoder(core="compiled"), "py": framing.FrameDecoder(core="python")}
    cases = [  # (label, side, statement, each side's decoder)
        ("encode_frames (5 answers)", "sim", "encode_frames(up)"),
        ("feed (SYNC + TORQUE_CMD)", "sim", "dec.feed(down_wire)"),
        ("feed (burst of 5)", "host", "dec.feed(burst)"),
        ("encode_frame x2 (SYNC, TORQUE_CMD)", "host", "encode_frame(*down[0]); encode_frame(*down[1])"),
    ]
    samples = {(label, core): [] for label, _, _ in cases for core in ("c", "py")}
    for _ in range(REPEATS):
        for label, _, stmt in cases:
            for core in ("c", "py"):
                env = dict(encode_frames=framing.encode_frames, encode_frame=framing.encode_frame, up=up,
                           down=down, down_wire=down_wire, burst=burst, dec=decoders[core])
                samples[label, core].append(timed(stmt, env, "compiled" if core == "c" else "python"))
    for dec in decoders.values():  # the work was what it says: every frame decoded, none dropped
        s = dec.stats
        assert s.crc_errors == s.framing_errors == s.bytes_discarded == 0 and s.frames > 0, s
    print(f"{'per cycle':<36}{'side':>5}{'C us':>8}{'Python us':>11}{'ratio':>7}")
    totals = {"c": 0.0, "py": 0.0}
    for label, side, _ in cases:
        c, py = (statistics.median(samples[label, core]) for core in ("c", "py"))
        totals["c"] += c
        totals["py"] += py
        print(f"{label:<36}{side:>5}{c:>8.2f}{py:>11.2f}{py / c:>7.1f}")
    print(f"{'all of a cycle, both processes':<36}{'':>5}{totals['c']:>8.2f}{totals['py']:>11.2f}"
          f"{totals['py'] / totals['c']:>7.1f}")
    print(f"framing core: {cores.automatic('framing')}; medians of {REPEATS} x {NUMBER} calls")
    print(f"machine after:  {machine.line()}")


if __name__ == "__main__":
    main()

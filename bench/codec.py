"""µs per frame: firmware_protocol.codec against cantools (encode strict=False, decode), same frames, one run.

The frames are one control cycle's (SYNC, TORQUE_CMD, 3 x ENC_STATE, DAQ_A, DAQ_B) plus a HEARTBEAT and
a FAULT. Each figure is the median of 15 repeats of a timeit loop; the ratio is cantools / ours. cantools
decodes by the node-agnostic base id, so it is spared our node lookup (which the figure for ours pays).
    .venv/bin/python bench/codec.py
"""

from __future__ import annotations

import statistics
import timeit

from firmware_protocol import codec
from firmware_protocol.catalogue import CATALOGUE

REPEATS = 15


def medians_us(stmts: list[tuple[str, int]], env: dict) -> list[float]:
    """Median µs per call of each (statement, loops); the statements take turns within every repeat,
    so a burst of load on this shared machine hits ours and cantools alike."""
    timers = [(timeit.Timer(stmt, globals=env), number) for stmt, number in stmts]
    samples: list[list[float]] = [[] for _ in stmts]
    for _ in range(REPEATS):
        for k, (timer, number) in enumerate(timers):
            samples[k].append(timer.timeit(number) / number * 1e6)
    return [statistics.median(s) for s in samples]


def cycle_frames() -> list:
    m = codec.messages
    return [
        m.SYNC(counter=5),
        m.TORQUE_CMD(torque_1=0.1234, torque_2=-0.0567, torque_3=0.0089, counter=5),
        *(m.ENC_STATE(node=n, count=-1234 * n, enabled=True, brake_engaged=False, fault=False,
                      watchdog_tripped=False, counter=5) for n in (1, 2, 3)),
        m.DAQ_A(node=4, ch_1=1200, ch_2=-3400, ch_3=560, sat_1=False, sat_2=False, sat_3=False, counter=5),
        m.DAQ_B(node=4, ch_4=-70, ch_5=8900, ch_6=-1000, sat_4=False, sat_5=True, sat_6=False, counter=5),
        m.HEARTBEAT(node=2, state=codec.NodeState.OPERATIONAL, counter=42, boot=1),
        m.FAULT(node=3, fault_code=codec.FaultCode.OVERCURRENT, detail=2500,
                node_state=codec.NodeState.FAULT),
    ]


def main() -> None:
    db = CATALOGUE.database
    rows = []
    head = f"{'encode us':>10}{'cantools':>10}{'ratio':>7}{'decode us':>11}{'cantools':>10}{'ratio':>7}"
    print(f"{'frame':<14}{head}")
    for msg in cycle_frames():
        spec = type(msg).spec
        fid, data = codec.encode(msg)
        signals = {s.name: getattr(msg, s.name) for s in spec.signals}
        assert db.encode_message(spec.name, signals) == data  # the same frames both ways
        env = dict(encode=codec.encode, decode=codec.decode, db=db, msg=msg, fid=fid, data=data,
                   base=spec.base_id, name=spec.name, signals=signals)
        ours_e, ours_d, ref_e, ref_d = medians_us([
            ("encode(msg)", 20_000), ("decode(fid, data)", 20_000),
            ("db.encode_message(name, signals, strict=False)", 2_000),
            ("db.decode_message(base, data)", 2_000),
        ], env)
        rows.append((spec.name, ours_e, ref_e, ours_d, ref_d))
        label = spec.name + (f"/{msg.node}" if spec.node_addressed else "")
        print(f"{label:<14}{ours_e:>10.2f}{ref_e:>10.2f}{ref_e / ours_e:>6.1f}x"
              f"{ours_d:>11.2f}{ref_d:>10.2f}{ref_d / ours_d:>6.1f}x")
    cycle = rows[:7]  # the host's cycle: encode SYNC and TORQUE_CMD, decode the five state frames
    ours = sum(r[1] for r in cycle[:2]) + sum(r[3] for r in cycle[2:])
    ref = sum(r[2] for r in cycle[:2]) + sum(r[4] for r in cycle[2:])
    print(f"host cycle (2 encodes + 5 decodes): ours {ours:.1f} us, cantools {ref:.1f} us, {ref / ours:.1f}x")
    all_ours = sum(r[1] + r[3] for r in rows)
    all_ref = sum(r[2] + r[4] for r in rows)
    print(f"all frames, encode + decode: {all_ref / all_ours:.1f}x")


if __name__ == "__main__":
    main()

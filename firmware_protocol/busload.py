"""Bus-load arithmetic: what one control cycle costs on the bus, from the catalogue and plain numbers.

Classic CAN, 11-bit ids: a frame of n data bytes takes at most 55 + 10·n bit times (worst-case bit
stuffing and the 3-bit interframe space included; exactly 47 + 8n + ⌊(34 + 8n − 1)/4⌋) and 47 + 8·n
without stuffing. The python-can virtual bus models no bus speed, so the load is computed, not observed.

CAN FD (ISO 11898-1:2015, base format, bit-rate switch) is an estimate: 17 arbitration bits (SOF..BRS)
and 13 closing bits (CRC delimiter, ACK, EOF, interframe space) at the nominal rate; ESI, DLC, data,
the stuff count (4), the CRC (17 bits up to 16 data bytes, else 21) and its fixed stuff bits (6 or 7)
at the data rate; worst-case dynamic stuffing of one bit in four over SOF..data. The CRC delimiter is
counted at the nominal rate, which overstates a frame by under one nominal bit.

Which messages make a cycle, and from how many nodes, comes from the catalogue: UarmSchedule says
"cycle" (every SYNC), "periodic" (every heartbeat period) or "event"; the senders (HOST, JOINT, DAQ)
times the topology give the count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .catalogue import CATALOGUE, Catalogue
from .errors import BudgetError

FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


def classic_bits(n_bytes: int, stuffing: bool = True) -> int:
    """Bit times of one classic 11-bit-id frame: 55 + 10n worst case, 47 + 8n without stuffing."""
    if not 0 <= n_bytes <= 8:
        raise BudgetError(f"a classic CAN frame carries 0..8 bytes, not {n_bytes}")
    return 55 + 10 * n_bytes if stuffing else 47 + 8 * n_bytes


def fd_length(n_bytes: int) -> int:
    """The FD data length a payload of n bytes goes out as (the DLC codes only 0..8, 12, 16, ..., 64)."""
    for size in FD_LENGTHS:
        if size >= n_bytes:
            return size
    raise BudgetError(f"a CAN FD frame carries at most 64 bytes, not {n_bytes}")


def fd_bits(n_bytes: int, nominal_bitrate: float, data_bitrate: float, stuffing: bool = True) -> float:
    """Duration of one FD frame with bit-rate switch, in nominal bit times (see the module docstring)."""
    if data_bitrate < nominal_bitrate:
        raise BudgetError(f"FD data bitrate {data_bitrate:g} below the nominal {nominal_bitrate:g} bit/s")
    size = fd_length(n_bytes)
    crc, fixed_stuff = (17, 6) if size <= 16 else (21, 7)
    nominal = 17 + 13
    data = 1 + 4 + 8 * size + 4 + crc + fixed_stuff
    if stuffing:
        nominal += (17 - 1) // 4
        data += (5 + 8 * size) // 4
    return nominal + data * nominal_bitrate / data_bitrate


@dataclass(frozen=True)
class Scheduled:
    """One message of the schedule: `count` frames per cycle (or per heartbeat period if periodic)."""

    name: str
    length: int
    count: int
    schedule: str


def schedule(joints: int, daq_nodes: int = 1, catalogue: Catalogue = CATALOGUE) -> tuple[Scheduled, ...]:
    """Every message of the catalogue with how many frames of it one cycle (or period) carries."""
    if joints < 1 or daq_nodes < 0:
        raise BudgetError(f"need at least one joint and no negative DAQ count, got {joints} and {daq_nodes}")
    nodes = {"HOST": 1, "JOINT": joints, "DAQ": daq_nodes}
    out = []
    for spec in catalogue:
        unknown = [s for s in spec.senders if s not in nodes]
        if unknown:
            raise BudgetError(f"{spec.name}: sender {unknown[0]} is not one of {', '.join(nodes)}")
        if spec.joint_slots and joints > spec.joint_slots:
            raise BudgetError(
                f"{spec.name} carries {spec.joint_slots} joints; {joints} joints need a catalogue change "
                f"(another command frame, or CAN FD and a wider {spec.name})"
            )
        out.append(Scheduled(spec.name, spec.length, sum(nodes[s] for s in spec.senders), spec.schedule))
    return tuple(out)


@dataclass(frozen=True)
class FrameLoad:
    name: str
    length: int  # bytes on the bus (FD: rounded up to a valid FD length)
    count: int  # frames per cycle, or per heartbeat period for a periodic message
    per_cycle: float  # frames per cycle, periodic ones amortised
    worst_bits: float  # one frame, in nominal bit times
    nostuff_bits: float
    schedule: str

    @property
    def worst_total(self) -> float:
        return self.per_cycle * self.worst_bits

    @property
    def nostuff_total(self) -> float:
        return self.per_cycle * self.nostuff_bits


@dataclass(frozen=True)
class Budget:
    frames: tuple[FrameLoad, ...]  # per-cycle and periodic: what the load counts
    events: tuple[FrameLoad, ...]  # sporadic (NMT, ESTOP, FAULT): shown, not counted
    rate_hz: float
    bitrate: float
    ceiling: float
    fd_data_bitrate: float | None

    @property
    def budget_bits(self) -> float:
        """Bit times in one control period."""
        return self.bitrate / self.rate_hz

    @property
    def worst_bits(self) -> float:
        return sum(f.worst_total for f in self.frames)

    @property
    def nostuff_bits(self) -> float:
        return sum(f.nostuff_total for f in self.frames)

    @property
    def load(self) -> float:
        return self.worst_bits / self.budget_bits

    @property
    def nostuff_load(self) -> float:
        return self.nostuff_bits / self.budget_bits

    @property
    def fits(self) -> bool:
        return self.load <= self.ceiling

    @property
    def max_rate_hz(self) -> float:
        """Highest control rate whose worst case stays under the ceiling (periodic frames do not scale)."""
        cycle = sum(f.worst_total for f in self.frames if f.schedule == "cycle")
        periodic_per_s = sum(f.worst_total for f in self.frames if f.schedule != "cycle") * self.rate_hz
        room = self.ceiling * self.bitrate - periodic_per_s
        return room / cycle if cycle and room > 0 else 0.0


def budget(
    messages: tuple[Scheduled, ...],
    rate_hz: float,
    bitrate: float,
    ceiling: float = 0.8,
    heartbeat_period_s: float = 0.1,
    fd_data_bitrate: float | None = None,
) -> Budget:
    """The worst-case load of one cycle of `messages` (from `schedule`) at `rate_hz` on `bitrate` bit/s.

    With `fd_data_bitrate` the frames go as CAN FD with bit-rate switch at that data rate.
    """
    for label, value in (("rate", rate_hz), ("bitrate", bitrate), ("heartbeat period", heartbeat_period_s)):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise BudgetError(f"{label} must be a positive number, got {value!r}")
    if fd_data_bitrate is not None and not (math.isfinite(fd_data_bitrate) and fd_data_bitrate >= bitrate):
        raise BudgetError(f"FD data bitrate {fd_data_bitrate!r} is below the nominal {bitrate:g} bit/s")
    if not 0 < ceiling <= 1:
        raise BudgetError(f"ceiling must be a fraction in (0, 1], got {ceiling!r}")

    def cost(m: Scheduled) -> FrameLoad:
        if fd_data_bitrate is None:
            length, worst, plain = m.length, classic_bits(m.length), classic_bits(m.length, stuffing=False)
        else:
            length = fd_length(m.length)
            worst = fd_bits(m.length, bitrate, fd_data_bitrate)
            plain = fd_bits(m.length, bitrate, fd_data_bitrate, stuffing=False)
        per_cycle = m.count / (heartbeat_period_s * rate_hz) if m.schedule == "periodic" else float(m.count)
        return FrameLoad(m.name, length, m.count, per_cycle, worst, plain, m.schedule)

    loads = [cost(m) for m in messages]
    return Budget(
        frames=tuple(f for f in loads if f.schedule in ("cycle", "periodic")),
        events=tuple(f for f in loads if f.schedule == "event"),
        rate_hz=float(rate_hz), bitrate=float(bitrate), ceiling=float(ceiling),
        fd_data_bitrate=float(fd_data_bitrate) if fd_data_bitrate is not None else None,
    )

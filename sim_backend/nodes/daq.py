"""The DAQ node's measurement chain: wrench -> 12 load cells -> 6 INAs -> 6 ADC channels (Section 6).

The chain runs backwards through the host's own equations: the six differential forces that produce
the plant's wrench are inv(N) @ wrench, N the matrix of eqs. (15)-(26). Each pair's cells share it
around a preload; each cell adds its own offset and noise and cannot read outside 0..cell_range; the
INA forms k F_A - k F_B and the ADC quantises it (ChannelScale, the same scale the host inverts).
A channel is flagged saturated when its code sits at an ADC rail or one of its cells is overloaded (reads
0 or full scale): past that the reading is no longer linear in the force, so the host must not use it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from firmware_protocol.catalogue import CATALOGUE
from rig.config.sensor import SensorConfig
from rig.config.sim import SimSensorConfig
from rig.floats import floats
from rig.sensor.channels import ChannelScale
from sim_backend.errors import SimError
from sim_backend.sensor_truth import true_forward

N_CHANNELS = 6
NodeState = CATALOGUE.enums["NodeState"]
NmtCommand = CATALOGUE.enums["NmtCommand"]
# HEARTBEAT.counter wraps at its raw range (8 bits: 256), as the catalogue defines it
_HEARTBEAT_MODULO = CATALOGUE.spec("HEARTBEAT").signal("counter").raw_max + 1


class LoadCellChain:
    """The sensor and its DAQ for one sample at a time; its randomness comes from one seeded Generator."""

    def __init__(self, sensor: SensorConfig, sim: SimSensorConfig, rng: np.random.Generator) -> None:
        if not 0.0 <= sim.preload <= sensor.cell_range:
            raise SimError(
                f"plant.sensor.preload {sim.preload} N lies outside a cell's range 0..{sensor.cell_range} N"
            )
        self._inverse = true_forward(sensor, sim.truth)  # eqs. (15)-(26) inverted, then plant.sensor.truth
        self._rows = tuple(tuple(row) for row in self._inverse.tolist())
        self._scale = ChannelScale.from_config(sensor)
        self._range = sensor.cell_range
        self._preload = sim.preload
        self._noise_std = sim.noise_std
        self._rng = rng
        # Fixed offsets of the A and B cell of each pair: physical, so drawn once, kept across NMT resets.
        self.offsets = rng.normal(0.0, sim.offset_std, size=(2, N_CHANNELS))
        self._offsets_ab = tuple(zip(*self.offsets.tolist(), strict=True))  # (A, B) of each pair, floats
        self._noise: list[list[list[float]]] = []  # the cells' noise of the next samples, (2, 6) each

    NOISE_BLOCK = 1024  # samples of noise drawn per numpy call

    def _next_noise(self) -> list[list[float]]:
        """The 12 cells' noise of one sample, (2, 6): row 0 the A cells, row 1 the B cells.

        Drawn NOISE_BLOCK samples at a time: a Generator's normals come out the same however many are
        drawn per call, so the stream is the one a draw per sample gives, at one numpy call per second.
        """
        if not self._noise:
            block = self.draw_block().tolist()
            block.reverse()  # popped from the end
            self._noise = block
        return self._noise.pop()

    def draw_block(self) -> np.ndarray:
        """The next NOISE_BLOCK samples' cell noise (NOISE_BLOCK, 2, 6): the one draw of the stream, which
        the compiled DAQ node (sim_backend.compiled) takes too, so both read the same numbers."""
        return self._rng.normal(0.0, self._noise_std, size=(self.NOISE_BLOCK, 2, N_CHANNELS))

    def c_params(self) -> dict[str, float | int | list[float]]:
        """The chain's constants by the compiled DAQ node's names (csrc/daq_node.h): inv(N) row by row,
        the cells' offsets, preload and range, the ADC's scale and rails. Its noise comes from draw_block."""
        scale = self._scale
        return {"forward": self._inverse.ravel().tolist(), "offset_a": self.offsets[0].tolist(),
                "offset_b": self.offsets[1].tolist(), "preload": self._preload, "cell_range": self._range,
                "newton_per_count": scale.newton_per_count, "min_code": scale.min_count,
                "max_code": scale.max_count}

    def unused_noise(self) -> list[list[list[float]]]:
        """The noise rows drawn but not used yet, in stream order, handed over (the chain forgets them)."""
        rows, self._noise = self._noise[::-1], []
        return rows

    def keep_noise(self, rows: list[list[list[float]]]) -> None:
        """Use these rows (stream order; drawn from this chain's stream elsewhere) after those it holds,
        before drawing again."""
        self._noise = rows[::-1] + self._noise

    def _forces(self, wrench: Sequence[float]) -> list[float]:
        """inv(N) @ wrench summed left to right in floats: a fixed order the compiled DAQ node repeats
        (a BLAS product may pair or fuse the terms differently, and move the last bit)."""
        w0, w1, w2, w3, w4, w5 = wrench
        return [r0 * w0 + r1 * w1 + r2 * w2 + r3 * w3 + r4 * w4 + r5 * w5
                for r0, r1, r2, r3, r4, r5 in self._rows]

    def differential_forces(self, wrench: np.ndarray) -> np.ndarray:
        """F1..F6 that the wrench puts on the six pairs (no noise): the inverse of eqs. (15)-(26)."""
        return np.array(self._forces(floats(wrench)))

    def read(self, wrench: tuple[float, ...] | np.ndarray) -> tuple[list[int], list[bool]]:
        """One DAQ sample as plain values: (six ADC codes, six saturated flags), as DAQ_A/DAQ_B carry them.

        `wrench`: six floats (SimRig's, from the plant's state_values) or an array. Per pair, in floats
        (six channels: cheaper than a dozen numpy calls on (2, 6) arrays).
        """
        forces = self._forces(wrench if type(wrench) is tuple else floats(wrench))
        noise_a, noise_b = self._next_noise()
        preload, top, adc = self._preload, self._range, self._scale.code
        codes: list[int] = []
        flags: list[bool] = []
        offsets = self._offsets_ab
        # enumerate, not zip(..., strict=True): a keyword makes the zip call the slow way, every SYNC
        for i, f in enumerate(forces):
            off_a, off_b = offsets[i]
            n_a, n_b = noise_a[i], noise_b[i]
            half = 0.5 * f  # the pair shares F: (−0.5) F is −(0.5 F) exactly, and p + (−x) is p − x
            a = preload + half + off_a + n_a  # the A cell: preload + F/2, its offset, its noise
            b = preload - half + off_b + n_b  # the B cell: preload − F/2
            # Each cell reads only 0..cell_range (clipped by comparisons: cheaper than builtin min/max);
            # the INA forms k F_A − k F_B and the ADC quantises it.
            read_a = 0.0 if a < 0.0 else top if a > top else a
            read_b = 0.0 if b < 0.0 else top if b > top else b
            code, at_rail = adc(read_a - read_b)
            codes.append(code)
            flags.append(at_rail or a <= 0.0 or a >= top or b <= 0.0 or b >= top)  # or a cell overloaded
        return codes, flags

    def sample(self, wrench: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One DAQ sample: (ADC counts (6,) int, saturated (6,) bool), as the firmware would read them."""
        codes, flags = self.read(wrench)
        return np.array(codes, dtype=np.int64), np.array(flags, dtype=bool)


class DAQNode:
    """The DAQ's firmware: NMT enable/disable/reset change its state only; it samples at every SYNC."""

    def __init__(self, node_id: int, chain: LoadCellChain) -> None:
        self.name = "daq"
        self.node_id = node_id
        self.chain: LoadCellChain | Any = chain  # or a stand-in with sample() (sim_backend.fixture)
        self.heartbeat_counter = 0
        self.nmt_refused = 0
        self.state = NodeState.BOOT

    def read(self, wrench: np.ndarray) -> tuple[list[int], list[bool]]:
        """One sample as DAQ_A/DAQ_B carry it: six codes (int), six saturated flags (bool)."""
        chain = self.chain
        if isinstance(chain, LoadCellChain):
            return chain.read(wrench)
        counts, sat = chain.sample(wrench)  # a stand-in chain (sim_backend.fixture) offers sample() only
        return [int(v) for v in counts], [bool(v) for v in sat]

    def boot(self) -> list[int]:
        self.state = NodeState.READY
        return [NodeState.BOOT, NodeState.READY]

    def nmt(self, command: int) -> list[int]:
        before = self.state
        if command == NmtCommand.RESET:
            return self.boot()
        if command == NmtCommand.ENABLE and self.state in (NodeState.READY, NodeState.OPERATIONAL):
            self.state = NodeState.OPERATIONAL
        elif command == NmtCommand.DISABLE and self.state == NodeState.OPERATIONAL:
            self.state = NodeState.READY
        elif command not in (NmtCommand.ENABLE, NmtCommand.DISABLE):
            self.nmt_refused += 1  # brakes and drive faults are not the DAQ's business
        return [self.state] if self.state != before else []

    def next_heartbeat_counter(self) -> int:
        value = self.heartbeat_counter
        self.heartbeat_counter = (value + 1) % _HEARTBEAT_MODULO
        return value

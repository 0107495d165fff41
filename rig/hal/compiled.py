"""Which implementation of the HAL's host data path runs: the fresh state frames, encoders, DAQ conversion
and the TORQUE_CMD encode.

The compiled one is the optional C extension rig._chal (rig/csrc/hal.c), built by `pip install .` / `make`
with the other cores; the Python code in rig.hal.driver and rig.devices is the readable reference and the
automatic fallback, and both give the same RigState bit for bit (tests/hal/test_compiled_hal.py).
firmware_protocol.cores chooses it (component "hal"), by the rule every core follows; `Rig(core=...)` asks
for one explicitly.

The C side knows no frame layout: `make_hal` hands it each expected frame's length, counter and fields as
the catalogue (the DBC) has them, and TORQUE_CMD's slots with each drive's quantum and code limit, and
declines, saying why, any layout the C does not reproduce exactly.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from firmware_protocol import cores
from firmware_protocol._codegen import float_bounds
from firmware_protocol.catalogue import CATALOGUE, Catalogue, MessageSpec
from rig.devices.daq import NOT_SATURATED
from rig.errors import RigError

from .layout import DAQ_MESSAGES, Layout

ENC_FIELDS = ("count", "enabled", "brake_engaged", "fault", "watchdog_tripped")  # in _chal's joint order
N_CHANNELS = 6


def module(core: str = "auto") -> ModuleType | None:
    """rig._chal for `core` ("auto", "compiled", "python"), or None for the Python reference; "compiled"
    is an error when it is not built."""
    return cores.choose("hal", core, RigError)


def unmodelled(spec: MessageSpec) -> str | None:
    """Why the C cannot decode `spec` exactly as the generated Python decoder does, or None if it can.

    The C reads integer fields and flags with shifts and masks and checks nothing but the length and the
    counter. The Python decoder also converts floats (scale, offset) and looks enums up in their VAL_
    tables (rejecting a value not in it); a DBC range narrower than the field's raw range is a check the
    C would not make either, should the decoder ever make it. Any of these, in any signal of the frame,
    keeps the frame (and so the HAL) in Python.
    """
    if not 1 <= spec.length <= 8:
        return f"{spec.name} is {spec.length} bytes (the C models 1 to 8)"
    for s in spec.signals:
        where = f"{spec.name}.{s.name}"
        if s.kind not in ("int", "bool") or s.scale != 1 or s.offset != 0:
            return f"{where} is a {s.kind} (scale {s.scale}, offset {s.offset}): decoded in Python only"
        if s.kind == "bool" and s.length != 1:
            return f"{where} is a {s.length}-bit bool"
        if s.minimum != s.raw_min or s.maximum != s.raw_max:
            return f"{where}'s range [{s.minimum}, {s.maximum}] is narrower than its raw range"
        if s.length > 62:
            return f"{where} is {s.length} bits wide"
    return None


def unmodelled_command(spec: MessageSpec, drives: int) -> str | None:
    """Why the C cannot encode TORQUE_CMD exactly as the generated Python encoder does, or None if it can.

    The C puts each drive's command in a float slot (no offset, up to 53 bits, so every raw value is
    exact in a double), the SYNC counter in an unsigned integer field that takes its whole raw range
    (the encoder's only test of it is then `counter >> bits`), and zero bits in the slots no drive uses
    (so 0.0 must be a value the encoder takes); a frame with any other signal stays in Python.
    """
    if not 1 <= spec.length <= 8:
        return f"{spec.name} is {spec.length} bytes (the C models 1 to 8)"
    slots = spec.slot_signals
    others = [s.name for s in spec.signals if s not in slots and s.name != "counter"]
    if others:
        return f"{spec.name} carries {', '.join(others)} besides its torque slots and counter"
    for k, s in enumerate(slots):
        where = f"{spec.name}.{s.name}"
        if s.kind != "float" or s.offset != 0 or not s.scale > 0 or not 2 <= s.length <= 53:
            return f"{where} is a {s.length}-bit {s.kind} (scale {s.scale}, offset {s.offset})"
        lo, hi = float_bounds(s)
        if k >= drives and not lo <= 0.0 <= hi:
            return f"{where} (no drive) cannot carry 0.0"
    c = spec.signal("counter")
    if c.kind != "int" or c.signed or c.scale != 1 or c.offset != 0 or c.length > 62 \
            or (c.minimum, c.maximum) != (c.raw_min, c.raw_max) or c.minimum != 0:
        return f"{spec.name}.counter is not an unsigned integer over its whole raw range"
    return None


def _field(spec: MessageSpec, name: str, dest: int) -> tuple[int, int, bool, int]:
    s = spec.signal(name)
    return (s.start, s.length, s.signed, dest)


def make_hal(
    layout: Layout, core: str = "auto", *, catalogue: Catalogue = CATALOGUE
) -> tuple[object | None, str]:
    """(a rig._chal.Hal for this layout, "compiled"), or (None, "python (why)") for the Python reference.

    core="compiled" raises RigError when the extension is not built or declines the layout. `catalogue`
    is the one the HAL decodes with (the package's; tests pass an edited one).
    """
    mod = module(core)
    if mod is None:
        return None, cores.ran("hal", "python")  # "python (why)"
    reason = _declines(layout, mod, catalogue)
    if reason is not None:
        if core == "compiled":
            raise RigError(f"the compiled HAL core declines this rig: {reason}")
        return None, f"python (the compiled HAL declines: {reason})"
    return mod.Hal(**_arguments(layout, mod, catalogue)), "compiled"


def _declines(layout: Layout, mod: ModuleType, catalogue: Catalogue) -> str | None:
    for name in ("ENC_STATE", *DAQ_MESSAGES):
        spec = catalogue.spec(name)
        why = unmodelled(spec)
        if why is None and spec.signal("counter").signed:
            why = f"{name}.counter is signed"
        if why is not None:
            return why
    if len(layout.encoders) > mod.MAX_JOINTS:
        return f"{len(layout.encoders)} joints (the C models up to {mod.MAX_JOINTS})"
    for stem in ("ch", "sat"):
        got = sum(len(part) for part in catalogue.numbered(DAQ_MESSAGES, stem))
        if got != N_CHANNELS:
            return f"the DAQ frames carry {got} {stem}_k signals, not {N_CHANNELS}"
    why = unmodelled_command(catalogue.spec("TORQUE_CMD"), len(layout.drives))
    if why is not None:
        return why
    for d in layout.drives:
        if not d.scale > 0 or not 0 <= d.code_limit < 1 << 53:
            return f"{d.label}: {d.scale} N.m a code, limit {d.code_limit} codes"
    for e in layout.encoders:
        if e.scale.sign not in (1, -1) or not 2 <= e.bits <= 62:
            return f"an encoder with sign {e.scale.sign} and {e.bits} bits"
    daq = layout.daq
    if np.shape(daq.matrix) != (N_CHANNELS, N_CHANNELS) or np.shape(daq.bias) != (N_CHANNELS,):
        return f"a DAQ matrix of shape {np.shape(daq.matrix)} and bias of {np.shape(daq.bias)}"
    return None


def _arguments(layout: Layout, mod: ModuleType, catalogue: Catalogue) -> dict:
    """The constructor's arguments: each expected slot's layout from the DBC, the devices' constants."""
    enc = catalogue.spec("ENC_STATE")
    slots, joints, daq_slots = [], [], []
    channels = catalogue.numbered(DAQ_MESSAGES, "ch")
    flags = catalogue.numbered(DAQ_MESSAGES, "sat")
    first = dict(zip(DAQ_MESSAGES, np.cumsum([0, *map(len, channels)]).tolist(), strict=False))
    for at, (fid, slot) in enumerate(layout.expected.items()):
        spec = catalogue.spec(slot.kind)
        if slot.kind == "ENC_STATE":
            base = mod.JOINT_STRIDE * slot.index
            fields = [_field(enc, name, base + k) for k, name in enumerate(ENC_FIELDS)]
            e = layout.encoders[slot.index]
            joints.append((slot.index, at, e.bits, int(e.scale.sign), e.scale.rad_per_count,
                           e.scale.zero_offset))
        else:
            part = DAQ_MESSAGES.index(slot.kind)
            k0 = first[slot.kind]
            fields = [_field(spec, name, mod.DAQ_BASE + k0 + k) for k, name in enumerate(channels[part])]
            fields += [_field(spec, name, mod.DAQ_BASE + N_CHANNELS + k0 + k)
                       for k, name in enumerate(flags[part])]
            daq_slots.append(at)
        slots.append((fid, spec.length, _field(spec, "counter", -1), fields))
    joints.sort()  # by joint index: the C's joint i is cfg.joints[i]
    daq = layout.daq
    return {
        "slots": slots,
        "joints": [j[1:] for j in joints],
        "daq_slots": daq_slots,
        "daq": (daq.scale.newton_per_count, np.asarray(daq.zero_offsets, dtype=float).tolist(),
                np.asarray(daq.matrix, dtype=float).ravel().tolist(),
                np.asarray(daq.bias, dtype=float).tolist(), daq.scale.min_count, daq.scale.max_count),
        "not_saturated": NOT_SATURATED,
        "torque": _command(layout, catalogue.spec("TORQUE_CMD")),
    }


def _command(layout: Layout, spec: MessageSpec) -> tuple:
    """TORQUE_CMD for the C: its length, its counter field, and per drive (in slot order) the slot's bits,
    scale and encoder bounds with the drive's quantum and code limit (MotorDriver.command)."""
    commands = [(s.start, s.length, s.signed, s.scale, *float_bounds(s), d.scale, float(d.code_limit))
                for d, s in zip(layout.drives, spec.slot_signals, strict=False)]
    return spec.length, _field(spec, "counter", -1), commands


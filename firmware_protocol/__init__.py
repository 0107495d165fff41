"""The wire between the host and the rig's microcontrollers.

The message catalogue (`uarm.dbc`) is the one source of truth for frame layouts; everything here is
derived from it. This package imports nothing else of the project.

    catalogue   the DBC read once: message specs, the id plan (base id + node), IntEnums
    codec       typed messages (NamedTuples) and a generated encode/decode, bit-exact with cantools
    framing     the same frames on a serial line: COBS + CRC-16/CCITT-FALSE (cobs.py, crc.py); its C twin
                in csrc/ (the extension _cframing) runs under it when built (framing_core says which)
    cores       the one rule of every optional compiled core: UARM_PURE_PYTHON, "auto"/"compiled"/"python"
    busload     the CAN bit budget of one cycle, classic and FD
    csource     C pack/unpack for the firmware, by cantools' C generator
    errors      ProtocolError and its family
"""

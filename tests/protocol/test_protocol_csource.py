"""C for the firmware: cantools' generator output compiles cleanly and packs what the host decodes."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from firmware_protocol import codec
from firmware_protocol.csource import write_c_source

GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="gcc is not installed: the C cannot be compiled here")
FLAGS = ["-Wall", "-Wextra", "-Werror", "-std=c99"]


@needs_gcc
@pytest.mark.parametrize("node", [None, "HOST", "JOINT", "DAQ"])
def test_c_source_compiles_without_warnings(tmp_path, node):
    header, source = write_c_source(tmp_path, node=node)
    run = subprocess.run([GCC, *FLAGS, "-c", str(source), "-o", str(tmp_path / "uarm.o")],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    text = header.read_text()
    assert "#define UARM_SYNC_FRAME_ID (0x80u)" in text  # every node hears SYNC
    if node is None:  # base ids: the firmware adds its node id
        assert "#define UARM_ENC_STATE_FRAME_ID (0x180u)" in text
        assert "#define UARM_TORQUE_CMD_LENGTH (7u)" in text


MAIN = r"""
#include <stdio.h>
#include "uarm.h"
int main(void) {
    uint8_t buf[8];
    struct uarm_torque_cmd_t t = {0};
    t.torque_1 = uarm_torque_cmd_torque_1_encode(0.1234);
    t.torque_2 = uarm_torque_cmd_torque_2_encode(-2.0);
    t.torque_3 = uarm_torque_cmd_torque_3_encode(3.2767);
    t.counter = 9;
    int n = uarm_torque_cmd_pack(buf, &t, sizeof buf);
    for (int i = 0; i < n; i++) printf("%02x", buf[i]);
    printf("\n");
    struct uarm_enc_state_t e = {0};
    e.count = -123456; e.enabled = 1; e.watchdog_tripped = 1; e.counter = 14;
    n = uarm_enc_state_pack(buf, &e, sizeof buf);
    for (int i = 0; i < n; i++) printf("%02x", buf[i]);
    printf("\n");
    return 0;
}
"""


@needs_gcc
def test_c_packs_what_python_encodes(tmp_path):
    _, source = write_c_source(tmp_path)
    (tmp_path / "main.c").write_text(MAIN)
    exe = tmp_path / "pack"
    build = subprocess.run([GCC, *FLAGS, str(source), str(tmp_path / "main.c"), "-lm", "-o", str(exe)],
                           capture_output=True, text=True, timeout=120)
    assert build.returncode == 0, build.stderr
    lines = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30, check=True).stdout.split()
    m = codec.messages
    torque = codec.encode(m.TORQUE_CMD(0.1234, -2.0, 3.2767, 9))[1]
    enc = codec.encode(m.ENC_STATE(1, -123456, True, False, False, True, 14))[1]
    assert lines == [torque.hex(), enc.hex()]

"""C for the firmware: cantools' generator output compiles cleanly and packs what the host decodes."""

from __future__ import annotations

import re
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


FRAMING_MAIN = r"""
#include <stdio.h>
#include <string.h>
#include "framing.h"
static void hex(const uint8_t *p, size_t n) { for (size_t i = 0; i < n; i++) printf("%02x", p[i]); }
static void on_frame(void *ctx, uint16_t id, const uint8_t *payload, size_t n) {
    (void)ctx;
    printf("frame %03x ", id);
    hex(payload, n);
    printf("\n");
}
int main(void) {
    const uint8_t a[4] = {0x32, 0x28, 0x00, 0x11}, b[7] = {0x00, 0x00, 0xc2, 0xff, 0x16, 0x00, 0x00};
    uf_frame frames[2] = {{0x181, 4, a}, {0x284, 7, b}};
    uint8_t out[2 * (UF_MAX_PACKET(UF_CLASSIC_MAX_PAYLOAD) + 1) + 1];
    size_t n, bad;
    if (uf_encode_frames(frames, 2, UF_CLASSIC_MAX_PAYLOAD, out, &n, &bad) != UF_OK) return 1;
    printf("burst ");
    hex(out, n);
    printf("\n");
    uf_decoder d;
    uf_decoder_init(&d, UF_CLASSIC_MAX_PAYLOAD);
    const uint8_t garbage[3] = {0x13, 0x37, 0x00};
    uf_decoder_feed(&d, garbage, sizeof garbage, on_frame, NULL);
    for (size_t i = 0; i < n; i++) uf_decoder_feed(&d, out + i, 1, on_frame, NULL); /* byte by byte */
    out[3] ^= 0x40; /* one bit flipped in the first frame: its CRC fails, the second still comes */
    uf_decoder_feed(&d, out, n, on_frame, NULL);
    printf("stats %u %u %u %u\n", (unsigned)d.stats.frames, (unsigned)d.stats.crc_errors,
           (unsigned)d.stats.framing_errors, (unsigned)d.stats.bytes_discarded);
    return 0;
}
"""


@needs_gcc
def test_the_shipped_framing_c_frames_and_decodes_what_python_does(tmp_path):
    """framing.c as `rig protocol c-source` hands it to a firmware author: it compiles cleanly on its own
    and gives the Python framing's bytes, frames and counters (the same stream fed to FrameDecoder)."""
    from firmware_protocol import cores
    from firmware_protocol.csource import write_framing_source
    from firmware_protocol.framing import FrameDecoder, encode_frames

    header, source = write_framing_source(tmp_path)
    assert header.name == "uarm_framing.h"
    main_c = FRAMING_MAIN.replace('"framing.h"', '"uarm_framing.h"')
    (tmp_path / "main.c").write_text(re.sub(r"\bUF_", "UARM_UF_", re.sub(r"\buf_", "uarm_uf_", main_c)))
    exe = tmp_path / "framing"
    build = subprocess.run([GCC, *FLAGS, str(source), str(tmp_path / "main.c"), "-o", str(exe)],
                           capture_output=True, text=True, timeout=120)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30, check=True)
    lines = run.stdout.split("\n")

    frames = [(0x181, bytes([0x32, 0x28, 0x00, 0x11])), (0x284, bytes([0, 0, 0xC2, 0xFF, 0x16, 0, 0]))]
    with cores.forcing("python", "framing"):  # the reference, not the extension built from the same C
        burst = encode_frames(frames)
        decoder = FrameDecoder()
    assert lines[0] == f"burst {burst.hex()}"
    flipped = bytearray(burst)
    flipped[3] ^= 0x40
    got = decoder.feed(b"\x13\x37\x00") + [f for i in range(len(burst)) for f in decoder.feed(burst[i:i + 1])]
    got += decoder.feed(bytes(flipped))
    assert lines[1:-2] == [f"frame {fid:03x} {payload.hex()}" for fid, payload in got]
    st = decoder.stats
    assert lines[-2] == f"stats {st.frames} {st.crc_errors} {st.framing_errors} {st.bytes_discarded}"
    assert st.frames == 3 and st.crc_errors == 1 and st.framing_errors == 1  # the garbage, the flipped CRC


@needs_gcc
def test_two_named_framings_link_into_one_program(tmp_path):
    """--name prefixes the framing's files, include guard and symbols (issue 25 item 5): a firmware with a
    gateway on two UARTs links both, and each frames as the package's framing does."""
    from firmware_protocol.csource import write_framing_source

    sources = [write_framing_source(tmp_path, name)[1] for name in ("left", "right")]
    (tmp_path / "main.c").write_text(r"""
#include <stdio.h>
#include <string.h>
#include "left_framing.h"
#include "right_framing.h"
int main(void) {
    const uint8_t p[2] = {0x01, 0x02};
    uint8_t a[LEFT_UF_MAX_FRAME(8)], b[RIGHT_UF_MAX_FRAME(8)];
    size_t na, nb;
    if (left_uf_encode_frame(0x181, p, 2, 8, a, &na) != LEFT_UF_OK) return 1;
    if (right_uf_encode_frame(0x181, p, 2, 8, b, &nb) != RIGHT_UF_OK) return 1;
    for (size_t i = 0; i < na; i++) printf("%02x", a[i]);
    printf(" %d\n", na == nb && memcmp(a, b, na) == 0);
    return 0;
}
""")
    exe = tmp_path / "two"
    build = subprocess.run([GCC, *FLAGS, *map(str, sources), str(tmp_path / "main.c"), "-o", str(exe)],
                           capture_output=True, text=True, timeout=120)
    assert build.returncode == 0, build.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30, check=True).stdout.split()
    from firmware_protocol import cores
    from firmware_protocol.framing import encode_frames

    with cores.forcing("python", "framing"):
        assert out == [encode_frames([(0x181, b"\x01\x02")]).hex(), "1"]

/* The serial framing in plain C99 (framing.h says what each function does); firmware_protocol/framing.py,
 * cobs.py and crc.py are the readable reference this follows check for check, and tests/protocol compares
 * the two byte for byte. */
#include "framing.h"

#include <string.h>

/* CRC-16/CCITT-FALSE a byte at a time: TABLE[b] is the register after shifting b through it from zero
 * (8 steps of: shift left, xor 0x1021 when a 1 falls out). */
static const uint16_t TABLE[256] = {
    0x0000, 0x1021, 0x2042, 0x3063, 0x4084, 0x50A5, 0x60C6, 0x70E7,
    0x8108, 0x9129, 0xA14A, 0xB16B, 0xC18C, 0xD1AD, 0xE1CE, 0xF1EF,
    0x1231, 0x0210, 0x3273, 0x2252, 0x52B5, 0x4294, 0x72F7, 0x62D6,
    0x9339, 0x8318, 0xB37B, 0xA35A, 0xD3BD, 0xC39C, 0xF3FF, 0xE3DE,
    0x2462, 0x3443, 0x0420, 0x1401, 0x64E6, 0x74C7, 0x44A4, 0x5485,
    0xA56A, 0xB54B, 0x8528, 0x9509, 0xE5EE, 0xF5CF, 0xC5AC, 0xD58D,
    0x3653, 0x2672, 0x1611, 0x0630, 0x76D7, 0x66F6, 0x5695, 0x46B4,
    0xB75B, 0xA77A, 0x9719, 0x8738, 0xF7DF, 0xE7FE, 0xD79D, 0xC7BC,
    0x48C4, 0x58E5, 0x6886, 0x78A7, 0x0840, 0x1861, 0x2802, 0x3823,
    0xC9CC, 0xD9ED, 0xE98E, 0xF9AF, 0x8948, 0x9969, 0xA90A, 0xB92B,
    0x5AF5, 0x4AD4, 0x7AB7, 0x6A96, 0x1A71, 0x0A50, 0x3A33, 0x2A12,
    0xDBFD, 0xCBDC, 0xFBBF, 0xEB9E, 0x9B79, 0x8B58, 0xBB3B, 0xAB1A,
    0x6CA6, 0x7C87, 0x4CE4, 0x5CC5, 0x2C22, 0x3C03, 0x0C60, 0x1C41,
    0xEDAE, 0xFD8F, 0xCDEC, 0xDDCD, 0xAD2A, 0xBD0B, 0x8D68, 0x9D49,
    0x7E97, 0x6EB6, 0x5ED5, 0x4EF4, 0x3E13, 0x2E32, 0x1E51, 0x0E70,
    0xFF9F, 0xEFBE, 0xDFDD, 0xCFFC, 0xBF1B, 0xAF3A, 0x9F59, 0x8F78,
    0x9188, 0x81A9, 0xB1CA, 0xA1EB, 0xD10C, 0xC12D, 0xF14E, 0xE16F,
    0x1080, 0x00A1, 0x30C2, 0x20E3, 0x5004, 0x4025, 0x7046, 0x6067,
    0x83B9, 0x9398, 0xA3FB, 0xB3DA, 0xC33D, 0xD31C, 0xE37F, 0xF35E,
    0x02B1, 0x1290, 0x22F3, 0x32D2, 0x4235, 0x5214, 0x6277, 0x7256,
    0xB5EA, 0xA5CB, 0x95A8, 0x8589, 0xF56E, 0xE54F, 0xD52C, 0xC50D,
    0x34E2, 0x24C3, 0x14A0, 0x0481, 0x7466, 0x6447, 0x5424, 0x4405,
    0xA7DB, 0xB7FA, 0x8799, 0x97B8, 0xE75F, 0xF77E, 0xC71D, 0xD73C,
    0x26D3, 0x36F2, 0x0691, 0x16B0, 0x6657, 0x7676, 0x4615, 0x5634,
    0xD94C, 0xC96D, 0xF90E, 0xE92F, 0x99C8, 0x89E9, 0xB98A, 0xA9AB,
    0x5844, 0x4865, 0x7806, 0x6827, 0x18C0, 0x08E1, 0x3882, 0x28A3,
    0xCB7D, 0xDB5C, 0xEB3F, 0xFB1E, 0x8BF9, 0x9BD8, 0xABBB, 0xBB9A,
    0x4A75, 0x5A54, 0x6A37, 0x7A16, 0x0AF1, 0x1AD0, 0x2AB3, 0x3A92,
    0xFD2E, 0xED0F, 0xDD6C, 0xCD4D, 0xBDAA, 0xAD8B, 0x9DE8, 0x8DC9,
    0x7C26, 0x6C07, 0x5C64, 0x4C45, 0x3CA2, 0x2C83, 0x1CE0, 0x0CC1,
    0xEF1F, 0xFF3E, 0xCF5D, 0xDF7C, 0xAF9B, 0xBFBA, 0x8FD9, 0x9FF8,
    0x6E17, 0x7E36, 0x4E55, 0x5E74, 0x2E93, 0x3EB2, 0x0ED1, 0x1EF0,
};

uint16_t uf_crc16(const uint8_t *data, size_t n, uint16_t crc) {
    for (size_t i = 0; i < n; i++) crc = (uint16_t)((crc << 8) ^ TABLE[(uint8_t)((crc >> 8) ^ data[i])]);
    return crc;
}

size_t uf_cobs_encode(const uint8_t *in, size_t n, uint8_t *out) {
    size_t code_at = 0, o = 1; /* where the open group's code byte goes; the next free byte */
    uint8_t code = 1;          /* the open group's length + 1 */
    for (size_t i = 0; i < n; i++) {
        if (in[i] == 0) { /* the zero ends the group: its code stands for it */
            out[code_at] = code;
            code_at = o++;
            code = 1;
            continue;
        }
        out[o++] = in[i];
        if (++code == 0xFF) { /* a full group of 254: code 0xFF, no zero implied */
            out[code_at] = code;
            if (i + 1 == n) return o; /* an empty group after a full one at the end is implied */
            code_at = o++;
            code = 1;
        }
    }
    out[code_at] = code;
    return o;
}

uf_status uf_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t *out_n) {
    size_t i = 0, o = 0;
    while (i < n) {
        uint8_t code = in[i];
        if (code == 0) return UF_ERR_COBS;
        size_t end = i + code;
        if (end > n) return UF_ERR_COBS;
        for (size_t j = i + 1; j < end; j++) {
            if (in[j] == 0) return UF_ERR_COBS;
            out[o++] = in[j];
        }
        i = end;
        if (code != 0xFF && i < n) out[o++] = 0;
    }
    *out_n = o;
    return UF_OK;
}

uf_status uf_pack(uint16_t id, const uint8_t *payload, size_t n, size_t max_payload, uint8_t *out,
                  size_t *out_n) {
    uint8_t body[UF_HEADER_BYTES + UF_FD_MAX_PAYLOAD + UF_CRC_BYTES];
    if (id > UF_MAX_ID) return UF_ERR_ID;
    if (n > max_payload || n > UF_FD_MAX_PAYLOAD) return UF_ERR_SIZE;
    body[0] = (uint8_t)(id >> 8);
    body[1] = (uint8_t)(id & 0xFF);
    if (n) memcpy(body + UF_HEADER_BYTES, payload, n);
    uint16_t crc = uf_crc16(body, UF_HEADER_BYTES + n, UF_CRC_INIT);
    body[UF_HEADER_BYTES + n] = (uint8_t)(crc >> 8);
    body[UF_HEADER_BYTES + n + 1] = (uint8_t)(crc & 0xFF);
    *out_n = uf_cobs_encode(body, UF_HEADER_BYTES + n + UF_CRC_BYTES, out);
    return UF_OK;
}

uf_status uf_encode_frame(uint16_t id, const uint8_t *payload, size_t n, size_t max_payload, uint8_t *out,
                          size_t *out_n) {
    size_t len;
    uf_status st = uf_pack(id, payload, n, max_payload, out + 1, &len);
    if (st != UF_OK) return st;
    out[0] = 0;
    out[len + 1] = 0;
    *out_n = len + 2;
    return UF_OK;
}

uf_status uf_encode_frames(const uf_frame *frames, size_t count, size_t max_payload, uint8_t *out,
                           size_t *out_n, size_t *bad) {
    size_t o = 0;
    if (count) out[o++] = 0;
    for (size_t k = 0; k < count; k++) {
        size_t len;
        uf_status st = uf_pack(frames[k].id, frames[k].data, frames[k].len, max_payload, out + o, &len);
        if (st != UF_OK) {
            *bad = k;
            return st;
        }
        o += len;
        out[o++] = 0; /* ends this frame and begins the next */
    }
    *out_n = o;
    return UF_OK;
}

uf_status uf_unpack(const uint8_t *packet, size_t n, size_t max_payload, uint16_t *id, uint8_t *payload,
                    size_t *payload_n) {
    uint8_t body[UF_MAX_PACKET(UF_FD_MAX_PAYLOAD)];
    size_t bn;
    if (max_payload > UF_FD_MAX_PAYLOAD) return UF_ERR_SIZE;
    if (n > UF_MAX_PACKET(max_payload)) return UF_ERR_LONG;
    if (uf_cobs_decode(packet, n, body, &bn) != UF_OK) return UF_ERR_COBS;
    if (bn < UF_HEADER_BYTES + UF_CRC_BYTES) return UF_ERR_SHORT;
    size_t len = bn - UF_HEADER_BYTES - UF_CRC_BYTES;
    if (len > max_payload) return UF_ERR_PAYLOAD;
    uint16_t got = (uint16_t)(body[bn - 2] << 8 | body[bn - 1]);
    if (got != uf_crc16(body, bn - UF_CRC_BYTES, UF_CRC_INIT)) return UF_ERR_CRC;
    uint16_t frame_id = (uint16_t)(body[0] << 8 | body[1]);
    if (frame_id > UF_MAX_ID) return UF_ERR_RESERVED;
    *id = frame_id;
    if (len) memcpy(payload, body + UF_HEADER_BYTES, len);
    *payload_n = len;
    return UF_OK;
}

uf_status uf_decoder_init(uf_decoder *d, size_t max_payload) {
    if (max_payload > UF_FD_MAX_PAYLOAD) return UF_ERR_SIZE;
    memset(d, 0, sizeof *d);
    d->max_payload = max_payload;
    d->limit = UF_MAX_PACKET(max_payload);
    return UF_OK;
}

/* A delimiter: the bytes since the last one are a packet (none: idle line or a leading delimiter). */
static void end_packet(uf_decoder *d, uf_on_frame on_frame, void *ctx) {
    uint8_t payload[UF_FD_MAX_PAYLOAD];
    uint16_t id;
    size_t n;
    if (d->overflow) { /* the over-long run is over: counted when it began */
        d->overflow = 0;
        return;
    }
    if (d->len == 0) return;
    uf_status st = uf_unpack(d->buf, d->len, d->max_payload, &id, payload, &n);
    if (st == UF_OK) {
        d->stats.frames++;
        on_frame(ctx, id, payload, n);
    } else {
        if (st == UF_ERR_CRC) d->stats.crc_errors++;
        else d->stats.framing_errors++;
        d->stats.bytes_discarded += (uint32_t)d->len;
        d->last = st;
    }
    d->len = 0;
}

void uf_decoder_feed(uf_decoder *d, const uint8_t *data, size_t n, uf_on_frame on_frame, void *ctx) {
    for (size_t i = 0; i < n; i++) {
        uint8_t b = data[i];
        if (b == 0) {
            end_packet(d, on_frame, ctx);
        } else if (d->overflow) {
            d->stats.bytes_discarded++;
        } else {
            d->buf[d->len++] = b;
            if (d->len > d->limit) { /* longer than any frame: a delimiter was lost, or noise */
                d->stats.framing_errors++;
                d->stats.bytes_discarded += (uint32_t)d->len;
                d->last = UF_ERR_LONG;
                d->len = 0;
                d->overflow = 1;
            }
        }
    }
}

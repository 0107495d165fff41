/* The serial framing of firmware_protocol/framing.py in plain C99: the reference a firmware author ports
 * to the microcontroller's UART gateway. No allocation, no Python, no global state.
 *
 * On the wire, one frame is
 *
 *     0x00 | COBS( id_hi id_lo | payload (0..max_payload bytes) | crc_hi crc_lo ) | 0x00
 *
 * id: the 11-bit CAN id, big-endian, top 5 bits reserved (0); crc: CRC-16/CCITT-FALSE over id and
 * payload, big-endian. A burst shares one delimiter between consecutive frames.
 */
#ifndef UARM_FRAMING_H
#define UARM_FRAMING_H

#include <stddef.h>
#include <stdint.h>

#define UF_MAX_ID 0x7FFu
#define UF_HEADER_BYTES 2u
#define UF_CRC_BYTES 2u
#define UF_CLASSIC_MAX_PAYLOAD 8u
#define UF_FD_MAX_PAYLOAD 64u
#define UF_CRC_INIT 0xFFFFu
/* Longest COBS packet (delimiters excluded) of a frame with `max_payload` bytes: one code byte per 254. */
#define UF_MAX_PACKET(max_payload) \
    ((UF_HEADER_BYTES + (max_payload) + UF_CRC_BYTES) + (UF_HEADER_BYTES + (max_payload) + UF_CRC_BYTES) / 254u + 1u)
/* Bytes encode_frame can write for one frame: the packet and both delimiters. */
#define UF_MAX_FRAME(max_payload) (UF_MAX_PACKET(max_payload) + 2u)

/* Why a packet is not a frame, in the order the checks run (the Python's decode_packet order). */
typedef enum {
    UF_OK = 0,
    UF_ERR_LONG,      /* longer than any valid packet */
    UF_ERR_COBS,      /* a zero byte inside, or a group running past the end */
    UF_ERR_SHORT,     /* fewer than id + CRC after COBS (truncated) */
    UF_ERR_PAYLOAD,   /* payload over max_payload */
    UF_ERR_CRC,       /* CRC mismatch */
    UF_ERR_RESERVED,  /* id with reserved bits set */
    UF_ERR_ID,        /* encode: id over 11 bits */
    UF_ERR_SIZE       /* encode: payload over max_payload */
} uf_status;

typedef struct {
    uint16_t id;
    uint8_t len;
    const uint8_t *data;
} uf_frame;

/* CRC-16/CCITT-FALSE (poly 0x1021, no reflection, no final xor) of data, continuing from crc
 * (UF_CRC_INIT to start). uf_crc16("123456789", 9, UF_CRC_INIT) == 0x29B1. */
uint16_t uf_crc16(const uint8_t *data, size_t n, uint16_t crc);

/* COBS: out needs n + n / 254 + 1 bytes; returns the packet's length. No delimiter is written. */
size_t uf_cobs_encode(const uint8_t *in, size_t n, uint8_t *out);
/* The data of one packet (delimiters removed) into out (n bytes suffice); UF_OK or UF_ERR_COBS. */
uf_status uf_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t *out_n);

/* One frame's packet, without delimiters, into out (UF_MAX_PACKET(max_payload) bytes). */
uf_status uf_pack(uint16_t id, const uint8_t *payload, size_t n, size_t max_payload, uint8_t *out,
                  size_t *out_n);
/* One frame with its leading and trailing delimiter (UF_MAX_FRAME(max_payload) bytes). */
uf_status uf_encode_frame(uint16_t id, const uint8_t *payload, size_t n, size_t max_payload, uint8_t *out,
                          size_t *out_n);
/* count frames in one write: a delimiter before, between and after (count * (UF_MAX_PACKET + 1) + 1
 * bytes); nothing at all for count 0. On an error, *bad is the index of the frame refused. */
uf_status uf_encode_frames(const uf_frame *frames, size_t count, size_t max_payload, uint8_t *out,
                           size_t *out_n, size_t *bad);

/* The frame in one packet (delimiters removed): its id and payload (max_payload bytes at most, into
 * payload). A packet up to UF_MAX_PACKET(max_payload) bytes long is decoded in a stack buffer. */
uf_status uf_unpack(const uint8_t *packet, size_t n, size_t max_payload, uint16_t *id, uint8_t *payload,
                    size_t *payload_n);

/* ---- the streaming decoder: bytes in, in pieces of any size; frames out through a callback ---- */

typedef struct {
    uint32_t frames;
    uint32_t crc_errors;
    uint32_t framing_errors;  /* COBS, length, reserved id bits, and over-long runs without a delimiter */
    uint32_t bytes_discarded; /* of bad packets and over-long runs; delimiters are not counted */
} uf_stats;

typedef void (*uf_on_frame)(void *ctx, uint16_t id, const uint8_t *payload, size_t n);

typedef struct {
    uint8_t buf[UF_MAX_PACKET(UF_FD_MAX_PAYLOAD) + 1]; /* the packet so far: one byte past the limit */
    size_t len;
    size_t max_payload;
    size_t limit;       /* UF_MAX_PACKET(max_payload) */
    int overflow;       /* inside an over-long run: drop everything up to the next delimiter */
    uf_status last;     /* the latest reason a packet was dropped (UF_OK: none yet) */
    uf_stats stats;
} uf_decoder;

/* max_payload 0..UF_FD_MAX_PAYLOAD; UF_ERR_SIZE beyond. */
uf_status uf_decoder_init(uf_decoder *d, size_t max_payload);
/* Every complete good frame in data goes to on_frame, in order; a bad packet is dropped and counted
 * and the next delimiter resynchronises. A packet cut by the end of data waits for the next call. */
void uf_decoder_feed(uf_decoder *d, const uint8_t *data, size_t n, uf_on_frame on_frame, void *ctx);

#endif

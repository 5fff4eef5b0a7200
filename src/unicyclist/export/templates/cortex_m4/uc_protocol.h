/* uc_protocol.h: the framed serial protocol, version 1 (see docs/firmware.md).

   Frame: version (u8) | type (u8) | seq (u32 LE) | payload | crc (u16 LE), CRC-16/
   CCITT-FALSE (poly 0x1021, init 0xFFFF) over everything before it; COBS-encoded and
   followed by one 0x00 delimiter. Little-endian numbers, IEEE 754 binary32 reals.
   The host side is unicyclist.hil.protocol; both implement exactly this.
   Shipped by unicyclist (export firmware --target cortex-m4f); C99, no heap. */
#ifndef UC_PROTOCOL_H
#define UC_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#define UC_PROTOCOL_VERSION 1u
#define UC_MAX_FRAME 96u /* bytes before COBS: header, payload, CRC */
#define UC_MAX_WIRE (UC_MAX_FRAME + UC_MAX_FRAME / 254u + 2u)
#define UC_HEADER_BYTES 6u

enum uc_msg_type {
    UC_MSG_SENSOR = 0x01,
    UC_MSG_COMMAND = 0x02,
    UC_MSG_TELEMETRY = 0x03,
    UC_MSG_PARAM_READ = 0x04,
    UC_MSG_PARAM_VALUE = 0x05,
    UC_MSG_PARAM_WRITE = 0x06,
    UC_MSG_MODE = 0x07,
    UC_MSG_STOP = 0x08,
    UC_MSG_LOG = 0x09,
    UC_MSG_TELEMETRY_REQUEST = 0x0A,
    UC_MSG_NACK = 0x0B
};

/* The command frame's safety byte and reason byte. */
enum uc_safety { UC_SAFE_OK = 0, UC_SAFE_HOLDING = 1, UC_SAFE_CUT = 2 };
enum uc_reason {
    UC_REASON_NONE = 0,
    UC_REASON_NO_FRAME = 1,
    UC_REASON_CORRUPT = 2,
    UC_REASON_FUTURE = 3,
    UC_REASON_STOP = 4,
    UC_REASON_IDLE = 5,
    UC_REASON_STALE = 6
};

/* One decoded frame (payload still packed). */
typedef struct {
    uint8_t type;
    uint32_t seq;
    uint8_t payload[UC_MAX_FRAME];
    size_t length; /* payload bytes */
} uc_frame;

/* Receiver: feed bytes one at a time. */
typedef struct {
    uint8_t buf[UC_MAX_WIRE];
    size_t n;
    int overflow;
    uint32_t crc_errors; /* frames whose CRC did not match */
    uint32_t malformed;  /* bad COBS, too short or long, other version, bad size */
} uc_receiver;

uint16_t uc_crc16(const uint8_t *data, size_t n);
/* COBS: returns the encoded length; out must hold n + n / 254 + 1 bytes. */
size_t uc_cobs_encode(const uint8_t *in, size_t n, uint8_t *out);
/* Returns the decoded length, or (size_t)-1 for bad input. */
size_t uc_cobs_decode(const uint8_t *in, size_t n, uint8_t *out);

void uc_receiver_init(uc_receiver *rx);
/* Returns 1 when byte completes a valid frame (written to *frame), 0 otherwise; errors
   are counted in rx. */
int uc_receiver_feed(uc_receiver *rx, uint8_t byte, uc_frame *frame);

/* Packs header, payload and CRC, COBS-encodes them and appends 0x00; returns the
   number of bytes written to wire (at most UC_MAX_WIRE + 1), 0 when too long. */
size_t uc_frame_encode(uint8_t type, uint32_t seq, const uint8_t *payload, size_t n,
                       uint8_t *wire);

/* Little-endian packing helpers. */
void uc_put_u16(uint8_t *p, uint16_t v);
void uc_put_u32(uint8_t *p, uint32_t v);
void uc_put_f32(uint8_t *p, float v);
uint16_t uc_get_u16(const uint8_t *p);
uint32_t uc_get_u32(const uint8_t *p);
float uc_get_f32(const uint8_t *p);

#endif /* UC_PROTOCOL_H */

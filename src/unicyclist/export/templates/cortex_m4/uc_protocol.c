/* uc_protocol.c: the framed serial protocol, version 1 (see uc_protocol.h). */
#include <string.h>

#include "uc_protocol.h"

uint16_t uc_crc16(const uint8_t *data, size_t n)
{
    uint16_t crc = 0xFFFFu;
    size_t i;
    int b;
    for (i = 0; i < n; ++i) {
        crc = (uint16_t)(crc ^ ((uint16_t)data[i] << 8));
        for (b = 0; b < 8; ++b) {
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
        }
    }
    return crc;
}

size_t uc_cobs_encode(const uint8_t *in, size_t n, uint8_t *out)
{
    size_t code_at = 0, o = 1, i;
    uint8_t code = 1;
    for (i = 0; i < n; ++i) {
        if (in[i] == 0) {
            out[code_at] = code;
            code_at = o++;
            code = 1;
        } else {
            out[o++] = in[i];
            if (++code == 0xFFu) {
                out[code_at] = code;
                code_at = o++;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    return o;
}

size_t uc_cobs_decode(const uint8_t *in, size_t n, uint8_t *out)
{
    size_t i = 0, o = 0, j;
    while (i < n) {
        uint8_t code = in[i];
        if (code == 0 || i + code > n) {
            return (size_t)-1;
        }
        for (j = 1; j < code; ++j) {
            if (in[i + j] == 0) {
                return (size_t)-1;
            }
            out[o++] = in[i + j];
        }
        i += code;
        if (code != 0xFFu && i < n) {
            out[o++] = 0;
        }
    }
    return o;
}

void uc_receiver_init(uc_receiver *rx) { memset(rx, 0, sizeof *rx); }

static int uc_unpack(uc_receiver *rx, uc_frame *frame)
{
    uint8_t raw[UC_MAX_WIRE];
    size_t n = uc_cobs_decode(rx->buf, rx->n, raw);
    if (n == (size_t)-1 || n < UC_HEADER_BYTES + 2u || n > UC_MAX_FRAME) {
        ++rx->malformed;
        return 0;
    }
    if (uc_crc16(raw, n - 2u) != uc_get_u16(raw + n - 2u)) {
        ++rx->crc_errors;
        return 0;
    }
    if (raw[0] != UC_PROTOCOL_VERSION) {
        ++rx->malformed;
        return 0;
    }
    frame->type = raw[1];
    frame->seq = uc_get_u32(raw + 2);
    frame->length = n - UC_HEADER_BYTES - 2u;
    memcpy(frame->payload, raw + UC_HEADER_BYTES, frame->length);
    return 1;
}

int uc_receiver_feed(uc_receiver *rx, uint8_t byte, uc_frame *frame)
{
    int ok = 0;
    if (byte != 0) {
        if (rx->n < sizeof rx->buf) {
            rx->buf[rx->n++] = byte;
        } else {
            rx->overflow = 1;
        }
        return 0;
    }
    if (rx->overflow) {
        ++rx->malformed;
    } else if (rx->n > 0) {
        ok = uc_unpack(rx, frame);
    }
    rx->n = 0;
    rx->overflow = 0;
    return ok;
}

size_t uc_frame_encode(uint8_t type, uint32_t seq, const uint8_t *payload, size_t n,
                       uint8_t *wire)
{
    uint8_t raw[UC_MAX_FRAME];
    size_t len;
    if (n + UC_HEADER_BYTES + 2u > UC_MAX_FRAME) {
        return 0;
    }
    raw[0] = (uint8_t)UC_PROTOCOL_VERSION;
    raw[1] = type;
    uc_put_u32(raw + 2, seq);
    if (n > 0) {
        memcpy(raw + UC_HEADER_BYTES, payload, n);
    }
    uc_put_u16(raw + UC_HEADER_BYTES + n, uc_crc16(raw, UC_HEADER_BYTES + n));
    len = uc_cobs_encode(raw, UC_HEADER_BYTES + n + 2u, wire);
    wire[len] = 0;
    return len + 1u;
}

void uc_put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

void uc_put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)(v >> 24);
}

void uc_put_f32(uint8_t *p, float v)
{
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    uc_put_u32(p, u);
}

uint16_t uc_get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

uint32_t uc_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

float uc_get_f32(const uint8_t *p)
{
    uint32_t u = uc_get_u32(p);
    float v;
    memcpy(&v, &u, sizeof v);
    return v;
}

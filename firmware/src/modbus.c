#include "modbus.h"

uint16_t mb_crc16(const uint8_t *data, size_t len)
{
    uint16_t crc = 0xFFFFu;
    for (size_t i = 0; i < len; i++) {
        crc ^= data[i];
        for (int b = 0; b < 8; b++) {
            crc = (crc & 1u) ? (uint16_t)((crc >> 1) ^ 0xA001u) : (uint16_t)(crc >> 1);
        }
    }
    return crc;
}

/* AirExo encoders: one register, 12-bit single-turn count in the low bits. */
static uint16_t decode_airexo(const uint8_t *d)
{
    uint16_t count = (uint16_t)(((uint16_t)d[0] << 8 | d[1]) & 0x0FFFu);
    return (uint16_t)(count << 4);
}

/* Briter BRT: 32-bit multi-turn value, high word first; 4096 counts per turn. */
static uint16_t decode_brt(const uint8_t *d)
{
    uint32_t v = (uint32_t)d[0] << 24 | (uint32_t)d[1] << 16 | (uint32_t)d[2] << 8 | d[3];
    return (uint16_t)((v % 4096u) << 4);
}

static const struct mb_profile profiles[AX_PROFILE_COUNT] = {
    [AX_PROFILE_AIREXO] = {MB_FC_READ_HOLDING, 0x0041u, 1u, decode_airexo},
    [AX_PROFILE_BRT] = {MB_FC_READ_HOLDING, 0x0000u, 2u, decode_brt},
};

const struct mb_profile *mb_profile_get(uint8_t profile)
{
    return profile < AX_PROFILE_COUNT ? &profiles[profile] : NULL;
}

size_t mb_reply_len(const struct mb_profile *p)
{
    return 3u + 2u * (size_t)p->count + 2u;
}

size_t mb_build_request(uint8_t id, const struct mb_profile *p, uint8_t out[MB_REQUEST_LEN])
{
    out[0] = id;
    out[1] = p->function;
    out[2] = (uint8_t)(p->reg >> 8);
    out[3] = (uint8_t)(p->reg & 0xFFu);
    out[4] = (uint8_t)(p->count >> 8);
    out[5] = (uint8_t)(p->count & 0xFFu);
    uint16_t crc = mb_crc16(out, 6);
    out[6] = (uint8_t)(crc & 0xFFu);
    out[7] = (uint8_t)(crc >> 8);
    return MB_REQUEST_LEN;
}

size_t mb_expected_len(const uint8_t *buf, size_t len)
{
    if (len < 2) {
        return 0;
    }
    if (buf[1] & MB_EXCEPTION_BIT) {
        return MB_EXCEPTION_LEN;
    }
    if (len < 3) {
        return 0;
    }
    size_t n = 3u + (size_t)buf[2] + 2u;
    return n > MB_MAX_REPLY_LEN ? MB_MAX_REPLY_LEN : n;
}

enum ax_status mb_classify(const uint8_t *buf, size_t len, uint8_t id, const struct mb_profile *p,
                           uint16_t *angle, uint8_t *exc_code)
{
    if (len == 0) {
        return AX_ST_TIMEOUT;
    }
    size_t want = mb_expected_len(buf, len);
    if (want == 0 || len < want) {
        return AX_ST_TRUNCATED;
    }
    len = want;
    uint16_t crc = (uint16_t)(buf[len - 2] | (uint16_t)buf[len - 1] << 8);
    if (mb_crc16(buf, len - 2) != crc) {
        return AX_ST_BAD_CRC;
    }
    if (buf[0] != id) {
        return AX_ST_WRONG_ID;
    }
    if (buf[1] == (p->function | MB_EXCEPTION_BIT)) {
        if (exc_code) {
            *exc_code = buf[2];
        }
        return AX_ST_EXCEPTION;
    }
    if (buf[1] != p->function || buf[2] != 2u * p->count || len != mb_reply_len(p)) {
        return AX_ST_BAD_REPLY;
    }
    if (angle) {
        *angle = p->decode(&buf[3]);
    }
    return AX_ST_OK;
}

/*
 * Modbus RTU master pieces: CRC-16/MODBUS, FC03 requests and reply classification,
 * and the encoder profiles (which register holds the angle and how to decode it).
 * Pure functions: no board access, so they are unit-tested on their own.
 */
#ifndef AX_MODBUS_H
#define AX_MODBUS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "airexo_proto.h"

#define MB_ID_MIN 1u
#define MB_ID_MAX 247u
#define MB_FC_READ_HOLDING 0x03u
#define MB_EXCEPTION_BIT 0x80u
#define MB_REQUEST_LEN 8u    /* id fc reg_hi reg_lo cnt_hi cnt_lo crc_lo crc_hi */
#define MB_EXCEPTION_LEN 5u  /* id fc|0x80 code crc_lo crc_hi */
#define MB_MAX_REPLY_LEN 32u /* longest reply the bus code collects (byte count capped) */

/* CRC-16/MODBUS: reflected poly 0xA001, init 0xFFFF; sent low byte first. */
uint16_t mb_crc16(const uint8_t *data, size_t len);

/* One encoder model: how to ask for the angle and how to turn the data bytes into a
 * 16-bit fraction of a turn. `data` points at the 2*count data bytes of a checked reply. */
struct mb_profile {
    uint8_t function;
    uint16_t reg;
    uint16_t count;
    uint16_t (*decode)(const uint8_t *data);
};

/* NULL for an unknown profile number. */
const struct mb_profile *mb_profile_get(uint8_t profile);

/* Length of a normal (non-exception) reply for this profile: id fc bc data[2*count] crc. */
size_t mb_reply_len(const struct mb_profile *p);

/* Writes the MB_REQUEST_LEN-byte request for `id` into out; returns its length. */
size_t mb_build_request(uint8_t id, const struct mb_profile *p, uint8_t out[MB_REQUEST_LEN]);

/* How many bytes the reply that starts with buf[0..len) will have once whole, from what
 * has arrived so far: 0 while that is not known yet (fewer than 2 bytes, or 2 bytes of a
 * normal reply before its byte count). Exception replies (function bit 7) are 5 bytes; a
 * normal reply's own byte count decides its length, capped at MB_MAX_REPLY_LEN. */
size_t mb_expected_len(const uint8_t *buf, size_t len);

/* Classifies a whole reply (len as given by mb_expected_len). Checks, in this order:
 * CRC (AX_ST_BAD_CRC: a corrupted id byte must not read as another slave), slave id
 * (AX_ST_WRONG_ID), exception function (AX_ST_EXCEPTION, *exc_code set), function code and
 * byte count (AX_ST_BAD_REPLY). On AX_ST_OK *angle holds the decoded angle. A len of 0
 * gives AX_ST_TIMEOUT and a short frame AX_ST_TRUNCATED. angle/exc_code may be NULL. */
enum ax_status mb_classify(const uint8_t *buf, size_t len, uint8_t id, const struct mb_profile *p,
                           uint16_t *angle, uint8_t *exc_code);

#endif /* AX_MODBUS_H */

/*
 * Shared by the C fuzz targets: the failure macro and reference checksums written from the
 * spec (docs/protocol.md), not from firmware/src, so a wrong firmware CRC cannot agree with
 * itself. Built both by clang with libFuzzer and by the project's compiler with
 * replay_main.c (ctest replays the regressions).
 */
#ifndef AX_FUZZ_COMMON_H
#define AX_FUZZ_COMMON_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* abort(), not assert(): must fire in release builds and libFuzzer saves the input. */
#define FZ_CHECK(cond)                                                              \
    do {                                                                            \
        if (!(cond)) {                                                              \
            fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #cond); \
            abort();                                                                \
        }                                                                           \
    } while (0)

/* CRC-16/MODBUS, MSB-first form of the reflected polynomial 0xA001 ("123456789" -> 0x4B37). */
static inline uint16_t fz_crc16(const uint8_t *p, size_t n)
{
    uint16_t crc = 0xFFFFu;
    for (size_t i = 0; i < n; i++) {
        for (unsigned b = 0; b < 8; b++) {
            unsigned bit = ((p[i] >> b) ^ crc) & 1u;
            crc >>= 1;
            if (bit) {
                crc ^= 0xA001u;
            }
        }
    }
    return crc;
}

/* CRC-32 (zlib), bitwise ("123456789" -> 0xCBF43926). */
static inline uint32_t fz_crc32(const uint8_t *p, size_t n)
{
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (unsigned b = 0; b < 8; b++) {
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
        }
    }
    return ~crc;
}

static inline uint32_t fz_le32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* Standard COBS decode of one frame (no 0x00 in it); -1 if invalid or longer than max. */
static inline long fz_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t max)
{
    size_t o = 0;
    size_t i = 0;
    while (i < n) {
        unsigned code = in[i++];
        if (code == 0 || code - 1u > n - i) {
            return -1;
        }
        for (unsigned k = 1; k < code; k++) {
            if (o >= max) {
                return -1;
            }
            out[o++] = in[i++];
        }
        if (code != 0xFFu && i < n) {
            if (o >= max) {
                return -1;
            }
            out[o++] = 0;
        }
    }
    return (long)o;
}

#endif /* AX_FUZZ_COMMON_H */

/*
 * libFuzzer target: Modbus RTU replies as the firmware validates and decodes them.
 *
 * Input: byte 0 slave id (1 + b % 247), byte 1 profile (b % AX_PROFILE_COUNT), byte 2 how the
 * reply arrives (bits 0..3: chunk-size seed; bit 4: the harness writes the correct CRC-16 at
 * the end of the frame, so the fuzzer reaches the checks behind the CRC), then the reply bytes.
 *
 * The bytes go through mb_classify() directly, and through encoder_bus.c on a one-bus board
 * stub (request, tx done, reply in chunks, classify), the path device_poll takes.
 */
#include <string.h>

#include "encoder_bus.h"
#include "fuzz_common.h"
#include "modbus.h"

#define MAX_REPLY 64u /* more than MB_MAX_REPLY_LEN: the bus must stop reading at the frame end */

/* ---- one-bus board stub (only what encoder_bus.c calls) ---- */
static struct {
    uint32_t now;
    const uint8_t *reply;
    size_t reply_len;
    size_t arrived;  /* bytes the line has delivered so far */
    size_t consumed; /* bytes the bus code has read or flushed */
    bool requested;  /* the request has been written: the slave answers after it */
    uint32_t chunk_seed;
    unsigned writes;
} sb;

uint32_t board_micros(void)
{
    return sb.now;
}

bool board_bus_open(uint8_t bus, uint32_t baud)
{
    (void)baud;
    return bus == 0;
}

void board_bus_set_driver(uint8_t bus, bool enable)
{
    (void)bus;
    (void)enable;
}

size_t board_bus_write(uint8_t bus, const uint8_t *data, size_t len)
{
    FZ_CHECK(bus == 0 && len > 0 && len <= MB_REQUEST_LEN);
    (void)data;
    sb.writes++;
    sb.requested = true;
    return len;
}

bool board_bus_tx_done(uint8_t bus)
{
    (void)bus;
    return true;
}

size_t board_bus_read(uint8_t bus, uint8_t *buf, size_t max)
{
    FZ_CHECK(bus == 0);
    size_t n = sb.arrived - sb.consumed;
    if (n > max) {
        n = max;
    }
    memcpy(buf, sb.reply + sb.consumed, n);
    sb.consumed += n;
    return n;
}

void board_bus_flush_rx(uint8_t bus)
{
    (void)bus;
    sb.consumed = sb.arrived;
}

/* The line delivers the next 1..16 bytes of the reply, once the request is out. */
static void line_step(void)
{
    if (!sb.requested || sb.arrived >= sb.reply_len) {
        return;
    }
    sb.chunk_seed = sb.chunk_seed * 1103515245u + 12345u;
    size_t n = 1u + (sb.chunk_seed >> 16) % 16u;
    sb.arrived = sb.arrived + n > sb.reply_len ? sb.reply_len : sb.arrived + n;
}

/* ---- reference decoding, from docs/protocol.md's profile table ---- */
static uint16_t ref_angle(uint8_t profile, const uint8_t *d)
{
    if (profile == AX_PROFILE_AIREXO) {
        return (uint16_t)((((unsigned)d[0] << 8 | d[1]) & 0x0FFFu) << 4);
    }
    uint32_t v = (uint32_t)d[0] << 24 | (uint32_t)d[1] << 16 | (uint32_t)d[2] << 8 | d[3];
    return (uint16_t)((v % 4096u) << 4);
}

static bool crc_ok(const uint8_t *f, size_t n)
{
    return n >= 2 && fz_crc16(f, n - 2) == (uint16_t)(f[n - 2] | f[n - 1] << 8);
}

/* Invariants of one classification of buf[0..n) for (id, profile). */
static void check_classify(const uint8_t *buf, size_t n, uint8_t id, uint8_t profile, enum ax_status st,
                           uint16_t angle, uint8_t exc)
{
    const struct mb_profile *p = mb_profile_get(profile);
    size_t good_len = 5u + 2u * p->count; /* id fc bc data crc */
    FZ_CHECK(st == AX_ST_OK || st == AX_ST_TIMEOUT || st == AX_ST_BAD_CRC || st == AX_ST_WRONG_ID ||
             st == AX_ST_EXCEPTION || st == AX_ST_BAD_REPLY || st == AX_ST_TRUNCATED);
    FZ_CHECK((st == AX_ST_TIMEOUT) == (n == 0));
    /* The frame length the spec implies: exception 5, else 3 + byte count + 2, capped at 32. */
    size_t want = 0;
    if (n >= 2 && (buf[1] & 0x80u)) {
        want = 5;
    } else if (n >= 3) {
        want = 5u + buf[2] > MB_MAX_REPLY_LEN ? MB_MAX_REPLY_LEN : 5u + buf[2];
    }
    bool whole = want != 0 && n >= want;
    if (n > 0) {
        FZ_CHECK((st == AX_ST_TRUNCATED) == !whole);
    }
    if (whole) {
        FZ_CHECK((st == AX_ST_BAD_CRC) == !crc_ok(buf, want));
        if (crc_ok(buf, want)) {
            FZ_CHECK((st == AX_ST_WRONG_ID) == (buf[0] != id));
        }
    }
    /* A correct reply is never refused. */
    if (n >= good_len && buf[0] == id && buf[1] == p->function && buf[2] == 2u * p->count &&
        crc_ok(buf, good_len)) {
        FZ_CHECK(st == AX_ST_OK);
    }
    switch (st) {
    case AX_ST_OK:
        FZ_CHECK(n >= good_len && want == good_len && crc_ok(buf, good_len));
        FZ_CHECK(buf[0] == id && buf[1] == MB_FC_READ_HOLDING && buf[2] == 2u * p->count);
        FZ_CHECK(angle == ref_angle(profile, &buf[3]));
        break;
    case AX_ST_EXCEPTION:
        FZ_CHECK(n >= 5 && buf[0] == id && buf[1] == (MB_FC_READ_HOLDING | 0x80u) && crc_ok(buf, 5));
        FZ_CHECK(exc == buf[2]);
        break;
    case AX_ST_BAD_REPLY:
        FZ_CHECK(whole && crc_ok(buf, want) && buf[0] == id);
        break;
    default: break;
    }
}

/* Runs one slot's transaction through encoder_bus.c; returns the slot's state afterwards. */
static void run_bus(const uint8_t *reply, size_t n, uint8_t id, uint8_t profile, uint32_t chunk_seed)
{
    static struct ax_buses b; /* static: ASan then sees overruns past the whole state */
    memset(&sb, 0, sizeof sb);
    sb.now = 1000;
    sb.reply = reply;
    sb.reply_len = n;
    sb.chunk_seed = chunk_seed;
    struct ax_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.n_buses = 1;
    cfg.n_encoders = 1;
    cfg.bus[0].baud = 1000000;
    cfg.bus[0].silence_us = 35;
    cfg.bus[0].timeout_us = 200; /* > MAX_REPLY polls at one byte each: all bytes arrive in time */
    cfg.enc[0].bus = 0;
    cfg.enc[0].id = id;
    cfg.enc[0].profile = profile;
    ax_buses_configure(&b, &cfg);
    FZ_CHECK(ax_buses_open(&b, sb.now) == -1);
    ax_buses_start_sweep(&b, sb.now);
    unsigned polls = 0;
    while (!ax_buses_poll(&b, sb.now)) {
        FZ_CHECK(b.bus[0].rx_len <= MB_MAX_REPLY_LEN);
        FZ_CHECK(++polls < 1000u); /* a silent or short reply ends at its timeout */
        sb.now++;
        line_step();
    }
    FZ_CHECK(sb.writes >= 1);
    const struct ax_slot_state *s = &b.slot[0];
    FZ_CHECK(s->attempted && b.by_status[s->last_status] == 1);
    /* the bus reads at most one frame (capped at 32 bytes): classify what it could have seen */
    size_t seen = n < MB_MAX_REPLY_LEN ? n : MB_MAX_REPLY_LEN;
    uint16_t angle = 0;
    uint8_t exc = 0;
    enum ax_status st = mb_classify(reply, seen, id, mb_profile_get(profile), &angle, &exc);
    FZ_CHECK(s->last_status == (uint8_t)st);
    FZ_CHECK(s->has_good == (st == AX_ST_OK));
    if (st == AX_ST_OK) {
        FZ_CHECK(s->angle == angle && s->t_good != 0);
    } else {
        FZ_CHECK(b.faults[0] == 1);
    }
    if (st == AX_ST_EXCEPTION) {
        FZ_CHECK(s->last_exc_code == exc);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 3) {
        return 0;
    }
    uint8_t id = (uint8_t)(MB_ID_MIN + data[0] % MB_ID_MAX);
    uint8_t profile = (uint8_t)(data[1] % AX_PROFILE_COUNT);
    uint8_t how = data[2];
    uint8_t reply[MAX_REPLY];
    size_t n = size - 3 > MAX_REPLY ? MAX_REPLY : size - 3;
    memcpy(reply, data + 3, n);
    if ((how & 0x10u) && n >= 3) {
        size_t want = (reply[1] & 0x80u) ? 5u : 5u + reply[2];
        if (want > MB_MAX_REPLY_LEN) {
            want = MB_MAX_REPLY_LEN;
        }
        if (want <= n) {
            uint16_t c = fz_crc16(reply, want - 2);
            reply[want - 2] = (uint8_t)(c & 0xFFu);
            reply[want - 1] = (uint8_t)(c >> 8);
        }
    }
    const struct mb_profile *p = mb_profile_get(profile);
    FZ_CHECK(p != NULL);
    uint16_t angle = 0xFFFFu;
    uint8_t exc = 0;
    enum ax_status st = mb_classify(reply, n, id, p, &angle, &exc);
    check_classify(reply, n, id, profile, st, angle, exc);
    /* NULL outputs are allowed and must give the same status */
    FZ_CHECK(mb_classify(reply, n, id, p, NULL, NULL) == st);
    run_bus(reply, n, id, profile, how & 0x0Fu);
    return 0;
}

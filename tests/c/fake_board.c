#include "fake_board.h"

#include <string.h>

#include "board.h"
#include "device.h"
#include "modbus.h"

struct fb_state fb;
struct fb_out fb_out;

static uint32_t byte_us(uint32_t baud)
{
    return (10u * 1000000u + baud - 1u) / baud;
}

void fb_reset(uint32_t t0)
{
    memset(&fb, 0, sizeof fb);
    memset(&fb_out, 0, sizeof fb_out);
    fb.now = t0;
    fb.host_space = 4096;
    fb.can_unlimited = true;
    fb.led = -1;
    for (unsigned i = 0; i < AX_MAX_BUSES; i++) {
        fb.bus[i].exists = true;
        fb.bus[i].tx_end = t0; /* the line has been idle since t0 (the clock may be near its wrap) */
    }
}

void fb_add_slaves(uint8_t bus, uint8_t first_id, uint8_t n, uint8_t profile, uint32_t value)
{
    for (unsigned k = 0; k < n; k++) {
        struct fb_slave *s = &fb.bus[bus].slave[first_id + k];
        memset(s, 0, sizeof *s);
        s->present = true;
        s->profile = profile;
        s->value = value + first_id + k;
        s->turnaround_us = 20;
    }
}

/* ---- board.h ---- */
uint32_t board_micros(void)
{
    return fb.now;
}

bool board_bus_open(uint8_t bus, uint32_t baud)
{
    if (bus >= AX_MAX_BUSES || !fb.bus[bus].exists) {
        return false;
    }
    fb.bus[bus].open = true;
    fb.bus[bus].baud = baud;
    fb.bus[bus].rx_count = 0;
    fb.bus[bus].req_len = 0;
    return true;
}

void board_bus_set_driver(uint8_t bus, bool enable)
{
    fb.bus[bus].driver = enable;
}

static void put_crc(uint8_t *f, size_t n)
{
    uint16_t c = mb_crc16(f, n);
    f[n] = (uint8_t)(c & 0xFF);
    f[n + 1] = (uint8_t)(c >> 8);
}

/* The slave's reply to a complete request, scheduled after its turnaround. */
static void answer(struct fb_bus *b)
{
    b->requests++;
    b->last_request_end = b->tx_end;
    if (b->req_len != 8 || mb_crc16(b->req, 6) != (uint16_t)(b->req[6] | b->req[7] << 8)) {
        b->bad_requests++;
        return;
    }
    uint8_t id = b->req[0];
    struct fb_slave *s = &b->slave[id];
    if (!s->present) {
        return;
    }
    s->requests++;
    uint16_t reg = (uint16_t)(b->req[2] << 8 | b->req[3]);
    uint16_t cnt = (uint16_t)(b->req[4] << 8 | b->req[5]);
    uint8_t f[40];
    size_t n;
    bool map_ok = (s->profile == AX_PROFILE_AIREXO && reg == 0x0041 && cnt == 1) ||
                  (s->profile == AX_PROFILE_BRT && reg == 0x0000 && cnt == 2);
    f[0] = id;
    if (b->req[1] != 0x03 || !map_ok || s->behavior == FB_EXCEPTION) {
        f[1] = (uint8_t)(b->req[1] | 0x80);
        f[2] = s->behavior == FB_EXCEPTION ? s->exc_code : 0x02; /* illegal data address */
        n = 3;
    } else {
        f[1] = 0x03;
        f[2] = (uint8_t)(2 * cnt);
        if (cnt == 1) {
            f[3] = (uint8_t)(s->value >> 8);
            f[4] = (uint8_t)s->value;
        } else {
            f[3] = (uint8_t)(s->value >> 24);
            f[4] = (uint8_t)(s->value >> 16);
            f[5] = (uint8_t)(s->value >> 8);
            f[6] = (uint8_t)s->value;
        }
        n = 3u + 2u * cnt;
        if (s->behavior == FB_BAD_FUNCTION) {
            f[1] = 0x04;
        } else if (s->behavior == FB_BAD_COUNT) {
            f[2] = (uint8_t)(f[2] + 2);
            f[n] = 0x12;
            f[n + 1] = 0x34;
            n += 2;
        }
    }
    if (s->behavior == FB_WRONG_ID) {
        f[0] = (uint8_t)(id + 1);
    }
    put_crc(f, n);
    n += 2;
    if (s->behavior == FB_BAD_CRC) {
        f[n - 1] ^= 0x5A;
    }
    if (s->behavior == FB_TRUNCATED && s->truncate_to < n) {
        n = s->truncate_to;
    }
    if (s->behavior == FB_SILENT) {
        n = 0;
    }
    uint32_t t = b->tx_end + s->turnaround_us;
    for (size_t i = 0; i < n && b->rx_count < FB_RX_MAX; i++) {
        t += byte_us(b->baud);
        size_t at = (b->rx_head + b->rx_count) % FB_RX_MAX;
        b->rx[at] = f[i];
        b->rx_at[at] = t;
        b->rx_count++;
    }
}

size_t board_bus_write(uint8_t bus, const uint8_t *data, size_t len)
{
    struct fb_bus *b = &fb.bus[bus];
    if (!b->driver) {
        b->write_without_driver++;
    }
    uint32_t start = (int32_t)(b->tx_end - fb.now) > 0 ? b->tx_end : fb.now;
    if (b->req_len == 0 || (int32_t)(fb.now - b->tx_end) > 0) {
        b->req_len = 0; /* a new request starts after the line went idle */
    }
    for (size_t i = 0; i < len && b->req_len < sizeof b->req; i++) {
        b->req[b->req_len++] = data[i];
    }
    b->tx_end = start + (uint32_t)len * byte_us(b->baud);
    if (b->req_len >= 8) {
        answer(b);
        b->req_len = 0;
    }
    return len;
}

bool board_bus_tx_done(uint8_t bus)
{
    struct fb_bus *b = &fb.bus[bus];
    return !b->tx_stuck && (int32_t)(fb.now - b->tx_end) >= 0;
}

size_t board_bus_read(uint8_t bus, uint8_t *buf, size_t max)
{
    struct fb_bus *b = &fb.bus[bus];
    size_t n = 0;
    while (n < max && b->rx_count > 0 && (int32_t)(fb.now - b->rx_at[b->rx_head]) >= 0) {
        if (b->driver) {
            b->driver_on_at_reply++;
        }
        buf[n++] = b->rx[b->rx_head];
        b->rx_head = (b->rx_head + 1) % FB_RX_MAX;
        b->rx_count--;
    }
    return n;
}

void board_bus_flush_rx(uint8_t bus)
{
    struct fb_bus *b = &fb.bus[bus];
    while (b->rx_count > 0 && (int32_t)(fb.now - b->rx_at[b->rx_head]) >= 0) {
        b->rx_head = (b->rx_head + 1) % FB_RX_MAX;
        b->rx_count--;
    }
}

size_t board_host_tx_space(void)
{
    return fb.host_space;
}

size_t board_host_write(const uint8_t *data, size_t len)
{
    if (len > fb.host_space) {
        fb.partial_writes++;
        len = fb.host_space;
    }
    if (fb.host_out_len + len > sizeof fb.host_out) {
        len = sizeof fb.host_out - fb.host_out_len;
    }
    memcpy(&fb.host_out[fb.host_out_len], data, len);
    fb.host_out_len += len;
    return len;
}

size_t board_host_read(uint8_t *buf, size_t max)
{
    size_t n = fb.host_in_len - fb.host_in_pos;
    if (n > max) {
        n = max;
    }
    memcpy(buf, &fb.host_in[fb.host_in_pos], n);
    fb.host_in_pos += n;
    return n;
}

bool board_can_send(uint16_t id, const uint8_t *data, uint8_t len)
{
    if (!fb.can_unlimited) {
        if (fb.can_free == 0) {
            return false;
        }
        fb.can_free--;
    }
    if (fb.can_count < sizeof fb.can / sizeof fb.can[0]) {
        struct ax_can_frame *f = &fb.can[fb.can_count++];
        f->id = id;
        f->len = len;
        memcpy(f->data, data, len);
    }
    return true;
}

void board_led(enum board_led_pattern pattern)
{
    fb.led = (int)pattern;
    fb.led_changes++;
}

void board_watchdog_kick(void)
{
    fb.kicks++;
}

const char *board_name(void)
{
    return "fake";
}

/* ---- driving ---- */
static uint32_t next_event(void)
{
    uint32_t best = UINT32_MAX;
    for (unsigned i = 0; i < AX_MAX_BUSES; i++) {
        const struct fb_bus *b = &fb.bus[i];
        if (b->rx_count > 0) {
            uint32_t d = b->rx_at[b->rx_head] - fb.now;
            if ((int32_t)d > 0 && d < best) {
                best = d;
            }
        }
        uint32_t d = b->tx_end - fb.now;
        if ((int32_t)d > 0 && d < best) {
            best = d;
        }
    }
    return best;
}

void fb_run_until(uint32_t t_end)
{
    while ((int32_t)(t_end - fb.now) > 0) {
        uint32_t hint = device_poll();
        fb.now += 1u; /* a poll costs 1 us of virtual time, as in the simulator */
        uint32_t ev = next_event();
        uint32_t step = hint < ev ? hint : ev; /* then sleep until the hint or a byte event */
        if (fb.host_in_pos < fb.host_in_len) {
            step = 0; /* host bytes waiting: a port wakes the core on arrival */
        }
        uint32_t left = (int32_t)(t_end - fb.now) > 0 ? t_end - fb.now : 0u;
        fb.now += step < left ? step : left;
    }
}

void fb_run_for(uint32_t us)
{
    fb_run_until(fb.now + us);
}

void fb_send_raw(const uint8_t *bytes, size_t len)
{
    memcpy(&fb.host_in[fb.host_in_len], bytes, len);
    fb.host_in_len += len;
}

void fb_send(uint8_t type, const uint8_t *payload, size_t len)
{
    uint8_t wire[AX_MAX_WIRE];
    size_t n = ax_frame_encode(type, payload, len, wire);
    fb_send_raw(wire, n);
}

void fb_collect(void)
{
    fb_out.count = 0;
    fb_out.bad = 0;
    size_t start = 0;
    for (size_t i = 0; i < fb.host_out_len; i++) {
        if (fb.host_out[i] != 0) {
            continue;
        }
        if (i == start) {
            start = i + 1; /* an empty frame: the resync 0x00 the device puts after a quiet link */
            continue;
        }
        uint8_t body[AX_MAX_BODY];
        struct ax_frame f;
        if (ax_wire_decode(&fb.host_out[start], i - start, body, &f) == AX_FRAME_OK &&
            fb_out.count < sizeof fb_out.frame / sizeof fb_out.frame[0]) {
            struct fb_frame *o = &fb_out.frame[fb_out.count++];
            o->type = f.type;
            o->len = f.len;
            memcpy(o->payload, f.payload, f.len);
        } else {
            fb_out.bad++;
        }
        start = i + 1;
    }
    if (start != fb.host_out_len) {
        fb_out.bad++; /* trailing bytes without a delimiter: a partial frame */
    }
}

struct ax_config fb_default_config(void)
{
    struct ax_config c;
    memset(&c, 0, sizeof c);
    c.n_buses = 2;
    c.n_encoders = 16;
    for (unsigned b = 0; b < 2; b++) {
        c.bus[b] = (struct ax_bus_cfg){115200, 1750, 5000};
    }
    for (unsigned s = 0; s < 16; s++) {
        c.enc[s] = (struct ax_enc_cfg){(uint8_t)(s / 8), (uint8_t)(s % 8 + 1), AX_PROFILE_AIREXO};
    }
    return c;
}

void fb_clear_out(void)
{
    fb.host_out_len = 0;
    fb_out.count = 0;
    fb_out.bad = 0;
}

int fb_find(uint8_t type, int nth)
{
    for (size_t i = 0; i < fb_out.count; i++) {
        if (fb_out.frame[i].type == type && nth-- == 0) {
            return (int)i;
        }
    }
    return -1;
}

int fb_count(uint8_t type)
{
    int n = 0;
    for (size_t i = 0; i < fb_out.count; i++) {
        n += fb_out.frame[i].type == type;
    }
    return n;
}

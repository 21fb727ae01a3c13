#define _POSIX_C_SOURCE 200809L
#include "sim.h"

#include <math.h>
#include <string.h>
#include <time.h>

#include "board.h"
#include "device.h"

struct sim g_sim;
volatile sig_atomic_t g_sim_stop;
static int8_t g_slot_bus[AX_NUM_ENCODERS]; /* world bus of each slot, -1 if none */

#define CAN_MAILBOXES 3u

void sim_default_options(struct sim_options *o)
{
    memset(o, 0, sizeof *o);
    o->n_buses = 2;
    o->baud = DEVICE_DEFAULT_BAUD;
    o->latency_us = 100;
    o->loop_us = 1;
    o->seed = 1;
    o->profile = AX_PROFILE_AIREXO;
}

static uint64_t char_ns_for(uint32_t baud)
{
    return baud ? (10000000000ULL + baud / 2u) / baud : 0;
}

/* ---------------------------------------------------------------- clock */

static uint32_t mcu_us_at(uint64_t ns)
{
    const struct sim_options *o = &g_sim.opt;
    if (o->drift_ppm == 0.0) {
        return (uint32_t)((int64_t)(ns / 1000u) - o->clock_offset_us);
    }
    const double us = ((double)ns / 1000.0 - (double)o->clock_offset_us) * (1.0 + o->drift_ppm * 1e-6);
    return (uint32_t)(int64_t)floor(us);
}

/* World nanoseconds that correspond to `mcu_us` micros before the MCU time at now. */
static uint64_t ns_before_now(uint32_t mcu_delta_us)
{
    const double ns = (double)mcu_delta_us * 1000.0 / (1.0 + g_sim.opt.drift_ppm * 1e-6);
    const uint64_t d = (uint64_t)ns;
    return d < g_sim.now_ns ? g_sim.now_ns - d : 0;
}

uint32_t board_micros(void) { return mcu_us_at(g_sim.now_ns); }

/* ---------------------------------------------------------------- world */

static void world_build(const struct ax_config *cfg)
{
    struct sim *s = &g_sim;
    s->cfg = *cfg;
    for (unsigned b = 0; b < AX_MAX_BUSES; b++) {
        const uint32_t baud = b < cfg->n_buses ? cfg->bus[b].baud : (s->uart[b].baud ? s->uart[b].baud : 115200u);
        encsim_init(&s->bus[b], baud, (uint64_t)s->opt.latency_us * 1000u, &s->motion, &s->faults);
    }
    for (unsigned i = 0; i < AX_NUM_ENCODERS; i++) {
        g_slot_bus[i] = -1;
    }
    for (unsigned i = 0; i < cfg->n_encoders && i < AX_NUM_ENCODERS; i++) {
        const struct ax_enc_cfg *e = &cfg->enc[i];
        if (e->bus < AX_MAX_BUSES && encsim_add_slave(&s->bus[e->bus], e->id, e->profile, (uint8_t)i)) {
            /* The core declares TIMEOUT/TRUNCATED timeout_us (its clock) after the request;
             * its clock is floored to us, so it can be up to 1 us early in world time. */
            const double t_ns = (double)cfg->bus[e->bus].timeout_us * 1000.0 / (1.0 + s->opt.drift_ppm * 1e-6);
            encsim_set_timeout(&s->bus[e->bus], t_ns > 1000.0 ? (uint64_t)t_ns - 1000u : 0u);
            g_slot_bus[i] = (int8_t)e->bus;
        }
    }
}

static bool baud_matches(uint32_t a, uint32_t b)
{
    const double r = (double)a / (double)b;
    return r > 0.98 && r < 1.02; /* a UART tolerates about 2 % */
}

static uint64_t uart_next_tx(const struct sim_uart *u)
{
    return u->tx_count ? u->tx_end[u->tx_head] : UINT64_MAX;
}

/* Plays every line event up to now, in time order, per bus. Board state (driver, fifo)
 * only changes inside device_poll at a fixed time, so it holds for all of them. */
static void world_advance(uint64_t now)
{
    struct sim *s = &g_sim;
    for (unsigned b = 0; b < AX_MAX_BUSES; b++) {
        struct sim_uart *u = &s->uart[b];
        struct encsim_bus *bus = &s->bus[b];
        for (;;) {
            const uint64_t t_tx = uart_next_tx(u);
            const uint64_t t_rx = encsim_next_event(bus);
            const uint64_t t = t_tx < t_rx ? t_tx : t_rx;
            if (t > now) {
                break;
            }
            if (t_tx <= t_rx) {
                const uint8_t byte = u->tx[u->tx_head];
                u->tx_head = (u->tx_head + 1u) % SIM_UART_FIFO;
                u->tx_count--;
                if (!u->driver) {
                    u->tx_no_driver++;
                } else if (!baud_matches(u->baud, bus->baud)) {
                    u->baud_mismatch++;
                } else {
                    encsim_master_byte(bus, byte, t_tx);
                }
                continue;
            }
            uint8_t byte;
            uint64_t t_end;
            if (!encsim_take_reply(bus, t_rx, &byte, &t_end)) {
                continue; /* a short frame completed; its reply (if any) is now scheduled */
            }
            if (!u->open || !baud_matches(u->baud, bus->baud)) {
                u->baud_mismatch++;
            } else if (u->driver) {
                u->rx_while_driving++; /* half duplex: receiver off while driving */
            } else if (u->rx_count >= SIM_RX_FIFO) {
                u->rx_overrun++;
            } else {
                u->rx[(u->rx_head + u->rx_count) % SIM_RX_FIFO] = byte;
                u->rx_count++;
            }
        }
    }
}

static uint64_t world_next_event(void);
void sim_world_advance_now(void) { world_advance(g_sim.now_ns); }
uint64_t sim_world_next_event(void) { return world_next_event(); }

uint64_t sim_world_next_wake(void)
{
    /* Like world_next_event, but a reply counts once, when whole: the core reads a reply's
     * bytes in one go, so waking per byte would only add scheduler latency. */
    if (g_sim.host_rx_count > 0u) {
        return g_sim.now_ns;
    }
    uint64_t t = UINT64_MAX;
    for (unsigned b = 0; b < AX_MAX_BUSES; b++) {
        const uint64_t a = uart_next_tx(&g_sim.uart[b]);
        const uint64_t e = encsim_reply_end(&g_sim.bus[b]);
        t = a < t ? a : t;
        t = e < t ? e : t;
    }
    return t;
}

static uint64_t world_next_event(void)
{
    struct sim *s = &g_sim;
    if (s->host_rx_count > 0u) {
        return s->now_ns; /* host bytes waiting: a port wakes on their arrival */
    }
    uint64_t t = UINT64_MAX;
    for (unsigned b = 0; b < AX_MAX_BUSES; b++) {
        const uint64_t a = uart_next_tx(&s->uart[b]);
        const uint64_t e = encsim_next_event(&s->bus[b]);
        t = a < t ? a : t;
        t = e < t ? e : t;
    }
    for (unsigned m = 0; m < CAN_MAILBOXES; m++) {
        if (s->can_free_at[m] > s->now_ns && s->can_free_at[m] < t) {
            t = s->can_free_at[m];
        }
    }
    return t;
}

/* ---------------------------------------------------------------- board.h: buses */

bool board_bus_open(uint8_t bus, uint32_t baud)
{
    if (bus >= AX_MAX_BUSES || baud == 0u || baud > AX_MAX_BAUD) {
        return false;
    }
    struct sim_uart *u = &g_sim.uart[bus];
    u->open = true;
    u->driver = false;
    u->baud = baud;
    u->char_ns = char_ns_for(baud);
    u->tx_head = u->tx_count = 0;
    u->rx_head = u->rx_count = 0;
    u->tx_last_end = g_sim.now_ns;
    return true;
}

void board_bus_set_driver(uint8_t bus, bool enable)
{
    if (bus < AX_MAX_BUSES) {
        g_sim.uart[bus].driver = enable;
    }
}

size_t board_bus_write(uint8_t bus, const uint8_t *data, size_t len)
{
    if (bus >= AX_MAX_BUSES || !g_sim.uart[bus].open) {
        return 0;
    }
    struct sim_uart *u = &g_sim.uart[bus];
    size_t n = 0;
    while (n < len && u->tx_count < SIM_UART_FIFO) {
        const uint64_t start = u->tx_last_end > g_sim.now_ns ? u->tx_last_end : g_sim.now_ns;
        const unsigned i = (u->tx_head + u->tx_count) % SIM_UART_FIFO;
        u->tx[i] = data[n++];
        u->tx_end[i] = start + u->char_ns;
        u->tx_last_end = u->tx_end[i];
        u->tx_count++;
    }
    return n;
}

bool board_bus_tx_done(uint8_t bus)
{
    return bus < AX_MAX_BUSES && g_sim.uart[bus].tx_count == 0u;
}

size_t board_bus_read(uint8_t bus, uint8_t *buf, size_t max)
{
    if (bus >= AX_MAX_BUSES) {
        return 0;
    }
    struct sim_uart *u = &g_sim.uart[bus];
    size_t n = 0;
    while (n < max && u->rx_count > 0u) {
        buf[n++] = u->rx[u->rx_head];
        u->rx_head = (u->rx_head + 1u) % SIM_RX_FIFO;
        u->rx_count--;
    }
    return n;
}

void board_bus_flush_rx(uint8_t bus)
{
    if (bus < AX_MAX_BUSES) {
        g_sim.uart[bus].rx_head = g_sim.uart[bus].rx_count = 0;
    }
}

/* ---------------------------------------------------------------- host link decode */

static void on_device_frame(const struct ax_frame *f);
static void on_host_frame(const struct ax_frame *f);

static void feed(uint8_t *acc, size_t *len, bool *overflow, const uint8_t *d, size_t n, bool device_side)
{
    for (size_t i = 0; i < n; i++) {
        if (d[i] != 0u) {
            if (*len < AX_MAX_WIRE) {
                acc[(*len)++] = d[i];
            } else {
                *overflow = true;
            }
            continue;
        }
        uint8_t body[AX_MAX_BODY];
        struct ax_frame f;
        if (*len == 0 && !*overflow) {
            continue; /* an empty frame (extra delimiter) is legal and carries nothing */
        }
        if (!*overflow && ax_wire_decode(acc, *len, body, &f) == AX_FRAME_OK) {
            if (device_side) {
                on_device_frame(&f);
            } else {
                on_host_frame(&f);
            }
        } else if (device_side && (*len > 0 || *overflow)) {
            g_sim.st.bad_frames++; /* an empty frame (00 00) is a resync mark, not an error */
        }
        *len = 0;
        *overflow = false;
    }
}

size_t board_host_tx_space(void)
{
    return g_sim.opt.realtime ? SIM_HOST_BUF - g_sim.host_tx_count : SIM_HOST_BUF;
}

static bool link_faults_on(void)
{
    const struct faults *f = &g_sim.faults;
    return f->link_rate[LINK_BIT_ERROR] > 0.0 || f->link_rate[LINK_DROP] > 0.0;
}

/* The host link with link faults: byte by byte, so each frame's hits are known when the sim's
 * own (clean) decoder reaches its delimiter and on_sample() records them. The sim decodes what
 * the core wrote; only the host (capture, pty) gets the faulted bytes. */
static void host_write_faulted(const uint8_t *data, size_t n)
{
    struct sim *s = &g_sim;
    for (size_t i = 0; i < n; i++) {
        uint8_t b = data[i];
        unsigned hit = 0;
        const bool kept = faults_link_byte(&s->faults, &b, &hit);
        const bool delim = data[i] == 0u;
        const bool empty = delim && s->out_len == 0 && !s->out_overflow;
        if (kept) {
            if (s->opt.realtime) {
                s->host_tx[(s->host_tx_head + s->host_tx_count) % SIM_HOST_BUF] = b;
                s->host_tx_count++;
            }
            if (s->capture != NULL && s->capturing) {
                fputc(b, s->capture);
            }
        }
        /* A lost extra delimiter (00 before a frame after silence) harms nothing: the frame
         * before ended with its own; a flipped one joins the next frame, so that one is hit. */
        if (!(empty && hit == (1u << LINK_DROP))) {
            s->link_hit |= hit;
        }
        s->link_taken = false;
        feed(s->out_acc, &s->out_len, &s->out_overflow, &data[i], 1, true);
        if (delim && !empty) {
            if (s->link_hit != 0u && !s->link_taken) {
                s->st.link_other_frames++;
            }
            s->link_hit = 0;
        }
    }
}

size_t board_host_write(const uint8_t *data, size_t len)
{
    struct sim *s = &g_sim;
    size_t n = len;
    if (s->opt.realtime) {
        const size_t space = SIM_HOST_BUF - s->host_tx_count;
        if (n > space) {
            s->st.host_tx_dropped_bytes += n - space;
            n = space;
        }
    }
    if (link_faults_on()) {
        host_write_faulted(data, n);
        return n;
    }
    if (s->opt.realtime) {
        for (size_t i = 0; i < n; i++) {
            s->host_tx[(s->host_tx_head + s->host_tx_count) % SIM_HOST_BUF] = data[i];
            s->host_tx_count++;
        }
    }
    if (s->capture != NULL && s->capturing) {
        fwrite(data, 1, n, s->capture);
    }
    feed(s->out_acc, &s->out_len, &s->out_overflow, data, n, true);
    return n;
}

size_t board_host_read(uint8_t *buf, size_t max)
{
    struct sim *s = &g_sim;
    size_t n = 0;
    while (n < max && s->host_rx_count > 0u) {
        buf[n++] = s->host_rx[s->host_rx_head];
        s->host_rx_head = (s->host_rx_head + 1u) % SIM_HOST_BUF;
        s->host_rx_count--;
    }
    feed(s->in_acc, &s->in_len, &s->in_overflow, buf, n, false);
    return n;
}

static bool host_rx_put(const uint8_t *d, size_t n)
{
    struct sim *s = &g_sim;
    if (n > SIM_HOST_BUF - s->host_rx_count) {
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        s->host_rx[(s->host_rx_head + s->host_rx_count) % SIM_HOST_BUF] = d[i];
        s->host_rx_count++;
    }
    return true;
}

bool sim_host_send(uint8_t type, const uint8_t *payload, size_t len)
{
    uint8_t wire[AX_MAX_WIRE];
    const size_t n = ax_frame_encode(type, payload, len, wire);
    return n > 0 && host_rx_put(wire, n);
}

/* ---------------------------------------------------------------- board.h: CAN, misc */

bool board_can_send(uint16_t id, const uint8_t *data, uint8_t len)
{
    struct sim *s = &g_sim;
    if (len > 8u || id > 0x7FFu) {
        s->st.can_refused++;
        return false;
    }
    for (unsigned m = 0; m < CAN_MAILBOXES; m++) {
        if (s->can_free_at[m] > s->now_ns) {
            continue;
        }
        /* 1 Mbit/s; 47 bits of frame overhead + data, stuffing not modelled (FACTS.md: 111 bits
         * for 8 bytes). Mailboxes go out one after another. */
        const uint64_t start = s->can_line_free > s->now_ns ? s->can_line_free : s->now_ns;
        const uint64_t end = start + (47u + 8u * (uint64_t)len) * 1000u;
        s->can_line_free = end;
        s->can_free_at[m] = end;
        s->st.can_frames++;
        if (s->can_log != NULL) {
            const uint64_t t_us = start / 1000u; /* world time: virtual from 0, real = CLOCK_MONOTONIC */
            fprintf(s->can_log, "(%llu.%06llu) can0 %03X#", (unsigned long long)(t_us / 1000000u),
                    (unsigned long long)(t_us % 1000000u), (unsigned)id);
            for (unsigned i = 0; i < len; i++) {
                fprintf(s->can_log, "%02X", data[i]);
            }
            fputc('\n', s->can_log);
        }
        return true;
    }
    s->st.can_refused++;
    return false;
}

void board_led(enum board_led_pattern pattern) { g_sim.led = (int)pattern; }

void board_watchdog_kick(void)
{
    struct sim *s = &g_sim;
    if (s->st.watchdog_kicks > 0 && s->now_ns - s->last_kick_ns > s->st.max_kick_gap_ns) {
        s->st.max_kick_gap_ns = s->now_ns - s->last_kick_ns;
    }
    s->last_kick_ns = s->now_ns;
    s->st.watchdog_kicks++;
}

const char *board_name(void) { return "hil-sim"; }

/* ---------------------------------------------------------------- device frames */

static void snapshot(uint32_t seq)
{
    struct sim_snapshot *sn = &g_sim.snap[g_sim.snap_n % SIM_SNAPSHOTS];
    sn->seq = seq;
    faults_settled_upto(&g_sim.faults, g_sim.now_ns, sn->injected);
    g_sim.snap_n++;
}

static unsigned circ_diff(uint16_t a, uint16_t b)
{
    const unsigned d = (unsigned)((a - b) & 0x0FFFu);
    return d > 2048u ? 4096u - d : d;
}

static void on_sample(const struct ax_sample *smp)
{
    struct sim *s = &g_sim;
    struct sim_stats *st = &s->st;
    st->samples_total++;
    snapshot(smp->seq);
    /* Per slot, the kinds whose injections settled since the previous sample: with one sample
     * per sweep, exactly those that hit the attempt this sample reports (the snapshot identity). */
    const fault_counts *now_inj = &s->snap[(s->snap_n - 1u) % SIM_SNAPSHOTS].injected;
    unsigned mask[AX_NUM_ENCODERS];
    for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
        mask[k] = 0;
        for (int kind = 0; kind < FAULT_DETECTABLE; kind++) {
            if (kind != FAULT_STUCK && (*now_inj)[kind][k] != s->mask_prev[kind][k]) {
                mask[k] |= 1u << kind;
            }
        }
    }
    memcpy(s->mask_prev, *now_inj, sizeof s->mask_prev);
    if (!st->config_acked || (!s->opt.realtime && st->samples >= s->opt.samples)) {
        return;
    }
    s->link_taken = true;
    for (int lk = 0; lk < LINK_KINDS; lk++) {
        if (s->link_hit & (1u << lk)) {
            st->link_sample_frames[lk]++;
        }
    }
    if (st->samples == 0) {
        st->first_seq = smp->seq;
        st->t_first_ns = s->now_ns;
    } else {
        st->seq_gaps += (uint32_t)(smp->seq - st->last_seq - 1u);
    }
    st->last_seq = smp->seq;
    st->t_last_ns = s->now_ns;
    st->samples++;

    const uint64_t tol = s->opt.realtime ? 5000000u : (uint64_t)s->opt.loop_us * 1000u + 2000u;
    const uint32_t mcu_now = mcu_us_at(s->now_ns);
    int truth[AX_NUM_ENCODERS];
    for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
        const uint8_t status = smp->status[k];
        if (status < AX_ST_COUNT) {
            st->by_status[status][k]++;
        }
        truth[k] = -1;
        if (status == AX_ST_DISABLED || g_slot_bus[k] < 0) {
            continue;
        }
        const uint32_t claimed_mcu = smp->t_us - smp->age_us[k];
        const uint64_t claimed_ns = ns_before_now(mcu_now - claimed_mcu);
        const bool saturated = smp->age_us[k] == AX_AGE_SATURATED;
        const struct encsim_capture *cap = saturated
                                               ? encsim_latest_capture_before(&s->bus[g_slot_bus[k]], k, claimed_ns + tol)
                                               : encsim_find_capture(&s->bus[g_slot_bus[k]], k, claimed_ns);
        uint64_t err = UINT64_MAX;
        if (cap != NULL) {
            err = cap->t_ns > claimed_ns ? cap->t_ns - claimed_ns : claimed_ns - cap->t_ns;
        }
        /* A saturated age only says "65.535 ms or older": take the newest capture that old. */
        const bool matched = cap != NULL && (saturated || err <= tol);
        truth[k] = matched ? cap->truth : motion_counts(&s->motion, k, claimed_ns);
        if (status != AX_ST_OK) {
            const struct encsim_capture *last = encsim_latest_capture_before(&s->bus[g_slot_bus[k]], k, s->now_ns);
            if (last != NULL && last->frozen) {
                mask[k] |= 1u << FAULT_STUCK;
            }
            continue;
        }
        if (matched && cap->frozen) {
            mask[k] |= 1u << FAULT_STUCK;
        }
        st->ok_readings++;
        if (!matched) {
            st->ok_unmatched++;
            continue;
        }
        if (saturated) {
            st->ok_age_saturated++;
        } else if (err > st->max_age_err_ns) {
            st->max_age_err_ns = err;
        }
        if (cap->corrupted) {
            st->ok_corrupted++;
        }
        if (circ_diff((uint16_t)(smp->angle[k] >> 4), cap->truth) > 1u) {
            if (cap->frozen) {
                st->ok_stuck++;
            } else {
                st->ok_mismatch++;
            }
        }
    }
    if (s->truth != NULL) {
        fprintf(s->truth, "%lu,%lu", (unsigned long)smp->seq, (unsigned long)smp->t_us);
        for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
            fprintf(s->truth, ",%d", truth[k]);
        }
        for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
            fprintf(s->truth, ",%u", mask[k]);
        }
        fprintf(s->truth, ",%u\n", s->link_hit);
    }
    if (!s->opt.realtime && st->samples >= s->opt.samples) {
        s->capturing = false; /* the capture ends with the last counted sample */
    }
}

static void pending_pop(bool accepted)
{
    struct sim *s = &g_sim;
    if (s->pending_n == 0) {
        return;
    }
    const bool internal = s->pending_internal[0];
    struct ax_config cfg;
    struct ax_cfg_error cerr;
    if (accepted && internal) {
        s->st.config_acked = true;
        s->faults.enabled = true; /* inject from now on: set-up traffic stays clean */
    } else if (accepted && ax_config_parse(s->pending_cfg[0], s->pending_len[0], &cfg, &cerr)) {
        world_build(&cfg); /* follow the host's new layout */
    } else if (!accepted && internal) {
        s->st.config_refused = true;
    }
    for (unsigned i = 1; i < s->pending_n; i++) {
        memcpy(s->pending_cfg[i - 1], s->pending_cfg[i], AX_CFG_MAX_LEN);
        s->pending_len[i - 1] = s->pending_len[i];
        s->pending_internal[i - 1] = s->pending_internal[i];
    }
    s->pending_n--;
}

static bool g_next_cfg_internal;

static void on_host_frame(const struct ax_frame *f)
{
    struct sim *s = &g_sim;
    if (f->type != AX_CMD_SET_CONFIG) {
        return;
    }
    if (s->pending_n == 4u) {
        pending_pop(false); /* more than four unanswered: forget the oldest */
    }
    const size_t n = f->len < AX_CFG_MAX_LEN ? f->len : AX_CFG_MAX_LEN;
    memcpy(s->pending_cfg[s->pending_n], f->payload, n);
    s->pending_len[s->pending_n] = n;
    s->pending_internal[s->pending_n] = g_next_cfg_internal;
    g_next_cfg_internal = false;
    s->pending_n++;
}

static void on_device_frame(const struct ax_frame *f)
{
    struct sim *s = &g_sim;
    s->st.frames[f->type]++;
    switch (f->type) {
    case AX_MSG_SAMPLE: {
        struct ax_sample smp;
        if (ax_sample_decode(f->payload, f->len, &smp)) {
            on_sample(&smp);
        } else {
            s->st.bad_frames++;
        }
        break;
    }
    case AX_MSG_ACK:
        if (f->len >= 1u && f->payload[0] == AX_CMD_SET_CONFIG) {
            pending_pop(true);
        }
        break;
    case AX_MSG_ERROR: {
        struct ax_error e;
        if (ax_error_decode(f->payload, f->len, &e)) {
            s->st.errors++;
            s->st.last_error = e;
            if (e.code == AX_ERR_CONFIG || (e.code == AX_ERR_BAD_COMMAND && e.detail == AX_CMD_SET_CONFIG)) {
                if (s->pending_n > 0 && s->pending_internal[0]) {
                    snprintf(s->st.refusal, sizeof s->st.refusal, "%s", e.text);
                }
                pending_pop(false);
            }
        }
        break;
    }
    case AX_MSG_HEALTH:
        s->st.have_health = ax_health_decode(f->payload, f->len, &s->st.health);
        break;
    default: break;
    }
    if (s->on_frame != NULL) {
        s->on_frame(s->on_frame_ctx, f);
    }
}

/* ---------------------------------------------------------------- setup */

static uint32_t reply_us(uint32_t baud, uint8_t profile)
{
    return (uint32_t)((profile == AX_PROFILE_BRT ? 9u : 7u) * char_ns_for(baud) / 1000u + 1u);
}

bool sim_setup(const struct sim_options *o, char *err, size_t err_len)
{
    struct sim *s = &g_sim;
    memset(s, 0, sizeof *s);
    s->opt = *o;
    s->led = -1;
    if (o->n_buses == 0 || o->n_buses > AX_MAX_BUSES || AX_NUM_ENCODERS % o->n_buses != 0) {
        snprintf(err, err_len, "--buses: %u does not split the 16 encoders evenly; use 1, 2 or 4", o->n_buses);
        return false;
    }
    if (!faults_parse(&s->faults, o->faults, o->seed, err, err_len)) {
        return false;
    }
    motion_init(&s->motion, o->seed);

    struct ax_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.n_buses = (uint8_t)o->n_buses;
    cfg.n_encoders = AX_NUM_ENCODERS;
    cfg.rate_hz = (uint16_t)o->rate_hz;
    cfg.flags = o->can_log ? AX_CFG_FLAG_CAN : 0u;
    const unsigned per_bus = AX_NUM_ENCODERS / o->n_buses;
    for (unsigned b = 0; b < o->n_buses; b++) {
        uint32_t silence = o->silence_us;
        if (silence == 0) {
            const uint32_t min = ax_min_silence_us(o->baud);
            silence = min > DEVICE_DEFAULT_SILENCE_US ? min : DEVICE_DEFAULT_SILENCE_US;
        }
        uint32_t timeout = o->timeout_us;
        if (timeout == 0) {
            timeout = reply_us(o->baud, o->profile) + o->latency_us + 1000u;
            timeout = timeout > DEVICE_DEFAULT_TIMEOUT_US ? timeout : DEVICE_DEFAULT_TIMEOUT_US;
        }
        if (silence > 65535u || timeout > 65535u) {
            snprintf(err, err_len, "--silence-us/--timeout-us: %u/%u us does not fit the 16-bit field; use <= 65535",
                     silence, timeout);
            return false;
        }
        cfg.bus[b].baud = o->baud;
        cfg.bus[b].silence_us = (uint16_t)silence;
        cfg.bus[b].timeout_us = (uint16_t)timeout;
    }
    for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
        cfg.enc[k].bus = (uint8_t)(k / per_bus);
        cfg.enc[k].id = (uint8_t)(k % per_bus + 1u);
        cfg.enc[k].profile = o->profile;
    }
    world_build(&cfg);
    if (o->capture != NULL && (s->capture = fopen(o->capture, "wb")) == NULL) {
        snprintf(err, err_len, "--capture: cannot create '%s'", o->capture);
        return false;
    }
    if (o->can_log != NULL && (s->can_log = fopen(o->can_log, "w")) == NULL) {
        snprintf(err, err_len, "--can-log: cannot create '%s'", o->can_log);
        return false;
    }
    if (o->truth != NULL) {
        if ((s->truth = fopen(o->truth, "w")) == NULL) {
            snprintf(err, err_len, "--truth: cannot create '%s'", o->truth);
            return false;
        }
        fputs("seq,t_us", s->truth);
        for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
            fprintf(s->truth, ",truth%u", k);
        }
        for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
            fprintf(s->truth, ",mask%u", k);
        }
        fputs(",link\n", s->truth);
    }
    s->capturing = true;
    device_init();
    uint8_t block[AX_CFG_MAX_LEN];
    const size_t n = ax_config_encode(&cfg, block);
    g_next_cfg_internal = true;
    if (!sim_host_send(AX_CMD_SET_CONFIG, block, n)) {
        snprintf(err, err_len, "internal: configuration frame does not fit the host link");
        return false;
    }
    return true;
}

/* ---------------------------------------------------------------- virtual time */

uint64_t sim_next_pass(uint32_t hint, uint64_t next_event_ns)
{
    const struct sim *s = &g_sim;
    const uint64_t loop = (uint64_t)s->opt.loop_us * 1000u;
    uint64_t next = s->now_ns + loop;
    if (hint > 0u) {
        /* Idle: skip to the core's own deadline or the next line event, whichever is first,
         * rounded up to the main loop's grid: a pass that notices an event starts a whole
         * number of passes after the previous one, as on the MCU (reaction lag < loop). */
        const uint64_t cand = s->now_ns + (uint64_t)hint * 1000u;
        const uint64_t target = cand < next_event_ns ? cand : next_event_ns;
        if (target > next) {
            next = s->now_ns + (target - s->now_ns + loop - 1u) / loop * loop;
        }
    }
    return next;
}

void sim_virtual_step(void)
{
    struct sim *s = &g_sim;
    world_advance(s->now_ns);
    const uint32_t hint = device_poll();
    s->st.polls++;
    s->now_ns = sim_next_pass(hint, world_next_event());
}

int sim_run_virtual(char *err, size_t err_len)
{
    struct sim *s = &g_sim;
    const uint64_t limit_ns = s->opt.seconds > 0.0 ? (uint64_t)(s->opt.seconds * 1e9) : UINT64_MAX;
    /* A core that stops streaming would keep the loop going forever: give up after 10 s
     * (or 100 bound sweeps, if longer) of virtual time without a counted sample. */
    const double bound = sim_bound_hz();
    const double stall_s = bound > 0.0 && 100.0 / bound > 10.0 ? 100.0 / bound : 10.0;
    const uint64_t stall_ns = (uint64_t)(stall_s * 1e9);
    uint64_t seen = s->st.samples;
    uint64_t progress_ns = s->now_ns;
    while (s->st.samples < s->opt.samples && !g_sim_stop) {
        if (s->st.config_refused) {
            snprintf(err, err_len, "the firmware refused the configuration: %s", s->st.refusal);
            return 2;
        }
        if (s->now_ns > limit_ns) {
            snprintf(err, err_len, "--seconds: virtual time limit %.3f s reached after %llu of %llu samples",
                     s->opt.seconds, (unsigned long long)s->st.samples, (unsigned long long)s->opt.samples);
            return 1;
        }
        if (s->st.samples != seen) {
            seen = s->st.samples;
            progress_ns = s->now_ns;
        } else if (s->now_ns - progress_ns > stall_ns) {
            snprintf(err, err_len, "no sample for %.1f s of virtual time after %llu of %llu samples: the core stopped"
                     " streaming", stall_s, (unsigned long long)s->st.samples, (unsigned long long)s->opt.samples);
            return 1;
        }
        sim_virtual_step();
    }
    return 0;
}

/* ---------------------------------------------------------------- sweep bound */

double sim_bus_period_s(unsigned b)
{
    const struct sim *s = &g_sim;
    if (b >= s->cfg.n_buses) {
        return 0.0;
    }
    double t = 0.0;
    for (unsigned k = 0; k < s->cfg.n_encoders; k++) {
        if (s->cfg.enc[k].bus != b) {
            continue;
        }
        t += (double)encsim_txn_ns(s->cfg.bus[b].baud, s->cfg.enc[k].profile) * 1e-9;
        t += (double)s->opt.latency_us * 1e-6 + (double)s->cfg.bus[b].silence_us * 1e-6;
    }
    return t;
}

double sim_bound_hz(void)
{
    double worst = 0.0;
    for (unsigned b = 0; b < g_sim.cfg.n_buses; b++) {
        const double t = sim_bus_period_s(b);
        worst = t > worst ? t : worst;
    }
    return worst > 0.0 ? 1.0 / worst : 0.0;
}

double sim_sweep_hz(void)
{
    const struct sim_stats *st = &g_sim.st;
    if (st->samples < 2 || st->t_last_ns <= st->t_first_ns) {
        return 0.0;
    }
    /* One sample per sweep (rate 0): seq counts sweeps, gaps included. */
    const double sweeps = (double)(uint32_t)(st->last_seq - st->first_seq);
    return sweeps / ((double)(st->t_last_ns - st->t_first_ns) * 1e-9);
}

/* ---------------------------------------------------------------- reports */

static void json_link(FILE *out)
{
    const struct sim *s = &g_sim;
    fprintf(out, "{\"stuck_s\": %.6f", (double)s->faults.stuck_ns * 1e-9);
    for (int k = 0; k < LINK_KINDS; k++) {
        fprintf(out, ", \"%s\": {\"rate\": %.6g, \"sample_frames\": %llu, \"%s\": %llu}", link_fault_name(k),
                s->faults.link_rate[k], (unsigned long long)s->st.link_sample_frames[k],
                k == LINK_DROP ? "bytes" : "bits", (unsigned long long)s->faults.link_events[k]);
    }
    fprintf(out, ", \"other_frames\": %llu}", (unsigned long long)s->st.link_other_frames);
}

static void json_counts(FILE *out, const fault_counts c)
{
    fputc('{', out);
    for (int k = 0; k < FAULT_COUNTERS; k++) {
        fprintf(out, "%s\"%s\": [", k ? ", " : "", fault_name(k));
        for (unsigned i = 0; i < AX_NUM_ENCODERS; i++) {
            fprintf(out, "%s%lu", i ? ", " : "", (unsigned long)c[k][i]);
        }
        fputc(']', out);
    }
    fputc('}', out);
}

void sim_write_json(FILE *out)
{
    const struct sim *s = &g_sim;
    const struct sim_stats *st = &s->st;
    const double bound = sim_bound_hz();
    const double hz = sim_sweep_hz();
    fprintf(out, "{\"samples\": %llu, \"sweeps\": %llu, \"virtual_s\": %.6f, \"sweep_hz\": %.4f, \"bound_hz\": %.4f, "
                 "\"sweep_ratio\": %.5f,\n",
            (unsigned long long)st->samples,
            (unsigned long long)(st->samples ? (uint32_t)(st->last_seq - st->first_seq) + 1u : 0u),
            (double)s->now_ns * 1e-9, hz, bound, bound > 0.0 ? hz / bound : 0.0);
    fprintf(out, " \"loop_us\": %u, \"latency_us\": %u, \"seed\": %llu,\n", s->opt.loop_us, s->opt.latency_us,
            (unsigned long long)s->opt.seed);
    fputs(" \"buses\": [", out);
    for (unsigned b = 0; b < s->cfg.n_buses; b++) {
        const struct sim_uart *u = &s->uart[b];
        const struct encsim_stats *e = &s->bus[b].stats;
        const double per = sim_bus_period_s(b);
        fprintf(out,
                "%s{\"bus\": %u, \"encoders\": %u, \"baud\": %lu, \"silence_us\": %u, \"timeout_us\": %u, "
                "\"txn_wire_us\": %.3f, \"period_us\": %.3f, \"bound_hz\": %.4f, \"requests\": %lu, "
                "\"bad_requests\": %lu, \"unknown_id\": %lu, \"replies\": %lu, \"collisions\": %lu, "
                "\"short_silence\": %lu, \"rx_overrun\": %lu, \"rx_while_driving\": %lu, \"tx_no_driver\": %lu, "
                "\"baud_mismatch\": %lu}",
                b ? ",\n   " : "", b, s->bus[b].n_slaves, (unsigned long)s->cfg.bus[b].baud, s->cfg.bus[b].silence_us,
                s->cfg.bus[b].timeout_us, (double)encsim_txn_ns(s->cfg.bus[b].baud, s->opt.profile) * 1e-3,
                per * 1e6, per > 0.0 ? 1.0 / per : 0.0, (unsigned long)e->requests, (unsigned long)e->bad_requests,
                (unsigned long)e->unknown_id, (unsigned long)e->replies, (unsigned long)e->collisions,
                (unsigned long)e->short_silence, (unsigned long)u->rx_overrun, (unsigned long)u->rx_while_driving,
                (unsigned long)u->tx_no_driver, (unsigned long)u->baud_mismatch);
    }
    fputs("],\n \"injected\": ", out);
    json_counts(out, s->faults.injected);
    fputs(",\n \"link\": ", out);
    json_link(out);
    fputs(",\n \"detected\": {", out);
    for (unsigned k = 0; k < AX_ST_COUNT; k++) {
        const char *name = ax_status_name((uint8_t)k);
        fprintf(out, "%s\"%s\": [", k ? ", " : "", name ? name : "?");
        for (unsigned i = 0; i < AX_NUM_ENCODERS; i++) {
            fprintf(out, "%s%llu", i ? ", " : "", (unsigned long long)st->by_status[k][i]);
        }
        fputc(']', out);
    }
    fprintf(out,
            "},\n \"ok_readings\": %llu, \"ok_mismatch\": %llu, \"ok_unmatched\": %llu, \"ok_stuck\": %llu, "
            "\"ok_corrupted\": %llu, \"ok_age_saturated\": %llu, \"max_age_err_us\": %.3f, \"seq_gaps\": %llu, \"bad_frames\": %llu, "
            "\"errors\": %llu, \"can_frames\": %llu, \"can_refused\": %llu, \"polls\": %llu, "
            "\"max_watchdog_gap_us\": %.1f}\n",
            (unsigned long long)st->ok_readings, (unsigned long long)st->ok_mismatch,
            (unsigned long long)st->ok_unmatched, (unsigned long long)st->ok_stuck,
            (unsigned long long)st->ok_corrupted, (unsigned long long)st->ok_age_saturated,
            (double)st->max_age_err_ns * 1e-3,
            (unsigned long long)st->seq_gaps, (unsigned long long)st->bad_frames, (unsigned long long)st->errors,
            (unsigned long long)st->can_frames, (unsigned long long)st->can_refused, (unsigned long long)st->polls,
            (double)st->max_kick_gap_ns * 1e-3);
}

bool sim_write_report(const char *path)
{
    const struct sim *s = &g_sim;
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        return false;
    }
    fprintf(f, "{\"samples\": %llu, \"injected\": ", (unsigned long long)s->st.samples_total);
    json_counts(f, s->faults.injected);
    fputs(",\n \"link\": ", f);
    json_link(f);
    fputs(",\n \"snapshots\": [", f);
    const uint64_t n = s->snap_n < SIM_SNAPSHOTS ? s->snap_n : SIM_SNAPSHOTS;
    for (uint64_t i = 0; i < n; i++) {
        const struct sim_snapshot *sn = &s->snap[(s->snap_n - n + i) % SIM_SNAPSHOTS];
        fprintf(f, "%s{\"seq\": %lu, \"injected\": ", i ? ",\n  " : "\n  ", (unsigned long)sn->seq);
        json_counts(f, sn->injected);
        fputc('}', f);
    }
    fputs("]}\n", f);
    return fclose(f) == 0;
}

void sim_close_files(void)
{
    struct sim *s = &g_sim;
    if (s->capture) {
        fclose(s->capture);
        s->capture = NULL;
    }
    if (s->can_log) {
        fclose(s->can_log);
        s->can_log = NULL;
    }
    if (s->truth) {
        fclose(s->truth);
        s->truth = NULL;
    }
}

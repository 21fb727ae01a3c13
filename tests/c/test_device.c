/*
 * The core driven through the fake board the way a port drives it: boot, sweeps over
 * scripted slaves, every fault as the host sees it, stale reporting, commands, time sync,
 * a full host link, CAN, configuration refusals.
 */
#include "check.h"
#include "board.h"
#include "device.h"
#include "fake_board.h"
#include "protocol.h"

#define T0 1000u
#define RETRY_SLACK_US 150u /* device.c retries a full link every 100 us */

/* 4 buses at 1 Mbaud with the shortest legal gap, 4 encoders each (ids >= 10). */
static struct ax_config fast_cfg(uint8_t n_buses)
{
    struct ax_config c;
    memset(&c, 0, sizeof c);
    c.n_buses = n_buses;
    c.n_encoders = (uint8_t)(4 * n_buses);
    for (unsigned b = 0; b < n_buses; b++) {
        c.bus[b] = (struct ax_bus_cfg){1000000, 35, 400};
    }
    for (unsigned s = 0; s < c.n_encoders; s++) {
        c.enc[s] = (struct ax_enc_cfg){(uint8_t)(s % n_buses), (uint8_t)(240 + s / n_buses), AX_PROFILE_AIREXO};
    }
    return c;
}

static void boot(void)
{
    fb_reset(T0);
    fb_add_slaves(0, 1, 8, AX_PROFILE_AIREXO, 100);
    fb_add_slaves(1, 1, 8, AX_PROFILE_AIREXO, 200);
    device_init();
}

static bool sample_at(int idx, struct ax_sample *s)
{
    return idx >= 0 && ax_sample_decode(fb_out.frame[idx].payload, fb_out.frame[idx].len, s);
}

static bool last_sample(struct ax_sample *s)
{
    fb_collect();
    int n = fb_count(AX_MSG_SAMPLE);
    return n > 0 && sample_at(fb_find(AX_MSG_SAMPLE, n - 1), s);
}

static void send_config(const struct ax_config *c)
{
    uint8_t p[AX_CFG_MAX_LEN];
    fb_send(AX_CMD_SET_CONFIG, p, ax_config_encode(c, p));
}

static bool get_health(struct ax_health *h, uint32_t *ctrl_dropped)
{
    fb_clear_out();
    fb_send(AX_CMD_GET_HEALTH, NULL, 0);
    fb_run_for(50);
    fb_collect();
    int i = fb_find(AX_MSG_HEALTH, 0);
    if (i < 0 || !ax_health_decode(fb_out.frame[i].payload, fb_out.frame[i].len, h)) {
        return false;
    }
    if (ctrl_dropped) {
        *ctrl_dropped = h->ctrl_dropped;
    }
    return true;
}

static int last_error(struct ax_error *e)
{
    fb_collect();
    int n = fb_count(AX_MSG_ERROR);
    if (n == 0) {
        return 0;
    }
    int i = fb_find(AX_MSG_ERROR, n - 1);
    CHECK(ax_error_decode(fb_out.frame[i].payload, fb_out.frame[i].len, e));
    return n;
}

static void test_boot_and_stream(void)
{
    boot();
    fb_collect();
    /* power-up: a 0x00 first (a host that just opened the port syncs on it, so DEVICE_INFO is
     * not lost), then DEVICE_INFO, streaming flag set, default configuration */
    CHECK(fb.host_out_len > 0 && fb.host_out[0] == 0x00);
    CHECK(fb_out.count >= 1);
    CHECK_EQ(fb_out.frame[0].type, AX_MSG_DEVICE_INFO);
    struct ax_device_info di;
    CHECK(ax_info_decode(fb_out.frame[0].payload, fb_out.frame[0].len, &di));
    CHECK_EQ(di.flags & AX_INFO_FLAG_STREAMING, AX_INFO_FLAG_STREAMING);
    CHECK_EQ(di.proto_version, AX_PROTO_VERSION);
    CHECK_STR(di.board, "fake");
    CHECK_EQ(di.config.n_buses, 2);
    CHECK_EQ(di.config.n_encoders, 16);
    CHECK_EQ(di.config.bus[0].silence_us, DEVICE_DEFAULT_SILENCE_US);
    CHECK(memcmp(&di.config.enc[15], &(struct ax_enc_cfg){1, 8, AX_PROFILE_AIREXO}, 3) == 0);
    CHECK_EQ(device_config()->bus[1].timeout_us, DEVICE_DEFAULT_TIMEOUT_US);

    fb_run_for(500000);
    fb_collect();
    CHECK_EQ(fb_out.bad, 0);
    int n = fb_count(AX_MSG_SAMPLE);
    /* one transaction at 115200: gap 1750 + 8 + 7 bytes (87 us each) + 20 turnaround = 3075 us;
     * both arms in parallel -> 8 transactions per sweep -> about 40 samples per 0.5 s */
    CHECK(n >= 18 && n <= 22);
    struct ax_sample prev, s;
    CHECK(sample_at(fb_find(AX_MSG_SAMPLE, 0), &prev));
    for (int k = 1; k < n; k++) {
        CHECK(sample_at(fb_find(AX_MSG_SAMPLE, k), &s));
        CHECK_EQ(s.seq, prev.seq + 1);
        uint32_t dt = s.t_us - prev.t_us;
        CHECK(dt >= 8 * 3075 - 10 && dt <= 8 * 3075 + 80); /* buses in parallel, little overhead */
        prev = s;
    }
    for (unsigned i = 0; i < 16; i++) {
        CHECK_EQ(s.status[i], AX_ST_OK);
        uint32_t value = (i < 8 ? 100u : 200u) + i % 8 + 1;
        CHECK_EQ(s.angle[i], (value & 0x0FFFu) << 4);
        /* capture = end of request; the first slot of a sweep was read longest ago */
        CHECK(s.age_us[i] > 0 && s.age_us[i] < 8 * 3075);
    }
    CHECK(s.age_us[0] > s.age_us[7]);
    CHECK_EQ(fb.led, BOARD_LED_STREAMING);
    CHECK(fb.kicks > 100);
    for (unsigned b = 0; b < 2; b++) {
        CHECK_EQ(fb.bus[b].bad_requests, 0);
        CHECK_EQ(fb.bus[b].write_without_driver, 0);
        CHECK_EQ(fb.bus[b].driver_on_at_reply, 0);
    }
    CHECK_EQ(fb.bus[2].requests, 0); /* unconfigured buses stay quiet */
}

static void test_fault_classes(void)
{
    boot();
    struct fb_slave *s0 = fb.bus[0].slave;
    s0[1].behavior = FB_SILENT;
    s0[2].behavior = FB_BAD_CRC;
    s0[3].behavior = FB_WRONG_ID;
    s0[4].behavior = FB_EXCEPTION;
    s0[4].exc_code = 4;
    s0[5].behavior = FB_BAD_FUNCTION;
    s0[6].behavior = FB_BAD_COUNT;
    s0[7].behavior = FB_TRUNCATED;
    s0[7].truncate_to = 4;
    fb.bus[1].slave[8].present = false; /* slot 15: nobody there */
    fb_run_for(300000);
    struct ax_sample s;
    CHECK(last_sample(&s));
    const uint8_t want[16] = {AX_ST_TIMEOUT, AX_ST_BAD_CRC, AX_ST_WRONG_ID, AX_ST_EXCEPTION, AX_ST_BAD_REPLY,
                              AX_ST_BAD_REPLY, AX_ST_TRUNCATED, AX_ST_OK, AX_ST_OK, AX_ST_OK, AX_ST_OK, AX_ST_OK,
                              AX_ST_OK, AX_ST_OK, AX_ST_OK, AX_ST_TIMEOUT};
    for (unsigned i = 0; i < 16; i++) {
        CHECK_EQ(s.status[i], want[i]);
        if (want[i] != AX_ST_OK) {
            /* never read good: no angle, and the age says so */
            CHECK_EQ(s.angle[i], 0);
            CHECK_EQ(s.age_us[i], AX_AGE_SATURATED);
        }
    }
    CHECK_EQ(fb.led, BOARD_LED_ENCODER_FAULT);
    struct ax_health h;
    CHECK(get_health(&h, NULL));
    CHECK(h.sweeps >= 5);
    CHECK(h.faults[0] >= 5 && h.faults[6] >= 5 && h.faults[15] >= 5);
    CHECK_EQ(h.faults[7], 0);
    CHECK(h.by_status[AX_ST_BAD_REPLY] >= 10); /* two slots */
    CHECK_EQ(h.by_status[AX_ST_TIMEOUT], h.faults[0] + h.faults[15]);
    /* every finished attempt is counted once: 16 per complete sweep, plus the current one's */
    uint32_t attempts = 0;
    for (unsigned st = AX_ST_OK; st <= AX_ST_TRUNCATED; st++) {
        attempts += st == AX_ST_STALE ? 0 : h.by_status[st];
    }
    CHECK(attempts >= 16u * h.sweeps && attempts < 16u * (h.sweeps + 1));

    /* recovery, then a fault again: the last good angle stays, flagged, and ages */
    s0[1].behavior = FB_OK;
    fb_run_for(60000);
    CHECK(last_sample(&s));
    CHECK_EQ(s.status[0], AX_ST_OK);
    CHECK_EQ(s.angle[0], 101 << 4);
    uint32_t good_capture = s.t_us - s.age_us[0];
    s0[1].behavior = FB_SILENT;
    s0[1].value = 999; /* would be a new angle if it were read */
    fb_clear_out();
    fb_run_for(150000);
    fb_collect();
    int n = fb_count(AX_MSG_SAMPLE);
    int timeouts = 0;
    struct ax_sample q;
    for (int k = 0; k < n; k++) {
        CHECK(sample_at(fb_find(AX_MSG_SAMPLE, k), &q));
        if (q.status[0] == AX_ST_OK) {
            /* a reply already on its way when the slave went quiet: still a fresh capture */
            CHECK(timeouts == 0);
            good_capture = q.t_us - q.age_us[0];
            continue;
        }
        CHECK_EQ(q.status[0], AX_ST_TIMEOUT);
        CHECK_EQ(q.angle[0], 101 << 4); /* the last good value, flagged, never the new one */
        if (q.age_us[0] != AX_AGE_SATURATED) {
            CHECK_EQ(q.t_us - q.age_us[0], good_capture); /* its true age */
        } else {
            CHECK(q.t_us - good_capture >= AX_AGE_SATURATED);
        }
        timeouts++;
    }
    CHECK(timeouts >= 3);
    CHECK_EQ(q.age_us[0], AX_AGE_SATURATED); /* 150 ms later */
}

static void test_timeouts_no_reply(void)
{
    fb_reset(T0); /* no slaves at all */
    device_init();
    fb_run_for(400000);
    fb_collect();
    int n = fb_count(AX_MSG_SAMPLE);
    /* each read: gap 1750 + request 696 + timeout 5000 -> 8 reads = 59.6 ms per sweep */
    CHECK(n >= 5 && n <= 7);
    struct ax_sample s, p;
    CHECK(sample_at(fb_find(AX_MSG_SAMPLE, n - 1), &s));
    CHECK(sample_at(fb_find(AX_MSG_SAMPLE, n - 2), &p));
    CHECK(s.t_us - p.t_us >= 8 * (1750 + 696 + 5000));
    CHECK(s.t_us - p.t_us <= 8 * (1750 + 696 + 5000) + 100);
    for (unsigned i = 0; i < 16; i++) {
        CHECK_EQ(s.status[i], AX_ST_TIMEOUT);
    }
    CHECK_EQ(fb.bus[0].requests, fb.bus[1].requests);
}

static void test_stale_when_rate_exceeds_sweeps(void)
{
    boot();
    uint8_t p[2];
    ax_put_u16(p, 500); /* sweeps run at ~40 Hz */
    fb_send(AX_CMD_SET_RATE, p, 2);
    fb_run_for(1000);
    fb_clear_out();
    fb_run_for(1000000);
    fb_collect();
    int n = fb_count(AX_MSG_SAMPLE);
    CHECK(n >= 498 && n <= 501);
    uint32_t last_capture[16] = {0};
    bool have[16] = {false};
    int ok[16] = {0}, stale[16] = {0};
    for (int k = 0; k < n; k++) {
        struct ax_sample s;
        CHECK(sample_at(fb_find(AX_MSG_SAMPLE, k), &s));
        for (unsigned i = 0; i < 16; i++) {
            uint32_t capture = s.t_us - s.age_us[i];
            if (s.status[i] == AX_ST_OK) {
                /* OK only for a capture not reported before */
                CHECK(!have[i] || capture != last_capture[i]);
                last_capture[i] = capture;
                have[i] = true;
                ok[i]++;
            } else {
                CHECK_EQ(s.status[i], AX_ST_STALE);
                /* a stale slot carries the last good angle's true age */
                CHECK(!have[i] || capture == last_capture[i]);
                stale[i]++;
            }
        }
    }
    for (unsigned i = 0; i < 16; i++) {
        CHECK(ok[i] >= 38 && ok[i] <= 42); /* once per sweep */
        CHECK_EQ(ok[i] + stale[i], n);
    }
    struct ax_health h;
    CHECK(get_health(&h, NULL));
    CHECK(h.by_status[AX_ST_STALE] > 7000);
}

static void test_brt_and_high_ids(void)
{
    boot();
    struct ax_config c = fast_cfg(4);
    for (unsigned s = 0; s < 16; s++) {
        c.enc[s].id = (uint8_t)(s < 8 ? 240 + s : 2 + s); /* 240..247 and 10..17 */
        c.enc[s].profile = (uint8_t)(s % 2 ? AX_PROFILE_BRT : AX_PROFILE_AIREXO);
        struct fb_slave *sl = &fb.bus[c.enc[s].bus].slave[c.enc[s].id];
        memset(sl, 0, sizeof *sl);
        sl->present = true;
        sl->profile = c.enc[s].profile;
        sl->value = s % 2 ? 0x00030000u + 0x100u * s + 7u : 0x0F00u + s; /* BRT: 3 turns + s*256 + 7 */
    }
    send_config(&c);
    fb_run_for(100);
    struct ax_error e;
    CHECK_EQ(last_error(&e), 0);
    CHECK(fb_find(AX_MSG_ACK, 0) >= 0);
    CHECK_EQ(fb_out.frame[fb_find(AX_MSG_ACK, 0)].payload[0], AX_CMD_SET_CONFIG);
    CHECK_EQ(device_config()->n_buses, 4);
    fb_run_for(20000);
    struct ax_sample s;
    CHECK(last_sample(&s));
    for (unsigned i = 0; i < 16; i++) {
        CHECK_EQ(s.status[i], AX_ST_OK);
        uint32_t count = i % 2 ? (0x100u * i + 7u) % 4096u : (0x0F00u + i) & 0x0FFFu;
        CHECK_EQ(s.angle[i], count << 4);
    }
    for (unsigned b = 0; b < 4; b++) {
        CHECK_EQ(fb.bus[b].bad_requests, 0);
        CHECK(fb.bus[b].requests > 0);
    }
}

/* Buses run in parallel: 4 buses with 4 slots each sweep as fast as 1 bus with 4 slots. */
static void test_buses_parallel(void)
{
    uint32_t period[2];
    for (int k = 0; k < 2; k++) {
        uint8_t nb = k == 0 ? 1 : 4;
        boot();
        struct ax_config c = fast_cfg(nb);
        for (unsigned s = 0; s < c.n_encoders; s++) {
            struct fb_slave *sl = &fb.bus[c.enc[s].bus].slave[c.enc[s].id];
            sl->present = true;
            sl->value = s;
            sl->turnaround_us = 20;
        }
        send_config(&c);
        fb_run_for(10000);
        fb_clear_out();
        uint32_t polls0 = fb.kicks;
        fb_run_for(100000);
        fb_collect();
        int n = fb_count(AX_MSG_SAMPLE);
        struct ax_sample a, b;
        CHECK(sample_at(fb_find(AX_MSG_SAMPLE, 0), &a));
        CHECK(sample_at(fb_find(AX_MSG_SAMPLE, n - 1), &b));
        period[k] = (b.t_us - a.t_us) / (uint32_t)(n - 1);
        for (unsigned i = 0; i < c.n_encoders; i++) {
            CHECK_EQ(b.status[i], AX_ST_OK);
        }
        /* the idle hint keeps polling cheap: a handful of polls per transaction */
        uint32_t polls = fb.kicks - polls0;
        CHECK(polls < (uint32_t)n * 4u * 16u); /* about one per reply byte + 3 */
        /* line bound per transaction: gap 35 + 80 + 20 turnaround + 70 = 205 us */
        printf("  %u bus(es) x 4 at 1 Mbaud: sweep %u us (line bound %u us), %u polls per sweep\n", nb,
               (unsigned)period[k], 4u * 205u, (unsigned)(polls / (uint32_t)n));
    }
    CHECK(period[1] <= period[0] + period[0] / 20);
    CHECK(period[0] >= 4 * 205);
}

struct refusal {
    struct ax_config c;
    uint8_t field, index;
    const char *text;
};

static void test_config_refused_keeps_old(void)
{
    boot();
    fb_run_for(50000);
    struct ax_config before = *device_config();
    struct refusal cases[8];
    int nc = 0;
    struct ax_config c;
    c = fb_default_config();
    c.enc[15].id = 0;
    cases[nc++] = (struct refusal){c, AX_CFG_F_ENC_ID, 15, "config: encoder 16: id 0 outside 1..247"};
    c = fb_default_config();
    c.enc[9].id = 1;
    cases[nc++] = (struct refusal){c, AX_CFG_F_DUP_ID, 9, "config: encoder 10: id 1 already used on its bus by encoder 9"};
    c = fb_default_config();
    c.bus[1].baud = 0;
    cases[nc++] = (struct refusal){c, AX_CFG_F_BAUD, 1, "config: bus 2: baud 0 outside 1..10000000"};
    c = fb_default_config();
    c.enc[2].profile = 7;
    cases[nc++] = (struct refusal){c, AX_CFG_F_PROFILE, 2, "config: encoder 3: unknown profile 7 (0 airexo, 1 brt)"};
    c = fb_default_config();
    c.bus[0].silence_us = 100;
    cases[nc++] = (struct refusal){c, AX_CFG_F_SILENCE, 0, "config: bus 1: silence 100 us below 3.5 chars (304 us)"};
    for (int k = 0; k < nc; k++) {
        fb_clear_out();
        send_config(&cases[k].c);
        fb_run_for(200);
        struct ax_error e;
        CHECK_EQ(last_error(&e), 1);
        CHECK_EQ(e.code, AX_ERR_CONFIG);
        CHECK_EQ(e.detail, cases[k].field);
        CHECK_EQ(e.arg, cases[k].index);
        CHECK_STR(e.text, cases[k].text);
        CHECK_EQ(fb_count(AX_MSG_ACK), 0);
        CHECK(memcmp(device_config(), &before, sizeof before) == 0);
    }
    /* 17 encoders: the block cannot even be written with ax_config_encode; build it by hand */
    uint8_t p[AX_CFG_MAX_LEN];
    c = fb_default_config();
    size_t n = ax_config_encode(&c, p);
    p[1] = 17;
    fb_clear_out();
    fb_send(AX_CMD_SET_CONFIG, p, n);
    fb_run_for(200);
    struct ax_error e;
    CHECK_EQ(last_error(&e), 1);
    CHECK_EQ(e.detail, AX_CFG_F_N_ENCODERS);
    CHECK_STR(e.text, "config: n_encoders 17 above 16");
    /* a bus the board cannot open: refused with AX_ERR_BUS, old config back in force */
    fb.bus[3].exists = false;
    c = fast_cfg(4);
    fb_clear_out();
    send_config(&c);
    fb_run_for(200);
    CHECK_EQ(last_error(&e), 1);
    CHECK_EQ(e.code, AX_ERR_BUS);
    CHECK_EQ(e.detail, 3);
    CHECK_STR(e.text, "bus 4: board cannot open it at 1000000 baud");
    CHECK(memcmp(device_config(), &before, sizeof before) == 0);
    /* ... and it still streams good samples: no hang */
    fb_clear_out();
    fb_run_for(100000);
    struct ax_sample s;
    CHECK(last_sample(&s));
    CHECK(fb_count(AX_MSG_SAMPLE) >= 3);
    for (unsigned i = 0; i < 16; i++) {
        CHECK_EQ(s.status[i], AX_ST_OK);
    }
    CHECK_EQ(fb.led, BOARD_LED_STREAMING);
}

static void test_commands(void)
{
    boot();
    fb_run_for(30000);
    fb_clear_out();
    fb_send(AX_CMD_STOP, NULL, 0);
    fb_run_for(100);
    fb_collect();
    CHECK_EQ(fb_count(AX_MSG_ACK), 1);
    CHECK_EQ(fb_out.frame[fb_find(AX_MSG_ACK, 0)].payload[0], AX_CMD_STOP);
    fb_clear_out();
    fb_run_for(2100000);
    fb_collect();
    CHECK_EQ(fb_count(AX_MSG_SAMPLE), 0);
    CHECK_EQ(fb_count(AX_MSG_HEALTH), 2); /* health goes on while stopped */
    CHECK_EQ(fb.led, BOARD_LED_IDLE);
    CHECK(fb.bus[0].requests > 100); /* polling goes on too */

    fb_clear_out();
    fb_send(AX_CMD_GET_INFO, NULL, 0);
    fb_run_for(100);
    fb_collect();
    struct ax_device_info di;
    CHECK(fb_find(AX_MSG_DEVICE_INFO, 0) >= 0);
    CHECK(ax_info_decode(fb_out.frame[0].payload, fb_out.frame[0].len, &di));
    CHECK_EQ(di.flags & AX_INFO_FLAG_STREAMING, 0);

    fb_clear_out();
    fb_send(AX_CMD_START, NULL, 0);
    fb_run_for(60000);
    fb_collect();
    CHECK_EQ(fb_out.frame[0].type, AX_MSG_ACK);
    CHECK(fb_count(AX_MSG_SAMPLE) >= 2);

    /* refusals with a reason */
    uint8_t p[4];
    ax_put_u16(p, 2500);
    fb_clear_out();
    fb_send(AX_CMD_SET_RATE, p, 2);
    fb_run_for(100);
    struct ax_error e;
    CHECK_EQ(last_error(&e), 1);
    CHECK_EQ(e.code, AX_ERR_RATE);
    CHECK_EQ(e.arg, 2500);
    CHECK_STR(e.text, "rate: 2500 Hz above 2000 (0 = one sample per sweep)");
    CHECK_EQ(device_config()->rate_hz, 0);

    struct ax_health h0, h1;
    CHECK(get_health(&h0, NULL));
    fb_clear_out();
    fb_send(0x90, NULL, 0); /* unknown type, valid CRC */
    fb_run_for(100);
    CHECK_EQ(last_error(&e), 1);
    CHECK_EQ(e.code, AX_ERR_BAD_COMMAND);
    CHECK_EQ(e.detail, 0x90);
    CHECK_STR(e.text, "command type 144: unknown type");
    fb_clear_out();
    fb_send(AX_CMD_PING, p, 3); /* wrong length */
    fb_run_for(100);
    CHECK_EQ(last_error(&e), 1);
    CHECK_STR(e.text, "command CMD_PING: payload 3 bytes, expected 4");
    fb_clear_out();
    fb_send(AX_MSG_SAMPLE, (uint8_t[AX_SAMPLE_LEN]){0}, AX_SAMPLE_LEN); /* device->host type */
    fb_run_for(100);
    CHECK_EQ(last_error(&e), 1);
    CHECK_STR(e.text, "command SAMPLE: not a host-to-device type");
    /* corrupt frames get no reply, only a count */
    uint8_t w[AX_MAX_WIRE];
    size_t n = ax_frame_encode(AX_CMD_GET_INFO, NULL, 0, w);
    w[2] ^= 0x40;
    fb_clear_out();
    fb_send_raw(w, n);
    /* garbage longer than any frame, then a valid command: the receiver resyncs on 0x00 */
    uint8_t junk[600];
    memset(junk, 0x33, sizeof junk);
    junk[599] = 0;
    fb_send_raw(junk, sizeof junk);
    fb_send(AX_CMD_GET_INFO, NULL, 0);
    fb_run_for(200);
    fb_collect();
    CHECK_EQ(fb_count(AX_MSG_ERROR), 0);
    CHECK_EQ(fb_count(AX_MSG_DEVICE_INFO), 1);
    CHECK(get_health(&h1, NULL));
    CHECK_EQ(h1.host_rx_bad, h0.host_rx_bad + 3 + 2); /* unknown, length, wrong direction; crc, overlong */
}

static void test_ping_pong(void)
{
    boot();
    fb_run_for(12345);
    uint32_t tokens[3] = {0xDEADBEEFu, 1, 0};
    for (int k = 0; k < 3; k++) {
        fb_clear_out();
        uint8_t p[4];
        ax_put_u32(p, tokens[k]);
        uint32_t t_send = fb.now;
        fb_send(AX_CMD_PING, p, 4);
        fb_run_for(500);
        fb_collect();
        int i = fb_find(AX_MSG_PONG, 0);
        CHECK(i >= 0);
        struct ax_pong po;
        CHECK(i >= 0 && ax_pong_decode(fb_out.frame[i].payload, fb_out.frame[i].len, &po));
        CHECK_EQ(po.token, tokens[k]);
        /* the ping is taken by the next poll (the fake link has no transit time) */
        CHECK(po.t_rx_us - t_send <= 3);
        CHECK(po.t_tx_us - po.t_rx_us <= 3);
        fb_run_for(3000 + 777u * (uint32_t)k);
    }
    /* with the link full, the pong waits; t_tx is when it went out, not when it was made */
    fb_clear_out();
    fb.host_space = 0;
    uint8_t p[4] = {1, 2, 3, 4};
    uint32_t t_send = fb.now;
    fb_send(AX_CMD_PING, p, 4);
    fb_run_for(2000);
    fb.host_space = 4096;
    uint32_t t_open = fb.now;
    fb_run_for(500);
    fb_collect();
    int i = fb_find(AX_MSG_PONG, 0);
    struct ax_pong po;
    CHECK(i >= 0 && ax_pong_decode(fb_out.frame[i].payload, fb_out.frame[i].len, &po));
    CHECK(po.t_rx_us - t_send <= 3);
    CHECK(po.t_tx_us >= t_open && po.t_tx_us - t_open <= RETRY_SLACK_US);
}

static void test_host_link_full(void)
{
    boot();
    fb_run_for(100000);
    fb_collect();
    struct ax_sample before;
    CHECK(last_sample(&before));
    size_t len0 = fb.host_out_len;
    /* room for less than one sample frame (96 bytes, 97 with the 0x00 that follows a quiet
     * link): nothing may be written at all */
    fb.host_space = AX_SAMPLE_LEN + 8;
    fb_run_for(300000);
    CHECK_EQ(fb.host_out_len, len0);
    fb.host_space = AX_SAMPLE_LEN + 9; /* exactly one frame (after a quiet link) fits */
    fb_run_for(100000);
    fb_collect();
    CHECK_EQ(fb_out.bad, 0);
    CHECK_EQ(fb.partial_writes, 0);
    struct ax_sample after;
    CHECK(last_sample(&after));
    fb.host_space = 4096;
    struct ax_health h;
    uint32_t ctrl_dropped = 99;
    CHECK(get_health(&h, &ctrl_dropped));
    CHECK(h.samples_dropped >= 11 && h.samples_dropped <= 13); /* 0.3 s at ~40 Hz */
    CHECK_EQ(h.samples_sent + h.samples_dropped, after.seq + 1); /* seq counts every sample made */
    CHECK(after.seq - before.seq >= h.samples_dropped);
    CHECK_EQ(ctrl_dropped, 0); /* the HEALTH of second 1 waited in the queue, it was not lost */
}

static void test_seq_gap_equals_drops(void)
{
    boot();
    fb_run_for(50000);
    struct ax_sample a, b;
    CHECK(last_sample(&a));
    fb.host_space = 10;
    fb_run_for(200000);
    fb.host_space = 4096;
    fb_clear_out();
    fb_run_for(30000);
    fb_collect();
    CHECK(sample_at(fb_find(AX_MSG_SAMPLE, 0), &b));
    struct ax_health h;
    CHECK(get_health(&h, NULL));
    CHECK_EQ(b.seq - a.seq - 1, h.samples_dropped);
    CHECK(h.samples_dropped > 5);
}

static void test_can_output(void)
{
    boot();
    struct ax_config c = fb_default_config();
    c.flags = AX_CFG_FLAG_CAN;
    send_config(&c);
    fb_run_for(100000);
    fb_collect();
    int n = fb_count(AX_MSG_SAMPLE);
    CHECK(n >= 3);
    CHECK(fb.can_count >= (size_t)n * 5);
    /* every CAN sample equals the link sample with the same seq */
    struct ax_sample s;
    CHECK(sample_at(fb_find(AX_MSG_SAMPLE, n - 1), &s));
    struct ax_can_frame want[5];
    ax_can_pack(&s, want);
    bool found = false;
    for (size_t k = 0; k + 5 <= fb.can_count; k++) {
        if (fb.can[k].id == 0x100 && memcmp(fb.can[k].data, want[0].data, 8) == 0) {
            found = true;
            for (int j = 0; j < 5; j++) {
                CHECK_EQ(fb.can[k + (size_t)j].id, want[j].id);
                CHECK_MEM(fb.can[k + (size_t)j].data, want[j].data, 8);
            }
        }
    }
    CHECK(found);
    /* every whole sample on the bus passes a receiver's check (ids, version, CRC-8) */
    size_t whole = 0;
    for (size_t k = 0; k + 5 <= fb.can_count; k++) {
        if (fb.can[k].id == 0x100) {
            struct ax_sample d;
            CHECK(ax_can_unpack(&fb.can[k], &d));
            whole++;
        }
    }
    CHECK(whole >= (size_t)n);
    /* no free mailbox: samples are dropped whole and counted, none is half sent */
    fb.can_unlimited = false;
    fb.can_free = 0;
    size_t c0 = fb.can_count;
    fb_run_for(100000);
    CHECK_EQ(fb.can_count, c0);
    struct ax_health h;
    CHECK(get_health(&h, NULL));
    CHECK(h.can_dropped >= 3);
    /* three mailboxes come free: header + 2, the rest must follow in order later */
    fb.can_free = 3;
    fb_run_for(5);
    CHECK_EQ(fb.can_count, c0 + 3);
    fb.can_unlimited = true;
    fb_run_for(30000);
    for (size_t k = c0; k < fb.can_count; k++) {
        CHECK_EQ(fb.can[k].id, 0x100 + (k - c0) % 5);
    }
    /* the sample held up after its first 3 frames still arrives whole and checked */
    CHECK(fb.can_count >= c0 + 10);
    for (size_t k = c0; k + 5 <= fb.can_count; k += 5) {
        struct ax_sample d;
        CHECK(ax_can_unpack(&fb.can[k], &d));
    }
}

static void test_health_period_and_empty_config(void)
{
    boot();
    struct ax_config c = fb_default_config();
    c.n_encoders = 0;
    send_config(&c);
    fb_run_for(100);
    fb_clear_out();
    fb_run_for(3000000);
    fb_collect();
    CHECK_EQ(fb_count(AX_MSG_HEALTH), 3);
    struct ax_health h1, h2;
    int i1 = fb_find(AX_MSG_HEALTH, 1), i2 = fb_find(AX_MSG_HEALTH, 2);
    CHECK(ax_health_decode(fb_out.frame[i1].payload, fb_out.frame[i1].len, &h1));
    CHECK(ax_health_decode(fb_out.frame[i2].payload, fb_out.frame[i2].len, &h2));
    CHECK(h2.t_us - h1.t_us >= 999990 && h2.t_us - h1.t_us <= 1000010);
    /* nothing to sweep: samples at 10 Hz, all DISABLED */
    int n = fb_count(AX_MSG_SAMPLE);
    CHECK(n >= 29 && n <= 31);
    struct ax_sample s;
    CHECK(last_sample(&s));
    for (unsigned i = 0; i < 16; i++) {
        CHECK_EQ(s.status[i], AX_ST_DISABLED);
    }
    uint32_t r0 = fb.bus[0].requests + fb.bus[1].requests;
    fb_run_for(100000);
    CHECK_EQ(fb.bus[0].requests + fb.bus[1].requests, r0); /* no slot: the buses stay quiet */
}

static void test_clock_wrap(void)
{
    fb_reset(0xFFFFFFFFu - 100000u); /* the u32 microsecond clock wraps after 0.1 s */
    fb_add_slaves(0, 1, 8, AX_PROFILE_AIREXO, 100);
    fb_add_slaves(1, 1, 8, AX_PROFILE_AIREXO, 200);
    device_init();
    fb_run_for(400000);
    fb_collect();
    int n = fb_count(AX_MSG_SAMPLE);
    CHECK(n >= 14);
    struct ax_sample a, b;
    for (int k = 1; k < n; k++) {
        CHECK(sample_at(fb_find(AX_MSG_SAMPLE, k - 1), &a));
        CHECK(sample_at(fb_find(AX_MSG_SAMPLE, k), &b));
        uint32_t dt = b.t_us - a.t_us; /* modulo 2^32 */
        CHECK(dt >= 8 * 3075 - 10 && dt <= 8 * 3075 + 80);
        for (unsigned i = 0; i < 16; i++) {
            CHECK_EQ(b.status[i], AX_ST_OK);
            CHECK(b.age_us[i] < 8 * 3075);
        }
    }
    CHECK(b.t_us < 400000u); /* it did wrap */
}

static void test_missing_bus_at_power_up(void)
{
    fb_reset(T0);
    fb_add_slaves(0, 1, 8, AX_PROFILE_AIREXO, 100);
    fb.bus[1].exists = false; /* a board with one RS-485 port */
    device_init();
    fb_run_for(100000);
    fb_collect();
    CHECK_EQ(fb_out.frame[0].type, AX_MSG_DEVICE_INFO);
    CHECK_EQ(fb_out.frame[1].type, AX_MSG_ERROR);
    struct ax_error e;
    CHECK(ax_error_decode(fb_out.frame[1].payload, fb_out.frame[1].len, &e));
    CHECK_EQ(e.code, AX_ERR_BUS);
    CHECK_STR(e.text, "bus 2: board cannot open it at 115200 baud");
    CHECK_EQ(fb.led, BOARD_LED_CONFIG_ERROR);
    struct ax_sample s;
    CHECK(last_sample(&s));
    for (unsigned i = 0; i < 16; i++) {
        CHECK_EQ(s.status[i], i < 8 ? AX_ST_OK : AX_ST_TIMEOUT); /* the right arm is flagged, the left works */
    }
    /* a configuration that fits the board clears the error */
    struct ax_config c = fb_default_config();
    c.n_buses = 1;
    c.n_encoders = 8;
    send_config(&c);
    fb_run_for(50000);
    CHECK_EQ(fb.led, BOARD_LED_STREAMING);
}

static void test_reply_queue_overflow_counted(void)
{
    boot();
    fb_run_for(1000);
    fb.host_space = 0;
    for (uint32_t k = 0; k < 7; k++) {
        uint8_t p[4];
        ax_put_u32(p, k);
        fb_send(AX_CMD_PING, p, 4);
    }
    fb_run_for(1000);
    fb.host_space = 4096;
    fb_clear_out();
    fb_run_for(1000);
    fb_collect();
    CHECK_EQ(fb_count(AX_MSG_PONG), 4); /* the queue holds 4 replies */
    struct ax_pong po;
    CHECK(ax_pong_decode(fb_out.frame[fb_find(AX_MSG_PONG, 0)].payload, AX_PONG_LEN, &po));
    CHECK_EQ(po.token, 0); /* oldest first */
    struct ax_health h;
    uint32_t lost = 0;
    CHECK(get_health(&h, &lost));
    CHECK_EQ(lost, 3);
}

int main(void)
{
    test_boot_and_stream();
    test_fault_classes();
    test_timeouts_no_reply();
    test_stale_when_rate_exceeds_sweeps();
    test_brt_and_high_ids();
    test_buses_parallel();
    test_config_refused_keeps_old();
    test_commands();
    test_ping_pong();
    test_host_link_full();
    test_seq_gap_equals_drops();
    test_can_output();
    test_health_period_and_empty_config();
    test_clock_wrap();
    test_missing_bus_at_power_up();
    test_reply_queue_overflow_counted();
    return check_report("device");
}

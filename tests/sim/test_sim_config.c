/* SET_CONFIG through the host link while streaming: an invalid config is refused with
 * AX_MSG_ERROR / AX_ERR_CONFIG naming the field, the running layout stays and samples go on
 * all OK; a valid new layout is acked and the simulated buses follow it. */
#include <string.h>

#include "device.h"
#include "simtest.h"

struct seen {
    unsigned errors, acks;
    uint8_t err_code, err_detail;
    uint32_t last_seq;
    unsigned samples;
};

static void on_frame(void *ctx, const struct ax_frame *f)
{
    struct seen *s = ctx;
    if (f->type == AX_MSG_ERROR) {
        struct ax_error e;
        if (ax_error_decode(f->payload, f->len, &e)) {
            s->errors++;
            s->err_code = e.code;
            s->err_detail = e.detail;
        }
    } else if (f->type == AX_MSG_ACK) {
        s->acks++;
    } else if (f->type == AX_MSG_SAMPLE) {
        struct ax_sample smp;
        if (ax_sample_decode(f->payload, f->len, &smp)) {
            s->last_seq = smp.seq;
            s->samples++;
        }
    }
}

static void run_for(uint64_t more_samples)
{
    g_sim.opt.samples = g_sim.st.samples + more_samples;
    char err[256];
    T_EQ(sim_run_virtual(err, sizeof err), 0);
}

static void send_config(const struct ax_config *c)
{
    uint8_t block[AX_CFG_MAX_LEN];
    const size_t n = ax_config_encode(c, block);
    T_CHECK(sim_host_send(AX_CMD_SET_CONFIG, block, n));
}

static void refused(const char *what, void (*spoil)(struct ax_config *), uint8_t field)
{
    struct sim_options o;
    sim_default_options(&o);
    o.baud = 1000000;
    o.silence_us = 35;
    o.samples = 50;
    struct seen s;
    memset(&s, 0, sizeof s);
    char err[256];
    T_CHECK(sim_setup(&o, err, sizeof err));
    g_sim.on_frame = on_frame;
    g_sim.on_frame_ctx = &s;
    T_EQ(sim_run_virtual(err, sizeof err), 0);
    const struct ax_config before = *device_config();
    struct ax_config bad = before;
    spoil(&bad);
    const unsigned errors0 = s.errors;
    send_config(&bad);
    const uint32_t seq0 = s.last_seq;
    run_for(100);
    T_EQ(s.errors, errors0 + 1u);
    T_EQ(s.err_code, AX_ERR_CONFIG);
    T_EQ(s.err_detail, field);
    T_CHECK(memcmp(device_config(), &before, sizeof before) == 0); /* running config kept */
    T_CHECK(s.last_seq >= seq0 + 100u);                            /* streaming went on */
    for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
        T_EQ(g_sim.st.by_status[AX_ST_OK][k], g_sim.st.samples);
    }
    if (t_failures) {
        fprintf(stderr, "  (in %s)\n", what);
    }
}

static void no_buses(struct ax_config *c) { c->n_buses = 0; }
static void short_silence(struct ax_config *c) { c->bus[1].silence_us = 10; } /* < 3.5 chars at 1 Mbaud */
static void dup_id(struct ax_config *c) { c->enc[5].id = c->enc[4].id; }
static void bad_profile(struct ax_config *c) { c->enc[2].profile = 7; }

static void followed(void)
{
    /* Host switches the sim from 2 buses to 4 at 1 Mbaud: the world rebuilds its slaves
     * to match, and every reading after the ACK is OK again. */
    struct sim_options o;
    sim_default_options(&o);
    o.baud = 1000000;
    o.silence_us = 35;
    o.samples = 50;
    struct seen s;
    memset(&s, 0, sizeof s);
    char err[256];
    T_CHECK(sim_setup(&o, err, sizeof err));
    g_sim.on_frame = on_frame;
    g_sim.on_frame_ctx = &s;
    T_EQ(sim_run_virtual(err, sizeof err), 0);
    struct ax_config c = *device_config();
    c.n_buses = 4;
    for (unsigned b = 0; b < 4; b++) {
        c.bus[b] = c.bus[0];
    }
    for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
        c.enc[k].bus = (uint8_t)(k / 4u);
        c.enc[k].id = (uint8_t)(10u + k % 4u);
    }
    const unsigned acks0 = s.acks;
    send_config(&c);
    /* Let the switch happen, then count from a clean slate. */
    run_for(3);
    T_EQ(s.acks, acks0 + 1u);
    T_EQ(g_sim.cfg.n_buses, 4);
    memset(g_sim.st.by_status, 0, sizeof g_sim.st.by_status);
    const uint64_t from = g_sim.st.samples;
    run_for(200);
    for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
        T_EQ(g_sim.st.by_status[AX_ST_OK][k], g_sim.st.samples - from);
    }
    T_EQ(g_sim.bus[3].n_slaves, 4);
}

/* STOP: no more samples (the sim gives up after 10 virtual seconds, saying why), START:
 * streaming resumes and every reading is OK again. */
static void stop_start(void)
{
    struct sim_options o;
    sim_default_options(&o);
    o.baud = 1000000;
    o.silence_us = 35;
    o.samples = 20;
    char err[256];
    T_CHECK(sim_setup(&o, err, sizeof err));
    T_EQ(sim_run_virtual(err, sizeof err), 0);
    T_CHECK(sim_host_send(AX_CMD_STOP, NULL, 0));
    g_sim.opt.samples = g_sim.st.samples + 10u;
    T_EQ(sim_run_virtual(err, sizeof err), 1);
    T_CHECK(strstr(err, "stopped streaming") != NULL);
    T_CHECK(g_sim.st.frames[AX_MSG_HEALTH] >= 9u); /* HEALTH still once a second */
    const uint64_t samples = g_sim.st.samples;
    T_CHECK(sim_host_send(AX_CMD_START, NULL, 0));
    run_for(50);
    T_EQ(g_sim.st.samples, samples + 50u);
}

int main(void)
{
    stop_start();
    refused("n_buses 0", no_buses, AX_CFG_F_N_BUSES);
    refused("silence 10 us at 1 Mbaud", short_silence, AX_CFG_F_SILENCE);
    refused("duplicate id", dup_id, AX_CFG_F_DUP_ID);
    refused("profile 7", bad_profile, AX_CFG_F_PROFILE);
    followed();
    return t_report("test_sim_config");
}

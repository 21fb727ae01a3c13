/* Fault injection through the real core: every injected fault is detected, exactly, on the
 * slot it hit, with the status a user relies on; no corrupted reading is ever marked OK.
 * A stuck encoder (frozen value, valid frames) is not detectable by the firmware: its
 * readings stay OK and only the truth comparison shows them (the host flags it, stuck.py). */
#include "simtest.h"

static struct sim_options opts(const char *spec, uint64_t samples, uint64_t seed)
{
    struct sim_options o;
    sim_default_options(&o);
    o.baud = 1000000;
    o.silence_us = 35;
    o.samples = samples;
    o.seed = seed;
    o.faults = spec;
    return o;
}

static uint64_t injected(int kind, unsigned s) { return g_sim.faults.injected[kind][s]; }
static uint64_t detected(int status, unsigned s) { return g_sim.st.by_status[status][s]; }

static uint64_t bad_requests(void)
{
    uint64_t n = 0;
    for (unsigned b = 0; b < AX_MAX_BUSES; b++) {
        n += g_sim.bus[b].stats.bad_requests + g_sim.bus[b].stats.unknown_id;
    }
    return n;
}

static uint64_t not_ok(unsigned s)
{
    uint64_t n = 0;
    for (int st = 0; st < AX_ST_COUNT; st++) {
        n += st == AX_ST_OK ? 0u : detected(st, s);
    }
    return n;
}

/* One kind on every slot: per slot, injected == detected with the expected status, and
 * nothing else goes wrong. */
static void one_kind(const char *spec, int kind, int status)
{
    struct sim_options o = opts(spec, 1500, 11);
    if (!run_virtual(&o)) {
        t_failures++;
        return;
    }
    uint64_t total = 0;
    for (unsigned s = 0; s < AX_NUM_ENCODERS; s++) {
        T_EQ(detected(status, s), injected(kind, s));
        T_EQ(not_ok(s), injected(kind, s)); /* no other failure sneaks in */
        T_EQ(detected(AX_ST_OK, s) + not_ok(s), o.samples);
        T_CHECK(injected(kind, s) > 0);
        total += injected(kind, s);
    }
    T_EQ(g_sim.st.ok_mismatch, 0);
    T_EQ(g_sim.st.ok_unmatched, 0);
    T_EQ(bus_misuse(), 0);
    T_CHECK(total > 0);
    if (t_failures) {
        fprintf(stderr, "  (in %s)\n", spec);
    }
}

/* stuck_s=0: a one-request freeze (the reply repeats the previous value). */
static void stuck_once(void)
{
    struct sim_options o = opts("stuck=0.3,stuck_s=0", 1500, 12);
    if (!run_virtual(&o)) {
        t_failures++;
        return;
    }
    uint64_t total = 0;
    for (unsigned s = 0; s < AX_NUM_ENCODERS; s++) {
        T_EQ(not_ok(s), 0); /* valid frames: the firmware cannot tell */
        total += injected(FAULT_STUCK, s);
    }
    T_CHECK(total > 0);
    /* Frozen readings differ from the moving script, and only stuck ones do; one per episode at most. */
    T_CHECK(g_sim.st.ok_stuck > 0);
    T_CHECK(g_sim.st.ok_stuck <= total);
    T_EQ(g_sim.st.ok_mismatch, 0);
}

/* A stuck episode: every reading slot 5 reports while its encoder is frozen carries the same
 * value, in valid frames, for the whole episode; the other slots are untouched. */
struct episode_check {
    uint64_t frozen_ok, outside, wrong_value, other_slots;
};

static void episode_hook(void *ctx, const struct ax_frame *f)
{
    struct episode_check *c = ctx;
    struct ax_sample smp;
    if (f->type != AX_MSG_SAMPLE || !ax_sample_decode(f->payload, f->len, &smp) || !g_sim.st.config_acked) {
        return;
    }
    for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
        const uint64_t claimed = g_sim.now_ns - (uint64_t)smp.age_us[k] * 1000u;
        const struct encsim_capture *cap = encsim_find_capture(&g_sim.bus[k / 8u], k, claimed);
        if (cap == NULL || !cap->frozen || smp.status[k] != AX_ST_OK) {
            continue;
        }
        if (k != 5u) {
            c->other_slots++;
            continue;
        }
        c->frozen_ok++;
        const struct faults *fl = &g_sim.faults;
        if (cap->t_ns < fl->stuck_start[5] || cap->t_ns >= fl->stuck_until[5]) {
            c->outside++; /* frozen outside the episode now running */
        }
        if ((smp.angle[5] >> 4) != (fl->stuck_value[5] & 0x0FFFu)) {
            c->wrong_value++;
        }
    }
}

static void stuck_episode(void)
{
    struct sim_options o = opts("stuck@5=0.002,stuck_s=0.25", 3000, 17);
    struct episode_check c = {0};
    char err[256];
    if (!sim_setup(&o, err, sizeof err)) {
        fprintf(stderr, "sim_setup: %s\n", err);
        t_failures++;
        return;
    }
    g_sim.on_frame = episode_hook;
    g_sim.on_frame_ctx = &c;
    T_EQ(sim_run_virtual(err, sizeof err), 0);
    g_sim.on_frame = NULL;
    const uint64_t episodes = injected(FAULT_STUCK, 5);
    for (unsigned s = 0; s < AX_NUM_ENCODERS; s++) {
        T_EQ(not_ok(s), 0);
    }
    T_CHECK(episodes >= 2);
    T_EQ(c.other_slots, 0);
    T_EQ(c.outside, 0);
    T_EQ(c.wrong_value, 0);
    /* Each episode lasts 0.25 s of sweeps (the last may be cut by the run's end). */
    const double per_episode = 0.25 * sim_bound_hz();
    T_CHECK((double)c.frozen_ok >= 0.8 * per_episode * (double)(episodes - 1));
    T_CHECK((double)c.frozen_ok <= 1.01 * per_episode * (double)episodes + 1.0);
    T_CHECK(g_sim.st.ok_stuck > episodes); /* the script moves on: frozen readings go wrong */
    T_EQ(g_sim.st.ok_mismatch, 0);
}

/* Bit errors, both directions: a flipped request leaves the slave silent (TIMEOUT); a
 * flipped reply is reported non-OK; no corrupted reply is ever accepted. */
static void bit_errors(const char *spec, uint64_t seed)
{
    struct sim_options o = opts(spec, 1500, seed);
    if (!run_virtual(&o)) {
        t_failures++;
        return;
    }
    uint64_t req = 0, rep = 0;
    for (unsigned s = 0; s < AX_NUM_ENCODERS; s++) {
        T_EQ(injected(FAULT_BIT_ERROR, s), injected(FAULT_BIT_ERROR_REQUEST, s) + injected(FAULT_BIT_ERROR_REPLY, s));
        T_EQ(not_ok(s), injected(FAULT_BIT_ERROR, s)); /* every corrupted transaction non-OK */
        T_EQ(detected(AX_ST_TIMEOUT, s), injected(FAULT_BIT_ERROR_REQUEST, s));
        req += injected(FAULT_BIT_ERROR_REQUEST, s);
        rep += injected(FAULT_BIT_ERROR_REPLY, s);
    }
    T_CHECK(req > 0 && rep > 0);
    T_EQ(g_sim.st.ok_corrupted, 0); /* zero corrupted readings marked OK */
    T_EQ(g_sim.st.ok_mismatch, 0);
    T_EQ(bus_misuse() - bad_requests(), 0); /* flipped requests are the only bad frames */
}

/* Per-slot spec: only the named slots are hit, and counted on the right slot. */
static void per_slot(void)
{
    struct sim_options o = opts("no_reply@3=0.4,bad_crc@12=0.2,exception@0=0.1", 800, 13);
    if (!run_virtual(&o)) {
        t_failures++;
        return;
    }
    for (unsigned s = 0; s < AX_NUM_ENCODERS; s++) {
        const bool hit = s == 3 || s == 12 || s == 0;
        T_EQ(not_ok(s) > 0, hit);
    }
    T_EQ(detected(AX_ST_TIMEOUT, 3), injected(FAULT_NO_REPLY, 3));
    T_EQ(detected(AX_ST_BAD_CRC, 12), injected(FAULT_BAD_CRC, 12));
    T_EQ(detected(AX_ST_EXCEPTION, 0), injected(FAULT_EXCEPTION, 0));
    T_CHECK(injected(FAULT_NO_REPLY, 3) > 200u && injected(FAULT_NO_REPLY, 3) < 440u); /* ~0.4 x 800 */
}

/* Everything at once, still exact per status. */
static void mixed(void)
{
    struct sim_options o =
        opts("no_reply=0.02,bad_crc=0.02,wrong_id=0.02,truncated=0.02,exception=0.02,stuck=0.02", 1500, 14);
    if (!run_virtual(&o)) {
        t_failures++;
        return;
    }
    for (unsigned s = 0; s < AX_NUM_ENCODERS; s++) {
        T_EQ(detected(AX_ST_TIMEOUT, s), injected(FAULT_NO_REPLY, s));
        T_EQ(detected(AX_ST_BAD_CRC, s), injected(FAULT_BAD_CRC, s));
        T_EQ(detected(AX_ST_WRONG_ID, s), injected(FAULT_WRONG_ID, s));
        T_EQ(detected(AX_ST_TRUNCATED, s), injected(FAULT_TRUNCATED, s));
        T_EQ(detected(AX_ST_EXCEPTION, s), injected(FAULT_EXCEPTION, s));
    }
    T_EQ(g_sim.st.ok_mismatch, 0);
}

int main(void)
{
    one_kind("no_reply=0.05", FAULT_NO_REPLY, AX_ST_TIMEOUT);
    one_kind("bad_crc=0.05", FAULT_BAD_CRC, AX_ST_BAD_CRC);
    one_kind("wrong_id=0.05", FAULT_WRONG_ID, AX_ST_WRONG_ID);
    one_kind("truncated=0.05", FAULT_TRUNCATED, AX_ST_TRUNCATED);
    one_kind("exception=0.05", FAULT_EXCEPTION, AX_ST_EXCEPTION);
    stuck_once();
    stuck_episode();
    bit_errors("bit_error=0.001", 15);
    bit_errors("bit_error=0.01", 16); /* often several flips per frame */
    per_slot();
    mixed();
    return t_report("test_sim_faults");
}

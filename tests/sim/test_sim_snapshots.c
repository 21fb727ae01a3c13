/* The report's snapshots hold the injections the core can have seen by then, so a host
 * that decoded up to seq s can compare exactly:
 *  - one sample per sweep (rate 0): at every sample, the cumulative non-OK statuses of each
 *    slot equal the snapshot's injections, kind by kind;
 *  - a fixed rate faster than the sweeps: the core repeats a failure in every sample until a
 *    read succeeds, so samples over-count; the exact counters are then HEALTH's, and at
 *    every HEALTH the settled injections equal its per-slot faults and per-status totals. */
#include <string.h>

#include "simtest.h"

struct acc {
    uint64_t seen[AX_ST_COUNT][AX_NUM_ENCODERS];
    unsigned samples, mismatched, healths, exact;
    bool fixed_rate;
};

static void check_health(struct acc *a, const struct ax_frame *f)
{
    struct ax_health h;
    T_CHECK(ax_health_decode(f->payload, f->len, &h));
    /* An attempt that ends in the very pass the core assembles HEALTH may or may not be in it:
     * the core's counters lie between the injections settled before now and up to now. */
    static fault_counts lo, hi;
    faults_settle(&g_sim.faults, g_sim.now_ns);
    memcpy(lo, g_sim.faults.settled, sizeof lo);
    faults_settled_upto(&g_sim.faults, g_sim.now_ns, hi);
    static const int kinds[][2] = {{AX_ST_TIMEOUT, FAULT_NO_REPLY},
                                   {AX_ST_BAD_CRC, FAULT_BAD_CRC},
                                   {AX_ST_TRUNCATED, FAULT_TRUNCATED},
                                   {AX_ST_EXCEPTION, FAULT_EXCEPTION}};
    for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
        T_CHECK(lo[FAULT_DETECTABLE][k] <= h.faults[k] && h.faults[k] <= hi[FAULT_DETECTABLE][k]);
        a->exact += h.faults[k] == lo[FAULT_DETECTABLE][k] && lo[FAULT_DETECTABLE][k] == hi[FAULT_DETECTABLE][k];
    }
    for (unsigned q = 0; q < 4; q++) {
        uint64_t l = 0, u = 0;
        for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
            l += lo[kinds[q][1]][k];
            u += hi[kinds[q][1]][k];
        }
        T_CHECK(l <= h.by_status[kinds[q][0]] && h.by_status[kinds[q][0]] <= u);
    }
    a->healths++;
}

static void on_frame(void *ctx, const struct ax_frame *f)
{
    struct acc *a = ctx;
    struct ax_sample s;
    if (f->type == AX_MSG_HEALTH) {
        check_health(a, f);
        return;
    }
    if (f->type != AX_MSG_SAMPLE || !ax_sample_decode(f->payload, f->len, &s)) {
        return;
    }
    if (a->fixed_rate) {
        if (++a->samples % 50u == 0u) {
            T_CHECK(sim_host_send(AX_CMD_GET_HEALTH, NULL, 0));
        }
        return;
    }
    for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
        a->seen[s.status[k]][k]++;
    }
    const struct sim_snapshot *sn = &g_sim.snap[(g_sim.snap_n - 1u) % SIM_SNAPSHOTS];
    T_EQ(sn->seq, s.seq);
    bool same = true;
    for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
        same = same && a->seen[AX_ST_TIMEOUT][k] == sn->injected[FAULT_NO_REPLY][k];
        same = same && a->seen[AX_ST_BAD_CRC][k] == sn->injected[FAULT_BAD_CRC][k];
        same = same && a->seen[AX_ST_TRUNCATED][k] == sn->injected[FAULT_TRUNCATED][k];
        same = same && a->seen[AX_ST_EXCEPTION][k] == sn->injected[FAULT_EXCEPTION][k];
    }
    a->mismatched += !same;
    a->samples++;
}

static void run(unsigned rate, uint64_t samples)
{
    struct sim_options o;
    sim_default_options(&o);
    o.baud = 1000000;
    o.silence_us = 35;
    o.n_buses = 4;
    o.rate_hz = rate;
    o.samples = samples;
    o.seed = 21;
    o.faults = "no_reply=0.03,bad_crc=0.03,truncated=0.03,exception=0.03";
    struct acc a;
    memset(&a, 0, sizeof a);
    a.fixed_rate = rate != 0;
    char err[256];
    T_CHECK(sim_setup(&o, err, sizeof err));
    g_sim.on_frame = on_frame;
    g_sim.on_frame_ctx = &a;
    T_EQ(sim_run_virtual(err, sizeof err), 0);
    T_CHECK(a.samples >= samples);
    T_EQ(a.mismatched, 0);
    T_CHECK(a.healths >= (rate ? samples / 50u - 1u : 1u)); /* HEALTH also comes once a second */
    T_CHECK(a.exact >= a.healths * AX_NUM_ENCODERS * 9u / 10u); /* the band is rarely open */
    uint64_t total = 0;
    for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
        total += g_sim.faults.injected[FAULT_NO_REPLY][k] + g_sim.faults.injected[FAULT_TRUNCATED][k];
    }
    T_CHECK(total > 100u); /* enough timeouts to catch an early or late settle */
    if (t_failures) {
        fprintf(stderr, "  (rate %u: %u of %u samples mismatched)\n", rate, a.mismatched, a.samples);
    }
}

int main(void)
{
    run(0, 2000);
    run(2000, 6000); /* 2 kHz output, ~877 Hz sweeps: STALE between attempts */
    return t_report("test_sim_snapshots");
}

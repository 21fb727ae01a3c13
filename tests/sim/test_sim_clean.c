/* Faults off: through the real core, every reading is OK and within one count of the
 * motion script at its capture instant, for both encoder profiles and several bus layouts;
 * the slot-0 joint crosses the encoder zero; the CAN log has 5 frames per sample. */
#define _POSIX_C_SOURCE 200809L /* mkstemp */
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "simtest.h"

struct wrap_seen {
    unsigned low, high; /* readings of slot 0 near 0 and near one full turn */
};

static void on_frame(void *ctx, const struct ax_frame *f)
{
    struct wrap_seen *w = ctx;
    struct ax_sample s;
    if (f->type == AX_MSG_SAMPLE && ax_sample_decode(f->payload, f->len, &s) && s.status[0] == AX_ST_OK) {
        const unsigned c = s.angle[0] >> 4;
        w->low += c < 200u;
        w->high += c > 4096u - 200u;
    }
}

static void run_layout(unsigned buses, uint32_t baud, uint32_t silence, uint8_t profile, uint64_t samples)
{
    struct sim_options o;
    sim_default_options(&o);
    o.n_buses = buses;
    o.baud = baud;
    o.silence_us = silence;
    o.profile = profile;
    o.samples = samples;
    o.seed = 7;
    if (!run_virtual(&o)) {
        t_failures++;
        return;
    }
    const struct sim_stats *st = &g_sim.st;
    T_EQ(st->samples, samples);
    T_EQ(st->seq_gaps, 0);
    T_EQ(st->bad_frames, 0);
    for (unsigned k = 0; k < AX_NUM_ENCODERS; k++) {
        T_EQ(st->by_status[AX_ST_OK][k], samples); /* every reading of every slot OK */
    }
    T_EQ(st->ok_readings, samples * AX_NUM_ENCODERS);
    T_EQ(st->ok_mismatch, 0);  /* value = truth at capture, within one count */
    T_EQ(st->ok_unmatched, 0); /* age_us points at the real end of the request */
    T_CHECK(st->max_age_err_ns <= 2000u);
    T_EQ(bus_misuse(), 0);
    unsigned long long injected = 0;
    for (int k = 0; k < FAULT_COUNTERS; k++) {
        for (unsigned s = 0; s < AX_NUM_ENCODERS; s++) {
            injected += g_sim.faults.injected[k][s];
        }
    }
    T_EQ(injected, 0);
}

static void check_wrap(void)
{
    /* 30 virtual seconds at 115200 x 2 (~40 Hz): long enough for joint 1 to swing through 0. */
    struct sim_options o;
    sim_default_options(&o);
    o.samples = 1200;
    o.seed = 3;
    struct wrap_seen w = {0, 0};
    char err[256];
    T_CHECK(sim_setup(&o, err, sizeof err));
    g_sim.on_frame = on_frame;
    g_sim.on_frame_ctx = &w;
    T_EQ(sim_run_virtual(err, sizeof err), 0);
    T_CHECK(w.low > 0 && w.high > 0); /* readings on both sides of the encoder zero */
    T_EQ(g_sim.st.ok_mismatch, 0);    /* ... and each within one count of the truth */
}

static void check_can_log(void)
{
    char path[] = "/tmp/airexo-sim-can-XXXXXX";
    const int fd = mkstemp(path);
    T_CHECK(fd >= 0);
    close(fd);
    struct sim_options o;
    sim_default_options(&o);
    o.samples = 50;
    o.baud = 1000000;
    o.silence_us = 35;
    o.can_log = path;
    T_CHECK(run_virtual(&o));
    FILE *f = fopen(path, "r");
    T_CHECK(f != NULL);
    /* Every sample's 5 frames go out in order 0x100..0x104 (the run may end mid-sample).
     * Mailbox-full refusals are back-pressure the core retries, not losses. */
    unsigned lines = 0, headers = 0, bad = 0, order = 0;
    unsigned expect = AX_CAN_ID_BASE;
    char line[128];
    while (f && fgets(line, sizeof line, f)) {
        unsigned long sec, usec;
        unsigned id;
        char data[32];
        if (sscanf(line, "(%lu.%6lu) can0 %3X#%31s", &sec, &usec, &id, data) != 4 || strlen(data) != 16u) {
            bad++;
            continue;
        }
        order += id != expect;
        expect = id + 1u == AX_CAN_ID_BASE + AX_CAN_FRAMES_PER_SAMPLE ? AX_CAN_ID_BASE : id + 1u;
        headers += id == AX_CAN_ID_BASE;
        lines++;
    }
    if (f) {
        fclose(f);
    }
    unlink(path);
    T_EQ(bad, 0);
    T_EQ(order, 0);
    T_CHECK(headers >= 50u); /* one per sample at least (CAN also carries the final ones) */
    T_CHECK(lines >= (headers - 1u) * AX_CAN_FRAMES_PER_SAMPLE);
}

int main(void)
{
    run_layout(2, 115200, 0, AX_PROFILE_AIREXO, 300);   /* the device default layout */
    run_layout(2, 115200, 304, AX_PROFILE_AIREXO, 300); /* 3.5 characters of silence */
    run_layout(4, 1000000, 35, AX_PROFILE_AIREXO, 2000);
    run_layout(1, 1000000, 35, AX_PROFILE_BRT, 1000); /* 16 BRT encoders, 32-bit multi-turn */
    run_layout(2, 9600, 0, AX_PROFILE_BRT, 20);       /* slow bus: defaults stretch to 3.5 chars */
    check_wrap();
    check_can_log();
    return t_report("test_sim_clean");
}

/* Soak: every fault kind and bit errors at once for N samples (default 20000; `make
 * sim-soak` runs 10^6). Per slot, the readings the core marks non-OK equal exactly the
 * transactions a correct master must flag ("detectable"), and no OK reading is corrupted
 * or differs from the truth except frozen (stuck) ones. Host-link faults change only the host's
 * copy of the stream (bench/soak.py checks the host side). */
#define _POSIX_C_SOURCE 200809L
#include <stdlib.h>
#include <time.h>

#include "simtest.h"

int main(int argc, char **argv)
{
    const unsigned long long n = argc > 1 ? strtoull(argv[1], NULL, 10) : 20000ull;
    if (n == 0) {
        fprintf(stderr, "usage: test_sim_soak [SAMPLES > 0]\n");
        return 2;
    }
    struct sim_options o;
    sim_default_options(&o);
    o.baud = 1000000;
    o.silence_us = 35;
    o.n_buses = 4;
    o.samples = n;
    o.seed = 99;
    /* stuck: episodes of the default 3 s, a few per slot over 10^6 samples; the link faults hit
     * only the host's copy of the stream, so the core's own accounting below stays exact. */
    o.faults = "no_reply=0.004,bad_crc=0.004,wrong_id=0.004,truncated=0.004,exception=0.004,stuck=2e-5,"
               "bit_error=2e-5,link_bit_error=1e-6,link_drop=1e-6";
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    if (!run_virtual(&o)) {
        return 1;
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    const struct sim_stats *st = &g_sim.st;
    unsigned long long flagged = 0, overlap = 0, episodes = 0;
    for (unsigned s = 0; s < AX_NUM_ENCODERS; s++) {
        uint64_t not_ok = 0, injections = 0;
        for (int k = 0; k < AX_ST_COUNT; k++) {
            not_ok += k == AX_ST_OK ? 0u : st->by_status[k][s];
        }
        for (int k = 0; k < FAULT_BIT_ERROR; k++) {
            injections += k == FAULT_STUCK ? 0u : g_sim.faults.injected[k][s];
        }
        injections += g_sim.faults.injected[FAULT_BIT_ERROR][s];
        T_EQ(not_ok, g_sim.faults.injected[FAULT_DETECTABLE][s]);
        T_EQ(st->by_status[AX_ST_OK][s] + not_ok, n);
        flagged += not_ok;
        episodes += g_sim.faults.injected[FAULT_STUCK][s];
        overlap += injections - g_sim.faults.injected[FAULT_DETECTABLE][s];
    }
    T_CHECK(flagged > 0);
    T_CHECK(st->link_sample_frames[LINK_BIT_ERROR] + st->link_sample_frames[LINK_DROP] > 0);
    T_EQ(st->ok_corrupted, 0);
    T_EQ(st->ok_mismatch, 0);
    T_EQ(st->ok_unmatched, 0);
    T_EQ(st->seq_gaps, 0);
    T_EQ(st->bad_frames, 0);
    const double wall = (double)(t1.tv_sec - t0.tv_sec) + (double)(t1.tv_nsec - t0.tv_nsec) * 1e-9;
    printf("soak: %llu samples, %llu flagged readings (= detectable), %llu double-hit transactions, "
           "%llu stuck readings seen (%llu episodes), %llu + %llu sample frames hit on the link, %.1f virtual s in %.2f wall s (%.0f samples/s)\n",
           n, flagged, overlap, (unsigned long long)st->ok_stuck, episodes,
           (unsigned long long)st->link_sample_frames[LINK_BIT_ERROR], (unsigned long long)st->link_sample_frames[LINK_DROP],
           (double)g_sim.now_ns * 1e-9, wall, (double)n / wall);
    return t_report("test_sim_soak");
}

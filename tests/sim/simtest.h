/* Shared bits of the simulator tests: a failure counter and a virtual-run helper. */
#ifndef SIMTEST_H
#define SIMTEST_H

#include <stdio.h>

#include "sim.h"

static int t_failures;

#define T_CHECK(cond)                                                                  \
    do {                                                                               \
        if (!(cond)) {                                                                 \
            t_failures++;                                                              \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);   \
        }                                                                              \
    } while (0)

#define T_EQ(a, b)                                                                                          \
    do {                                                                                                    \
        long long a_ = (long long)(a), b_ = (long long)(b);                                                 \
        if (a_ != b_) {                                                                                     \
            t_failures++;                                                                                   \
            fprintf(stderr, "%s:%d: %s = %lld, expected %s = %lld\n", __FILE__, __LINE__, #a, a_, #b, b_); \
        }                                                                                                   \
    } while (0)

/* Sets up and runs a virtual-time simulation; false (and a message) if either step fails. */
static inline bool run_virtual(const struct sim_options *o)
{
    char err[256];
    if (!sim_setup(o, err, sizeof err)) {
        fprintf(stderr, "sim_setup: %s\n", err);
        return false;
    }
    const int rc = sim_run_virtual(err, sizeof err);
    sim_close_files();
    if (rc != 0) {
        fprintf(stderr, "sim_run_virtual: %s\n", err);
        return false;
    }
    return true;
}

/* The bus-level signs that the core misused a bus (all must be 0 for a correct core). */
static inline unsigned long long bus_misuse(void)
{
    unsigned long long n = 0;
    for (unsigned b = 0; b < AX_MAX_BUSES; b++) {
        const struct sim_uart *u = &g_sim.uart[b];
        const struct encsim_stats *e = &g_sim.bus[b].stats;
        n += u->rx_overrun + u->rx_while_driving + u->tx_no_driver + u->baud_mismatch;
        n += e->collisions + e->short_silence + e->bad_requests + e->unknown_id;
    }
    return n;
}

static inline int t_report(const char *name)
{
    if (t_failures) {
        fprintf(stderr, "%s: %d check(s) failed\n", name, t_failures);
        return 1;
    }
    printf("%s: ok\n", name);
    return 0;
}

#endif

/* Virtual time is deterministic: the same options and seed give the same host-link bytes
 * (the capture a replay transport reads), with faults on; another seed gives other bytes. */
#define _POSIX_C_SOURCE 200809L /* mkstemp */
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "simtest.h"

static size_t capture(uint64_t seed, const char *faults, uint8_t *buf, size_t max)
{
    char path[] = "/tmp/airexo-sim-cap-XXXXXX";
    const int fd = mkstemp(path);
    if (fd < 0) {
        t_failures++;
        return 0;
    }
    close(fd);
    struct sim_options o;
    sim_default_options(&o);
    o.baud = 1000000;
    o.silence_us = 35;
    o.n_buses = 4;
    o.samples = 400;
    o.seed = seed;
    o.faults = faults;
    o.capture = path;
    size_t n = 0;
    if (run_virtual(&o)) {
        FILE *f = fopen(path, "rb");
        if (f) {
            n = fread(buf, 1, max, f);
            T_CHECK(fgetc(f) == EOF); /* buffer big enough for the whole capture */
            fclose(f);
        }
    } else {
        t_failures++;
    }
    unlink(path);
    return n;
}

static uint8_t a[200000], b[200000];

int main(void)
{
    const char *f = "bit_error=0.0005,no_reply=0.01,stuck=0.05,truncated=0.01";
    const size_t na = capture(42, f, a, sizeof a);
    const size_t nb = capture(42, f, b, sizeof b);
    T_CHECK(na > 400u * 90u); /* at least the 400 samples' frames */
    T_EQ(na, nb);
    T_CHECK(na == nb && memcmp(a, b, na) == 0);
    const size_t nc = capture(43, f, b, sizeof b);
    T_CHECK(nc != na || memcmp(a, b, na) != 0);
    /* The capture ends with the last counted sample's delimiter. */
    T_CHECK(na > 0 && a[na - 1] == 0x00);
    return t_report("test_sim_determinism");
}

/* airexo-sim: the firmware core on a simulated board. Command line in README.md. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim.h"

static const char k_usage[] =
    "usage: airexo-sim --realtime [--pty-link PATH] [options]\n"
    "       airexo-sim --virtual --samples N [--capture FILE] [--can-log FILE] [--truth FILE] [--json] [options]\n"
    "options: --buses N --baud B --silence-us U --timeout-us U --latency-us U --loop-us U --seed S\n"
    "         --faults SPEC --report FILE --clock-offset-us X --drift-ppm P --profile airexo|brt\n"
    "         --rate HZ --seconds T\n"
    "faults:  kind=rate or kind@slot=rate, comma separated; kinds: no_reply bad_crc wrong_id\n"
    "         truncated exception stuck (per request) bit_error (per bit); stuck_s=SECONDS (episode\n"
    "         length); host link, no @slot: link_bit_error (per bit) link_drop (per byte)\n";

static void on_signal(int sig)
{
    (void)sig;
    g_sim_stop = 1;
}

static int bad(const char *opt, const char *val, const char *what)
{
    fprintf(stderr, "airexo-sim: %s: '%s' is not %s\n", opt, val ? val : "", what);
    return 2;
}

static bool parse_u64(const char *v, uint64_t max, uint64_t *out)
{
    if (v == NULL || *v == '\0' || *v == '-') {
        return false;
    }
    char *end = NULL;
    errno = 0;
    const unsigned long long x = strtoull(v, &end, 0);
    if (errno != 0 || *end != '\0' || x > max) {
        return false;
    }
    *out = x;
    return true;
}

static bool parse_double(const char *v, double *out)
{
    if (v == NULL || *v == '\0') {
        return false;
    }
    char *end = NULL;
    errno = 0;
    *out = strtod(v, &end);
    return errno == 0 && *end == '\0';
}

int main(int argc, char **argv)
{
    struct sim_options o;
    sim_default_options(&o);
    int mode = 0; /* 1 realtime, 2 virtual */
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = NULL;
        char name[40];
        const char *eq = strchr(a, '=');
        if (strncmp(a, "--", 2) == 0 && eq != NULL && (size_t)(eq - a) < sizeof name) {
            memcpy(name, a, (size_t)(eq - a));
            name[eq - a] = '\0';
            v = eq + 1;
            a = name;
        }
        /* Flags without a value first. */
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(k_usage, stdout);
            return 0;
        }
        if (strcmp(a, "--realtime") == 0 || strcmp(a, "--virtual") == 0 || strcmp(a, "--json") == 0) {
            if (v != NULL) {
                fprintf(stderr, "airexo-sim: %s takes no value\n", a);
                return 2;
            }
            if (strcmp(a, "--json") == 0) {
                o.json = true;
            } else {
                const int m = a[2] == 'r' ? 1 : 2;
                if (mode != 0 && mode != m) {
                    fprintf(stderr, "airexo-sim: --realtime and --virtual exclude each other; pick one\n");
                    return 2;
                }
                mode = m;
            }
            continue;
        }
        if (strncmp(a, "--", 2) != 0) {
            fprintf(stderr, "airexo-sim: unexpected argument '%s'; options start with --, see --help\n", a);
            return 2;
        }
        static const char *const k_valued[] = {
            "--pty-link", "--buses", "--baud", "--silence-us", "--timeout-us", "--latency-us", "--loop-us",
            "--seed", "--faults", "--report", "--clock-offset-us", "--drift-ppm", "--profile", "--rate",
            "--seconds", "--samples", "--capture", "--can-log", "--truth",
        };
        bool known = false;
        for (size_t j = 0; j < sizeof k_valued / sizeof k_valued[0]; j++) {
            known = known || strcmp(a, k_valued[j]) == 0;
        }
        if (!known) {
            fprintf(stderr, "airexo-sim: unknown option %s, see --help\n", a);
            return 2;
        }
        if (v == NULL) {
            if (i + 1 >= argc) {
                fprintf(stderr, "airexo-sim: %s needs a value, see --help\n", a);
                return 2;
            }
            v = argv[++i];
        }
        uint64_t u = 0;
        double d = 0.0;
        if (strcmp(a, "--pty-link") == 0) {
            o.pty_link = v;
        } else if (strcmp(a, "--buses") == 0) {
            if (!parse_u64(v, AX_MAX_BUSES, &u) || u == 0 || AX_NUM_ENCODERS % u != 0) {
                return bad(a, v, "1, 2 or 4 (the 16 encoders are split evenly)");
            }
            o.n_buses = (unsigned)u;
        } else if (strcmp(a, "--baud") == 0) {
            if (!parse_u64(v, AX_MAX_BAUD, &u) || u == 0) {
                return bad(a, v, "a baud rate in 1..10000000");
            }
            o.baud = (uint32_t)u;
        } else if (strcmp(a, "--silence-us") == 0) {
            if (!parse_u64(v, 65535u, &u) || u == 0) {
                return bad(a, v, "a silence in 1..65535 us");
            }
            o.silence_us = (uint32_t)u;
        } else if (strcmp(a, "--timeout-us") == 0) {
            if (!parse_u64(v, 65535u, &u) || u == 0) {
                return bad(a, v, "a timeout in 1..65535 us");
            }
            o.timeout_us = (uint32_t)u;
        } else if (strcmp(a, "--latency-us") == 0) {
            if (!parse_u64(v, 1000000u, &u)) {
                return bad(a, v, "a latency in 0..1000000 us");
            }
            o.latency_us = (uint32_t)u;
        } else if (strcmp(a, "--loop-us") == 0) {
            if (!parse_u64(v, 100000u, &u) || u == 0) {
                return bad(a, v, "a loop time in 1..100000 us");
            }
            o.loop_us = (uint32_t)u;
        } else if (strcmp(a, "--seed") == 0) {
            if (!parse_u64(v, UINT64_MAX, &u)) {
                return bad(a, v, "an unsigned integer");
            }
            o.seed = u;
        } else if (strcmp(a, "--faults") == 0) {
            o.faults = v;
        } else if (strcmp(a, "--report") == 0) {
            o.report = v;
        } else if (strcmp(a, "--clock-offset-us") == 0) {
            char *end = NULL;
            errno = 0;
            const long long x = strtoll(v, &end, 0);
            if (errno != 0 || *v == '\0' || *end != '\0') {
                return bad(a, v, "an integer number of microseconds");
            }
            o.clock_offset_us = x;
        } else if (strcmp(a, "--drift-ppm") == 0) {
            if (!parse_double(v, &d) || d < -100000.0 || d > 100000.0) {
                return bad(a, v, "a drift in -100000..100000 ppm");
            }
            o.drift_ppm = d;
        } else if (strcmp(a, "--profile") == 0) {
            if (strcmp(v, "airexo") == 0) {
                o.profile = AX_PROFILE_AIREXO;
            } else if (strcmp(v, "brt") == 0) {
                o.profile = AX_PROFILE_BRT;
            } else {
                return bad(a, v, "airexo or brt");
            }
        } else if (strcmp(a, "--rate") == 0) {
            if (!parse_u64(v, 65535u, &u)) {
                return bad(a, v, "a rate in Hz (0 = one sample per sweep)");
            }
            o.rate_hz = (uint32_t)u;
        } else if (strcmp(a, "--seconds") == 0) {
            if (!parse_double(v, &d) || !(d > 0.0)) {
                return bad(a, v, "a positive number of seconds");
            }
            o.seconds = d;
        } else if (strcmp(a, "--samples") == 0) {
            if (!parse_u64(v, UINT32_MAX, &u) || u == 0) {
                return bad(a, v, "a sample count in 1..4294967295");
            }
            o.samples = u;
        } else if (strcmp(a, "--capture") == 0) {
            o.capture = v;
        } else if (strcmp(a, "--can-log") == 0) {
            o.can_log = v;
        } else if (strcmp(a, "--truth") == 0) {
            o.truth = v;
        } else {
            fprintf(stderr, "airexo-sim: unknown option %s, see --help\n", a);
            return 2;
        }
    }
    if (mode == 0) {
        fprintf(stderr, "airexo-sim: give --realtime (pty) or --virtual --samples N, see --help\n");
        return 2;
    }
    o.realtime = mode == 1;
    if (!o.realtime && o.samples == 0) {
        fprintf(stderr, "airexo-sim: --virtual needs --samples N (how many samples to run)\n");
        return 2;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    char err[256];
    if (!sim_setup(&o, err, sizeof err)) {
        fprintf(stderr, "airexo-sim: %s\n", err);
        return 2;
    }
    err[0] = '\0';
    const int rc = o.realtime ? sim_run_realtime(err, sizeof err) : sim_run_virtual(err, sizeof err);
    if (rc != 0) {
        fprintf(stderr, "airexo-sim: %s\n", err);
    }
    sim_close_files();
    if (o.report != NULL && !sim_write_report(o.report)) {
        fprintf(stderr, "airexo-sim: --report: cannot write '%s'\n", o.report);
        return rc ? rc : 1;
    }
    if (o.json && rc != 2) {
        sim_write_json(stdout);
    }
    return rc;
}

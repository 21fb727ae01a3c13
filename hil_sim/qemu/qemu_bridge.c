/*
 * airexo-qemu-bridge: firmware-in-the-loop on the unmodified ARM image.
 *
 * Runs qemu-system-arm -M netduinoplus2 with the ELF, its USART1 (host link) relayed to a
 * pty for `airexo-host stream --port`, and USART2.. (the RS-485 buses) connected to the
 * simulated encoder slaves of hil_sim/ (encoder_sim.h, motion.h, faults.h: the same world
 * the native sim uses). QEMU's USARTs have no baud timing, so the bridge puts each request
 * byte on a virtual wire at the bus baud (one character after the previous one, or on
 * arrival if the line was idle) and hands reply bytes to QEMU when their stop bit ends, on
 * the host's monotonic clock — the same real time the firmware's SysTick follows in QEMU.
 *
 * QEMU drops bytes that reach a USART before the firmware sets UE|RE, so the encoder side
 * stays silent until the firmware's first frame (DEVICE_INFO at boot) has come out of the
 * host link. Every capture (request a slave answered) goes to --captures as CSV, for the
 * test to compare the decoded stream with; --report gets the injected-fault counts.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "airexo_proto.h"
#include "device.h"
#include "encoder_sim.h"
#include "faults.h"
#include "motion.h"

#define N_SERIAL 5 /* USART1 (host) + USART2, USART3, UART4, UART5 (buses 0..3) */

static volatile sig_atomic_t g_stop;
static void on_signal(int sig) { (void)sig; g_stop = 1; }

static uint64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

static int listen_local(int *port)
{
    int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    socklen_t len = sizeof a;
    if (fd < 0 || bind(fd, (struct sockaddr *)&a, sizeof a) != 0 || listen(fd, 1) != 0 ||
        getsockname(fd, (struct sockaddr *)&a, &len) != 0) {
        return -1;
    }
    *port = ntohs(a.sin_port);
    return fd;
}

/* Accept with a deadline: QEMU connects to each chardev while it starts. */
static int accept_by(int lfd, uint64_t deadline_ns)
{
    while (now_ns() < deadline_ns && !g_stop) {
        struct pollfd p = {.fd = lfd, .events = POLLIN};
        if (poll(&p, 1, 100) > 0) {
            int fd = accept4(lfd, NULL, NULL, SOCK_CLOEXEC | SOCK_NONBLOCK);
            int one = 1;
            if (fd >= 0) {
                (void)setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
            }
            return fd;
        }
    }
    return -1;
}

static void usage(void)
{
    fputs("usage: airexo-qemu-bridge --elf FILE [--qemu PROG] [--seconds T] [--seed S] [--faults SPEC]\n"
          "         [--buses N] [--latency-us U] [--pty-link PATH] [--captures FILE] [--report FILE]\n",
          stderr);
}

static bool write_all(int fd, const uint8_t *b, size_t n)
{
    uint64_t deadline = now_ns() + 1000000000u; /* a reader that stalls 1 s is gone */
    while (n > 0) {
        ssize_t w = write(fd, b, n);
        if (w > 0) {
            b += w;
            n -= (size_t)w;
        } else if (w < 0 && (errno == EAGAIN || errno == EINTR) && now_ns() < deadline) {
            struct pollfd p = {.fd = fd, .events = POLLOUT};
            (void)poll(&p, 1, 10);
        } else {
            return false;
        }
    }
    return true;
}

int main(int argc, char **argv)
{
    const char *elf = NULL, *qemu = "qemu-system-arm", *faults_spec = NULL, *pty_link = NULL;
    const char *captures_path = NULL, *report_path = NULL;
    double seconds = 0;
    uint64_t seed = 1;
    unsigned n_buses = 2, latency_us = 100;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (v == NULL) {
            usage();
            return 2;
        }
        i++;
        if (!strcmp(a, "--elf")) elf = v;
        else if (!strcmp(a, "--qemu")) qemu = v;
        else if (!strcmp(a, "--seconds")) seconds = atof(v);
        else if (!strcmp(a, "--seed")) seed = strtoull(v, NULL, 0);
        else if (!strcmp(a, "--faults")) faults_spec = v;
        else if (!strcmp(a, "--buses")) n_buses = (unsigned)atoi(v);
        else if (!strcmp(a, "--latency-us")) latency_us = (unsigned)atoi(v);
        else if (!strcmp(a, "--pty-link")) pty_link = v;
        else if (!strcmp(a, "--captures")) captures_path = v;
        else if (!strcmp(a, "--report")) report_path = v;
        else {
            usage();
            return 2;
        }
    }
    if (elf == NULL || n_buses < 1 || n_buses > 4 || AX_NUM_ENCODERS % n_buses != 0) {
        usage();
        return 2;
    }

    /* The world: the firmware's default layout (device.h), buses of 16 / n encoders, ids
     * from 1, slot = position in the 16. The default is 2 buses of 8 at 115200. */
    static struct motion motion;
    static struct faults faults;
    static struct encsim_bus bus[AX_MAX_BUSES];
    char err[160];
    if (!faults_parse(&faults, faults_spec, seed, err, sizeof err)) {
        fprintf(stderr, "airexo-qemu-bridge: --faults: %s\n", err);
        return 2;
    }
    motion_init(&motion, seed);
    const unsigned per_bus = AX_NUM_ENCODERS / n_buses;
    for (unsigned b = 0; b < n_buses; b++) {
        encsim_init(&bus[b], DEVICE_DEFAULT_BAUD, (uint64_t)latency_us * 1000u, &motion, &faults);
        for (unsigned k = 0; k < per_bus; k++) {
            (void)encsim_add_slave(&bus[b], (uint8_t)(k + 1u), AX_PROFILE_AIREXO, (uint8_t)(b * per_bus + k));
        }
    }
    FILE *cap = captures_path ? fopen(captures_path, "w") : NULL;
    if (captures_path && !cap) {
        fprintf(stderr, "airexo-qemu-bridge: cannot write %s\n", captures_path);
        return 2;
    }
    if (cap) {
        fputs("slot,t_ns,truth,sent,fault\n", cap);
    }

    /* pty for the host: keep the slave open too, so the master never sees EIO between
     * clients, and make it raw (the link carries binary COBS frames). */
    int ptm = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (ptm < 0 || grantpt(ptm) != 0 || unlockpt(ptm) != 0) {
        perror("airexo-qemu-bridge: pty");
        return 1;
    }
    const char *pts = ptsname(ptm);
    int pts_fd = open(pts, O_RDWR | O_NOCTTY | O_CLOEXEC);
    struct termios tio;
    if (pts_fd < 0 || tcgetattr(pts_fd, &tio) != 0) {
        perror("airexo-qemu-bridge: pty slave");
        return 1;
    }
    cfmakeraw(&tio);
    (void)tcsetattr(pts_fd, TCSANOW, &tio);
    (void)fcntl(ptm, F_SETFL, O_NONBLOCK);
    if (pty_link) {
        (void)unlink(pty_link);
        if (symlink(pts, pty_link) != 0) {
            perror("airexo-qemu-bridge: --pty-link");
            return 1;
        }
    }

    int lfd[N_SERIAL], port[N_SERIAL], sfd[N_SERIAL];
    char serial_arg[N_SERIAL][64];
    for (unsigned i = 0; i < N_SERIAL; i++) {
        sfd[i] = -1;
        lfd[i] = -1;
        if (i <= n_buses) {
            if ((lfd[i] = listen_local(&port[i])) < 0) {
                perror("airexo-qemu-bridge: socket");
                return 1;
            }
            /* nodelay: Nagle's algorithm would hold QEMU's one-byte writes for ~40 ms */
            snprintf(serial_arg[i], sizeof serial_arg[i], "tcp:127.0.0.1:%d,nodelay=on", port[i]);
        } else {
            snprintf(serial_arg[i], sizeof serial_arg[i], "null");
        }
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);

    pid_t qpid = fork();
    if (qpid == 0) {
        char *qargv[32];
        int n = 0;
        qargv[n++] = (char *)qemu;
        qargv[n++] = "-M";
        qargv[n++] = "netduinoplus2";
        qargv[n++] = "-display";
        qargv[n++] = "none";
        qargv[n++] = "-monitor";
        qargv[n++] = "none";
        qargv[n++] = "-kernel";
        qargv[n++] = (char *)elf;
        for (unsigned i = 0; i < N_SERIAL; i++) {
            qargv[n++] = "-serial";
            qargv[n++] = serial_arg[i];
        }
        qargv[n] = NULL;
        execvp(qemu, qargv);
        perror("airexo-qemu-bridge: exec qemu");
        _exit(127);
    }
    uint64_t deadline = now_ns() + 10000000000u;
    for (unsigned i = 0; i <= n_buses; i++) {
        if ((sfd[i] = accept_by(lfd[i], deadline)) < 0) {
            fprintf(stderr, "airexo-qemu-bridge: QEMU did not connect serial%u\n", i);
            kill(qpid, SIGTERM);
            waitpid(qpid, NULL, 0);
            return 1;
        }
    }
    printf("pty: %s\n", pts);
    fflush(stdout);

    const uint64_t t0 = now_ns();
    const uint64_t end = seconds > 0 ? t0 + (uint64_t)(seconds * 1e9) : UINT64_MAX;
    bool armed = false; /* firmware has spoken: its USARTs are listening */
    uint64_t wire_free[AX_MAX_BUSES] = {0};
    unsigned req_pos[AX_MAX_BUSES] = {0};
    unsigned seen[AX_NUM_ENCODERS] = {0};
    uint64_t host_bytes = 0, bus_bytes_in = 0, bus_bytes_out = 0;
    int rc = 0;
    while (!g_stop && now_ns() < end) {
        uint64_t t = now_ns() - t0;
        uint64_t next = UINT64_MAX;
        for (unsigned b = 0; b < n_buses; b++) {
            uint64_t e = encsim_next_event(&bus[b]);
            next = e < next ? e : next;
        }
        uint64_t wait_ns = 20000000u; /* wake at the next reply byte, at least every 20 ms */
        if (next != UINT64_MAX) {
            wait_ns = next <= t ? 0 : (next - t < wait_ns ? next - t : wait_ns);
        }
        struct timespec wait_ts = {(time_t)(wait_ns / 1000000000u), (long)(wait_ns % 1000000000u)};
        struct pollfd pf[N_SERIAL + 1];
        unsigned np = 0;
        for (unsigned i = 0; i <= n_buses; i++) {
            pf[np++] = (struct pollfd){.fd = sfd[i], .events = POLLIN};
        }
        pf[np++] = (struct pollfd){.fd = ptm, .events = POLLIN};
        if (ppoll(pf, np, &wait_ts, NULL) < 0 && errno != EINTR) {
            rc = 1;
            break;
        }
        uint8_t buf[512];
        ssize_t n;
        /* host link: firmware -> pty */
        if (pf[0].revents & (POLLIN | POLLHUP)) {
            n = read(sfd[0], buf, sizeof buf);
            if (n == 0) {
                fprintf(stderr, "airexo-qemu-bridge: QEMU closed the host link\n");
                rc = 1;
                break;
            }
            if (n > 0) {
                host_bytes += (uint64_t)n;
                if (!armed && memchr(buf, 0, (size_t)n) != NULL) {
                    armed = true; /* the first delimiter: a whole frame is out */
                    faults.enabled = true;
                }
                (void)write_all(ptm, buf, (size_t)n);
            }
        }
        /* pty -> firmware (commands); EIO just means no client has the pty open */
        if (pf[np - 1].revents & POLLIN) {
            n = read(ptm, buf, sizeof buf);
            if (n > 0) {
                (void)write_all(sfd[0], buf, (size_t)n);
            }
        }
        t = now_ns() - t0;
        for (unsigned b = 0; b < n_buses; b++) {
            if (pf[1 + b].revents & (POLLIN | POLLHUP)) {
                n = read(sfd[1 + b], buf, sizeof buf);
                if (n == 0) {
                    g_stop = 1;
                }
                if (getenv("AIREXO_BRIDGE_TRACE") && n > 0) {
                    fprintf(stderr, "bus%u t=%llu us:", b, (unsigned long long)(t / 1000u));
                    for (ssize_t k = 0; k < n; k++) {
                        fprintf(stderr, " %02x", buf[k]);
                    }
                    fputc('\n', stderr);
                }
                for (ssize_t k = 0; armed && k < n; k++) {
                    /* QEMU hands a frame's bytes over tens of µs to ms apart (no baud
                     * timing, and the host is shared), so gaps say nothing about frame
                     * ends. The firmware only sends 8-byte FC03 requests: each request's
                     * first byte starts on arrival (or when the wire is free), the other
                     * seven follow it back to back. */
                    uint64_t start = wire_free[b];
                    if (req_pos[b] == 0 && t > start) {
                        start = t;
                    }
                    req_pos[b] = (req_pos[b] + 1u) % 8u;
                    wire_free[b] = start + bus[b].char_ns;
                    encsim_master_byte(&bus[b], buf[k], wire_free[b]);
                    bus_bytes_in++;
                }
            }
            /* A reply goes to QEMU whole once its first byte is due: the emulated USART
             * takes one byte per read of DR anyway, and fewer wake-ups leave the shared
             * CPU to QEMU. (No encsim_advance: requests are framed by length above.) */
            uint8_t rb;
            uint64_t rt;
            size_t m = 0;
            uint64_t horizon = t;
            while (m < sizeof buf && encsim_take_reply(&bus[b], horizon, &rb, &rt)) {
                buf[m++] = rb;
                horizon = t + ENCSIM_MAX_FRAME * bus[b].char_ns;
            }
            if (m > 0) {
                if (getenv("AIREXO_BRIDGE_TRACE")) {
                    fprintf(stderr, "bus%u t=%llu us: reply %zu bytes\n", b, (unsigned long long)(t / 1000u), m);
                }
                (void)write_all(sfd[1 + b], buf, m);
                bus_bytes_out += m;
            }
            for (unsigned k = 0; cap && k < bus[b].n_slaves; k++) {
                unsigned slot = bus[b].slave[k].slot;
                for (; seen[slot] < bus[b].history_n[slot]; seen[slot]++) {
                    const struct encsim_capture *c = &bus[b].history[slot][seen[slot] % ENCSIM_HISTORY];
                    fprintf(cap, "%u,%llu,%u,%u,%d\n", slot, (unsigned long long)c->t_ns, c->truth, c->sent,
                            c->fault);
                }
            }
        }
    }
    kill(qpid, SIGTERM);
    waitpid(qpid, NULL, 0);
    if (cap) {
        fclose(cap);
    }
    if (report_path) {
        FILE *r = fopen(report_path, "w");
        if (r) {
            fprintf(r, "{\"armed\": %s, \"host_bytes\": %llu, \"bus_bytes_in\": %llu, \"bus_bytes_out\": %llu,\n",
                    armed ? "true" : "false", (unsigned long long)host_bytes, (unsigned long long)bus_bytes_in,
                    (unsigned long long)bus_bytes_out);
            fputs(" \"injected\": {", r);
            for (int k = 0; k < FAULT_COUNTERS; k++) {
                fprintf(r, "%s\"%s\": [", k ? ", " : "", fault_name(k));
                for (unsigned s = 0; s < AX_NUM_ENCODERS; s++) {
                    fprintf(r, "%s%u", s ? ", " : "", faults.injected[k][s]);
                }
                fputs("]", r);
            }
            fputs("},\n \"requests\": [", r);
            for (unsigned b = 0; b < n_buses; b++) {
                fprintf(r, "%s%u", b ? ", " : "", bus[b].stats.requests);
            }
            fputs("],\n \"bus_stats\": [", r);
            for (unsigned b = 0; b < n_buses; b++) {
                const struct encsim_stats *st = &bus[b].stats;
                fprintf(r, "%s{\"requests\": %u, \"bad_requests\": %u, \"unknown_id\": %u, \"replies\": %u, "
                        "\"collisions\": %u, \"short_silence\": %u}", b ? ", " : "", st->requests, st->bad_requests,
                        st->unknown_id, st->replies, st->collisions, st->short_silence);
            }
            fputs("]}\n", r);
            fclose(r);
        }
    }
    if (pty_link) {
        (void)unlink(pty_link);
    }
    close(pts_fd);
    return rc;
}

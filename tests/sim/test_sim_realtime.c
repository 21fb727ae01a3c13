/* Real-time mode as the host uses it: one "PTY <path>" line, the slave opened like a
 * USB-serial adapter streams valid frames with increasing seq; a host that stops reading
 * does not stall the sim (the core drops samples: seq gaps); SIGTERM ends it with exit 0
 * and the --report JSON written; the --pty-link symlink exists while it runs. Host-link
 * faults reach the pty: lost bytes show as bad frames there, no more than the sim counts. */
#define _GNU_SOURCE
#include <stdlib.h>
#include <sys/stat.h>
#include <termios.h>
#include <time.h>

#include "protocol.h"
#include "spawn.h"

static int failures;
#define CHECK(c)                                                               \
    do {                                                                       \
        if (!(c)) {                                                            \
            failures++;                                                        \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #c); \
        }                                                                      \
    } while (0)

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

struct reader {
    uint8_t acc[AX_MAX_WIRE + 4];
    size_t len;
    unsigned samples, bad, gaps;
    uint32_t last_seq;
    bool have_seq;
};

static void read_for(int fd, struct reader *r, double seconds)
{
    const double end = now_s() + seconds;
    while (now_s() < end) {
        uint8_t buf[4096];
        const ssize_t n = read(fd, buf, sizeof buf);
        if (n <= 0) {
            usleep(2000);
            continue;
        }
        for (ssize_t i = 0; i < n; i++) {
            if (buf[i] != 0) {
                if (r->len < sizeof r->acc) {
                    r->acc[r->len++] = buf[i];
                }
                continue;
            }
            uint8_t body[AX_MAX_BODY];
            struct ax_frame f;
            struct ax_sample s;
            if (r->len && ax_wire_decode(r->acc, r->len, body, &f) == AX_FRAME_OK) {
                if (f.type == AX_MSG_SAMPLE && ax_sample_decode(f.payload, f.len, &s)) {
                    if (r->have_seq && s.seq != r->last_seq + 1u) {
                        r->gaps++;
                    }
                    CHECK(!r->have_seq || s.seq > r->last_seq);
                    r->last_seq = s.seq;
                    r->have_seq = true;
                    r->samples++;
                }
            } else if (r->len) {
                r->bad++;
            }
            r->len = 0;
        }
    }
}

static unsigned long long json_after(const char *buf, const char *key)
{
    const char *p = strstr(buf, key);
    return p ? strtoull(p + strlen(key), NULL, 10) : 0ull;
}

static void link_faults(const char *sim)
{
    char report[] = "/tmp/airexo-sim-report-XXXXXX";
    close(mkstemp(report));
    char *a[] = {(char *)sim, "--realtime", "--baud", "1000000", "--silence-us", "35", "--seconds", "20",
                 "--faults", "link_drop=0.002", "--report", report, NULL};
    int o = -1, e = -1;
    const pid_t pid = spawn(a, &o, &e);
    char line[256];
    size_t n = 0;
    while (n + 1 < sizeof line && read(o, &line[n], 1) == 1 && line[n] != '\n') {
        n++;
    }
    line[n] = '\0';
    CHECK(strncmp(line, "PTY /dev/", 9) == 0);
    const int fd = open(line + 4, O_RDWR | O_NOCTTY | O_NONBLOCK);
    CHECK(fd >= 0);
    struct termios t;
    if (fd >= 0 && tcgetattr(fd, &t) == 0) {
        cfmakeraw(&t);
        tcsetattr(fd, TCSANOW, &t);
    }
    struct reader r;
    memset(&r, 0, sizeof r);
    read_for(fd, &r, 1.5);
    kill(pid, SIGTERM);
    waitpid(pid, NULL, 0);
    FILE *f = fopen(report, "r");
    char buf[16384] = {0};
    if (f) {
        buf[fread(buf, 1, sizeof buf - 1, f)] = '\0';
        fclose(f);
    }
    const char *lk = strstr(buf, "\"link_drop\": {");
    const unsigned long long hit = lk ? json_after(lk, "\"sample_frames\": ") : 0;
    const unsigned long long other = json_after(buf, "\"other_frames\": ");
    CHECK(r.samples >= 50u);
    CHECK(r.bad > 0u);                     /* ~17 % of frames lose a byte on the way */
    CHECK(r.bad <= hit + other);           /* and only those: each hit frame spoils at most one */
    unlink(report);
    if (fd >= 0) {
        close(fd);
    }
    close(o);
    close(e);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: test_sim_realtime PATH-TO-airexo-sim\n");
        return 2;
    }
    char report[] = "/tmp/airexo-sim-report-XXXXXX";
    close(mkstemp(report));
    char link[64];
    snprintf(link, sizeof link, "/tmp/airexo-sim-link-%d", (int)getpid());
    char *a[] = {argv[1], "--realtime", "--baud", "1000000", "--silence-us", "35", "--buses", "4", "--seconds", "20",
                 "--faults", "no_reply=0.01", "--report", report, "--pty-link", link, NULL};
    int o = -1, e = -1;
    const pid_t pid = spawn(a, &o, &e);
    char line[256];
    size_t n = 0;
    while (n + 1 < sizeof line && read(o, &line[n], 1) == 1 && line[n] != '\n') {
        n++;
    }
    line[n] = '\0';
    CHECK(strncmp(line, "PTY /dev/", 9) == 0);
    const char *path = line + 4;
    struct stat st;
    CHECK(lstat(link, &st) == 0 && S_ISLNK(st.st_mode));
    const int fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK);
    CHECK(fd >= 0);
    struct termios t;
    if (fd >= 0 && tcgetattr(fd, &t) == 0) {
        cfmakeraw(&t);
        tcsetattr(fd, TCSANOW, &t);
    }
    struct reader r;
    memset(&r, 0, sizeof r);
    read_for(fd, &r, 1.0);
    /* Bound is ~877 Hz; on 2 shared cores with 200 us sleeps expect far fewer, but a stream. */
    CHECK(r.samples >= 50u);
    CHECK(r.bad == 0u);
    const unsigned before = r.samples;
    const unsigned gaps0 = r.gaps;
    sleep(2); /* a host that does not read: pty and the 4 KiB link buffer fill up */
    CHECK(waitpid(pid, NULL, WNOHANG) == 0); /* still running, not blocked or dead */
    read_for(fd, &r, 1.0);
    CHECK(r.samples > before + 20u); /* streaming resumed */
    CHECK(r.gaps > gaps0);           /* samples were dropped (counted by the core), not queued */
    kill(pid, SIGTERM);
    int status = 0;
    waitpid(pid, &status, 0);
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    CHECK(lstat(link, &st) != 0); /* link removed on exit */
    FILE *f = fopen(report, "r");
    char buf[8192] = {0};
    if (f) {
        const size_t got = fread(buf, 1, sizeof buf - 1, f);
        buf[got] = '\0';
        fclose(f);
    }
    CHECK(strncmp(buf, "{\"samples\": ", 12) == 0 && strstr(buf, "\"snapshots\": [") && strstr(buf, "\"no_reply\": ["));
    unlink(report);
    if (fd >= 0) {
        close(fd);
    }
    link_faults(argv[1]);
    char err[4096];
    slurp(e, err, sizeof err);
    if (err[0]) {
        fprintf(stderr, "sim stderr: %s\n", err);
    }
    if (failures) {
        fprintf(stderr, "test_sim_realtime: %d failure(s)\n", failures);
        return 1;
    }
    printf("test_sim_realtime: ok (%u samples read)\n", r.samples);
    return 0;
}

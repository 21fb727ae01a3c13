/* airexo-sim's command line: bad input gets one line on stderr naming the option, exit 2;
 * a good virtual run prints a JSON summary and exits 0. */
#include "spawn.h"

static int failures;

static void expect_refusal(const char *sim, const char *a1, const char *a2, const char *a3, const char *needle)
{
    char *argv[] = {(char *)sim, (char *)a1, (char *)a2, (char *)a3, NULL};
    int o = -1, e = -1;
    const pid_t pid = spawn(argv, &o, &e);
    char out[4096], err[4096];
    slurp(o, out, sizeof out);
    slurp(e, err, sizeof err);
    int status = 0;
    waitpid(pid, &status, 0);
    const char *nl = strchr(err, '\n');
    const bool one_line = nl != NULL && nl[1] == '\0';
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 2 || !one_line || strstr(err, needle) == NULL || out[0]) {
        failures++;
        fprintf(stderr, "refusal of %s %s %s: status %d, stderr '%s', stdout '%s' (wanted '%s')\n", a1,
                a2 ? a2 : "", a3 ? a3 : "", status, err, out, needle);
    }
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: test_sim_cli PATH-TO-airexo-sim\n");
        return 2;
    }
    const char *sim = argv[1];
    expect_refusal(sim, "--virtual", "--baud", "abc", "--baud: 'abc'");
    expect_refusal(sim, "--virtual", "--buses", "3", "--buses: '3'");
    expect_refusal(sim, "--virtual", "--samples=5", "--faults=bogus=1", "unknown kind 'bogus'");
    expect_refusal(sim, "--virtual", "--profile", "xyz", "--profile: 'xyz'");
    expect_refusal(sim, "--virtual", "--frobnicate", NULL, "unknown option --frobnicate");
    expect_refusal(sim, "--virtual", NULL, NULL, "--samples");
    expect_refusal(sim, "--samples", "5", NULL, "--realtime");
    expect_refusal(sim, "--virtual", "--realtime", NULL, "exclude each other");
    /* The firmware's own validation refuses a silence under 3.5 characters. */
    {
        char *a[] = {(char *)sim, "--virtual", "--samples", "5", "--baud", "1000000", "--silence-us", "10", NULL};
        int o = -1, e = -1;
        const pid_t pid = spawn(a, &o, &e);
        char out[4096], err[4096];
        slurp(o, out, sizeof out);
        slurp(e, err, sizeof err);
        int status = 0;
        waitpid(pid, &status, 0);
        if (!WIFEXITED(status) || WEXITSTATUS(status) != 2 || strstr(err, "refused the configuration") == NULL) {
            failures++;
            fprintf(stderr, "short silence: status %d, stderr '%s'\n", status, err);
        }
    }
    {
        char *a[] = {(char *)sim, "--virtual", "--samples", "20", "--json", NULL};
        int o = -1, e = -1;
        const pid_t pid = spawn(a, &o, &e);
        char out[16384], err[4096];
        slurp(o, out, sizeof out);
        slurp(e, err, sizeof err);
        int status = 0;
        waitpid(pid, &status, 0);
        if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || strncmp(out, "{\"samples\": 20,", 15) != 0 ||
            strstr(out, "\"sweep_ratio\"") == NULL) {
            failures++;
            fprintf(stderr, "json run: status %d, stdout '%.200s', stderr '%s'\n", status, out, err);
        }
    }
    if (failures) {
        fprintf(stderr, "test_sim_cli: %d failure(s)\n", failures);
        return 1;
    }
    printf("test_sim_cli: ok\n");
    return 0;
}

/*
 * main() for a fuzz target without libFuzzer: runs LLVMFuzzerTestOneInput on every file
 * named on the command line (directories: every file in them). ctest uses it to replay the
 * regressions and seeds with the project's compiler; a failed invariant aborts the run.
 * Exits 1 if an argument cannot be read or a directory is empty, so a wrong path fails.
 */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "fuzz_common.h"

#define MAX_INPUT (1u << 16)

static uint8_t input[MAX_INPUT]; /* static: no allocation in the harness either */
static unsigned replayed;

static int replay_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "replay: cannot open %s\n", path);
        return 1;
    }
    size_t n = fread(input, 1, sizeof input, f);
    fclose(f);
    LLVMFuzzerTestOneInput(input, n);
    replayed++;
    return 0;
}

static int replay_path(const char *path)
{
    struct stat st;
    if (stat(path, &st) != 0) {
        fprintf(stderr, "replay: no such file or directory: %s\n", path);
        return 1;
    }
    if (!S_ISDIR(st.st_mode)) {
        return replay_file(path);
    }
    DIR *d = opendir(path);
    if (!d) {
        fprintf(stderr, "replay: cannot read directory %s\n", path);
        return 1;
    }
    unsigned before = replayed;
    int rc = 0;
    struct dirent *e;
    char child[4096];
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.') {
            continue; /* ., .. and dotfiles such as .gitkeep */
        }
        snprintf(child, sizeof child, "%s/%s", path, e->d_name);
        rc |= replay_path(child);
    }
    closedir(d);
    if (replayed == before) {
        fprintf(stderr, "replay: %s holds no inputs\n", path);
        return 1;
    }
    return rc;
}

int main(int argc, char **argv)
{
    int rc = 0;
    for (int i = 1; i < argc; i++) {
        rc |= replay_path(argv[i]);
    }
    if (argc < 2) {
        fprintf(stderr, "usage: %s FILE_OR_DIR...\n", argv[0]);
        return 2;
    }
    printf("replayed %u inputs, no invariant failed\n", replayed);
    return rc;
}

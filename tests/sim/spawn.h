/* Starts a program with stdout/stderr on pipes (the CLI and real-time tests). */
#ifndef SPAWN_H
#define SPAWN_H

#define _POSIX_C_SOURCE 200809L
#include <fcntl.h>
#include <signal.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

static inline pid_t spawn(char *const argv[], int *out_fd, int *err_fd)
{
    int o[2], e[2];
    if (pipe(o) != 0 || pipe(e) != 0) {
        return -1;
    }
    const pid_t pid = fork();
    if (pid == 0) {
        dup2(o[1], 1);
        dup2(e[1], 2);
        close(o[0]);
        close(e[0]);
        execv(argv[0], argv);
        _exit(127);
    }
    close(o[1]);
    close(e[1]);
    *out_fd = o[0];
    *err_fd = e[0];
    return pid;
}

/* Reads everything until EOF into buf (NUL terminated); returns the length. */
static inline size_t slurp(int fd, char *buf, size_t max)
{
    size_t n = 0;
    ssize_t r;
    while (n + 1 < max && (r = read(fd, buf + n, max - 1 - n)) > 0) {
        n += (size_t)r;
    }
    buf[n] = '\0';
    return n;
}

#endif

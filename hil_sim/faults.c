#include "faults.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const k_names[FAULT_COUNTERS] = {
    "no_reply", "bad_crc", "wrong_id", "truncated", "exception", "stuck", "bit_error",
    "bit_error_request", "bit_error_reply", "detectable",
};

const char *fault_name(int kind)
{
    return (kind >= 0 && kind < FAULT_COUNTERS) ? k_names[kind] : "none";
}

static int kind_from(const char *s, size_t n)
{
    for (int k = 0; k < FAULT_SPEC_KINDS; k++) {
        if (strlen(k_names[k]) == n && strncmp(k_names[k], s, n) == 0) {
            return k;
        }
    }
    return FAULT_NONE;
}

bool faults_parse(struct faults *f, const char *spec, uint64_t seed, char *err, size_t err_len)
{
    memset(f, 0, sizeof *f);
    rng_seed(&f->rng, seed ^ 0x6661756c7473ULL); /* "faults" */
    if (spec == NULL) {
        return true;
    }
    const char *p = spec;
    while (*p != '\0') {
        const char *end = strchr(p, ',');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        char item[96];
        if (len == 0 || len >= sizeof item) {
            snprintf(err, err_len, "--faults: empty or overlong item near '%.20s'; use kind=rate or kind@slot=rate", p);
            return false;
        }
        memcpy(item, p, len);
        item[len] = '\0';
        char *eq = strchr(item, '=');
        if (eq == NULL) {
            snprintf(err, err_len, "--faults: item '%s' has no '='; use kind=rate or kind@slot=rate", item);
            return false;
        }
        *eq = '\0';
        char *at = strchr(item, '@');
        int slot_lo = 0;
        int slot_hi = (int)AX_NUM_ENCODERS - 1;
        size_t name_len = at ? (size_t)(at - item) : strlen(item);
        const int kind = kind_from(item, name_len);
        if (kind == FAULT_NONE) {
            snprintf(err, err_len,
                     "--faults: unknown kind '%.*s'; kinds: no_reply bad_crc wrong_id truncated exception "
                     "stuck bit_error",
                     (int)name_len, item);
            return false;
        }
        if (at != NULL) {
            char *se = NULL;
            errno = 0;
            long s = strtol(at + 1, &se, 10);
            if (errno != 0 || se == at + 1 || *se != '\0' || s < 0 || s >= (long)AX_NUM_ENCODERS) {
                snprintf(err, err_len, "--faults: slot '%s' in '%s' is not 0..15", at + 1, item);
                return false;
            }
            slot_lo = slot_hi = (int)s;
        }
        char *re = NULL;
        errno = 0;
        double rate = strtod(eq + 1, &re);
        if (errno != 0 || re == eq + 1 || *re != '\0' || !(rate >= 0.0 && rate <= 1.0)) {
            snprintf(err, err_len, "--faults: rate '%s' for '%s' is not a number in 0..1", eq + 1, item);
            return false;
        }
        for (int s = slot_lo; s <= slot_hi; s++) {
            f->rate[kind][s] = rate;
        }
        p += len;
        if (*p == ',') {
            p++;
        }
    }
    for (unsigned s = 0; s < AX_NUM_ENCODERS; s++) {
        double sum = 0.0;
        for (int k = 0; k < FAULT_TXN_KINDS; k++) {
            sum += f->rate[k][s];
        }
        if (sum > 1.0 + 1e-12) {
            snprintf(err, err_len,
                     "--faults: per-request rates for slot %u add up to %.3g > 1; lower them", s, sum);
            return false;
        }
    }
    return true;
}

int faults_draw(struct faults *f, unsigned slot)
{
    if (!f->enabled) {
        return FAULT_NONE;
    }
    double any = 0.0;
    for (int k = 0; k < FAULT_TXN_KINDS; k++) {
        any += f->rate[k][slot];
    }
    if (any <= 0.0) {
        return FAULT_NONE; /* no draw: a fault-free run does not consume the stream */
    }
    double u = rng_unit(&f->rng);
    for (int k = 0; k < FAULT_TXN_KINDS; k++) {
        if (u < f->rate[k][slot]) {
            return k;
        }
        u -= f->rate[k][slot];
    }
    return FAULT_NONE;
}

uint32_t faults_uniform(struct faults *f, uint32_t lo, uint32_t hi)
{
    return lo + (uint32_t)(rng_next(&f->rng) % ((uint64_t)hi - lo + 1u));
}

uint8_t faults_line_byte(struct faults *f, struct bitline *line, unsigned slot, uint8_t byte)
{
    const double p = f->rate[FAULT_BIT_ERROR][slot];
    if (!f->enabled || p <= 0.0) {
        return byte;
    }
    /* Each bit flips with probability p: equivalent to an exponential clock with
     * hazard h = -ln(1-p) per bit; skipping whole bytes keeps low rates cheap. */
    const double h = (p >= 1.0) ? INFINITY : -log1p(-p);
    for (unsigned bit = 0; bit < 8u; bit++) {
        if (line->hazard_left <= 0.0) {
            line->hazard_left = -log1p(-rng_unit(&f->rng));
        }
        line->hazard_left -= h;
        if (line->hazard_left <= 0.0) {
            byte ^= (uint8_t)(1u << bit);
        }
    }
    return byte;
}

void faults_count(struct faults *f, int kind, unsigned slot, uint64_t settle_ns)
{
    if (kind < 0 || kind >= FAULT_COUNTERS || slot >= AX_NUM_ENCODERS) {
        return;
    }
    f->injected[kind][slot]++;
    if (f->pend_n == FAULT_PENDING) {
        /* Cannot happen with one attempt in flight per bus; if it did, settle the oldest
         * early rather than lose it. */
        f->settled[f->pend[0].kind][f->pend[0].slot]++;
        memmove(&f->pend[0], &f->pend[1], (FAULT_PENDING - 1u) * sizeof f->pend[0]);
        f->pend_n--;
    }
    f->pend[f->pend_n].t_ns = settle_ns;
    f->pend[f->pend_n].kind = (uint8_t)kind;
    f->pend[f->pend_n].slot = (uint8_t)slot;
    f->pend_n++;
}

void faults_settle(struct faults *f, uint64_t now_ns)
{
    unsigned keep = 0;
    for (unsigned i = 0; i < f->pend_n; i++) {
        if (f->pend[i].t_ns < now_ns) {
            f->settled[f->pend[i].kind][f->pend[i].slot]++;
        } else {
            f->pend[keep++] = f->pend[i];
        }
    }
    f->pend_n = keep;
}

void faults_settled_upto(struct faults *f, uint64_t now_ns, fault_counts out)
{
    faults_settle(f, now_ns);
    memcpy(out, f->settled, sizeof(fault_counts));
    for (unsigned i = 0; i < f->pend_n; i++) {
        if (f->pend[i].t_ns == now_ns) {
            out[f->pend[i].kind][f->pend[i].slot]++;
        }
    }
}

#include "motion.h"

#include <math.h>

#include "rng.h"

static const double k_pi = 3.14159265358979323846;

void motion_init(struct motion *m, uint64_t seed)
{
    struct rng r;
    rng_seed(&r, seed ^ 0x6d6f74696f6eULL); /* "motion": its own stream, apart from faults */
    for (unsigned s = 0; s < AX_NUM_ENCODERS; s++) {
        struct motion_joint *j = &m->joint[s];
        const unsigned in_arm = s % AX_ENCODERS_PER_ARM;
        double total_amp;
        if (in_arm == AX_ENCODERS_PER_ARM - 1u) {
            /* Gripper: 50..190 deg, centred on 120, up to 70 deg each way. */
            j->center_deg = 120.0;
            total_amp = 68.0;
        } else if (in_arm == 0u) {
            j->center_deg = 0.0; /* crosses the encoder zero */
            total_amp = 60.0 + 25.0 * rng_unit(&r);
        } else {
            /* Arbitrary mount offset: the encoder's zero need not be the joint's rest. */
            j->center_deg = 360.0 * rng_unit(&r);
            total_amp = 30.0 + 55.0 * rng_unit(&r);
        }
        double w[MOTION_COMPONENTS];
        double wsum = 0.0;
        for (unsigned c = 0; c < MOTION_COMPONENTS; c++) {
            w[c] = 0.3 + rng_unit(&r);
            wsum += w[c];
        }
        for (unsigned c = 0; c < MOTION_COMPONENTS; c++) {
            j->amp_deg[c] = total_amp * w[c] / wsum;
            j->freq_hz[c] = 0.05 + 0.55 * rng_unit(&r);
            j->phase[c] = 2.0 * k_pi * rng_unit(&r);
        }
    }
}

double motion_deg(const struct motion *m, unsigned slot, uint64_t t_ns)
{
    const struct motion_joint *j = &m->joint[slot % AX_NUM_ENCODERS];
    const double t = (double)t_ns * 1e-9;
    double a = j->center_deg;
    for (unsigned c = 0; c < MOTION_COMPONENTS; c++) {
        a += j->amp_deg[c] * sin(2.0 * k_pi * j->freq_hz[c] * t + j->phase[c]);
    }
    return a;
}

static int64_t counts_floor(double deg)
{
    return (int64_t)floor(deg * (double)MOTION_COUNTS_PER_REV / 360.0);
}

uint16_t motion_counts(const struct motion *m, unsigned slot, uint64_t t_ns)
{
    const int64_t c = counts_floor(motion_deg(m, slot, t_ns));
    return (uint16_t)(((c % 4096) + 4096) % 4096);
}

uint32_t motion_multiturn(const struct motion *m, unsigned slot, uint64_t t_ns)
{
    return (uint32_t)counts_floor(motion_deg(m, slot, t_ns));
}

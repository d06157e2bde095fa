/* alvap_internal.h - helpers private to the float controllers. */
#ifndef ALVAP_INTERNAL_H
#define ALVAP_INTERNAL_H

#include "alvap/alvap_common.h"

/** Marks an instance whose init succeeded (guards use before init). */
#define ALVAP_INIT_MAGIC 0x414C5641u /* "ALVA" */

/* Clip x to [-limit, +limit]; raise ALVAP_STATUS_SATURATED when clipped. */
static inline float alvap_clipf(float x, float limit, uint32_t *status)
{
    float y = x;
    if (x > limit) {
        y = limit;
        *status |= ALVAP_STATUS_SATURATED;
    } else if (x < -limit) {
        y = -limit;
        *status |= ALVAP_STATUS_SATURATED;
    } else {
        /* inside the limits */
    }
    return y;
}

#endif /* ALVAP_INTERNAL_H */

/* Monotonic seconds for the drivers that time themselves (step2d.c, backup2d.c). The including file defines
 * _POSIX_C_SOURCE >= 199309L before any system header, so clock_gettime is declared. */
#ifndef DPCBF_CLOCK_H
#define DPCBF_CLOCK_H

#if !defined(_POSIX_C_SOURCE) || _POSIX_C_SOURCE < 199309L
#error "define _POSIX_C_SOURCE 199309L before the first #include (clock_gettime)"
#endif

#include <time.h>

/* Seconds of CLOCK_MONOTONIC; 0 where the platform has no monotonic clock (timings then read 0). */
static inline double dp_now(void) {
#ifdef CLOCK_MONOTONIC
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
#else
    return 0.0;
#endif
}

#endif

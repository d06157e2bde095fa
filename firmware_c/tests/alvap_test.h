/* alvap_test.h - minimal assertion helpers for the C unit tests. */
#ifndef ALVAP_TEST_H
#define ALVAP_TEST_H

#include <math.h>
#include <stdio.h>

static int alvap_test_failures = 0;
static int alvap_test_checks = 0;

#define CHECK(cond)                                                          \
    do {                                                                     \
        alvap_test_checks++;                                                 \
        if (!(cond)) {                                                       \
            alvap_test_failures++;                                           \
            printf("%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond);  \
        }                                                                    \
    } while (0)

#define CHECK_EQ_INT(a, b)                                                   \
    do {                                                                     \
        alvap_test_checks++;                                                 \
        if ((long)(a) != (long)(b)) {                                        \
            alvap_test_failures++;                                           \
            printf("%s:%d: %s == %ld, expected %ld\n", __FILE__, __LINE__,   \
                   #a, (long)(a), (long)(b));                                \
        }                                                                    \
    } while (0)

#define CHECK_NEAR(a, b, tol)                                                \
    do {                                                                     \
        alvap_test_checks++;                                                 \
        if (!(fabs((double)(a) - (double)(b)) <= (double)(tol))) {           \
            alvap_test_failures++;                                           \
            printf("%s:%d: %s == %.9g, expected %.9g +/- %.3g\n", __FILE__,  \
                   __LINE__, #a, (double)(a), (double)(b), (double)(tol));   \
        }                                                                    \
    } while (0)

#define TEST_SUMMARY()                                                       \
    (printf("%d checks, %d failed\n", alvap_test_checks,                     \
            alvap_test_failures),                                            \
     (alvap_test_failures == 0) ? 0 : 1)

#endif

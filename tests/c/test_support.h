/*
 * test_support.h — helpers shared by the C unit tests (cmocka).
 *
 * cmocka's assert_float_equal works in single precision; navigation needs
 * double-precision comparisons with a message that shows both values.
 */
#ifndef RINS_TEST_SUPPORT_H
#define RINS_TEST_SUPPORT_H

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#define TEST_PI 3.14159265358979323846
#define TEST_DEG (TEST_PI / 180.0)

/** Fails unless |actual - expected| <= tolerance (and both are finite). */
#define assert_near(actual, expected, tolerance)                                                      \
    do {                                                                                              \
        const double assert_near_a_ = (double)(actual);                                               \
        const double assert_near_e_ = (double)(expected);                                             \
        const double assert_near_t_ = (double)(tolerance);                                            \
        if (!(fabs(assert_near_a_ - assert_near_e_) <= assert_near_t_)) {                             \
            fail_msg("%s = %.17g, expected %.17g within %.3g (off by %.3g)", #actual, assert_near_a_, \
                     assert_near_e_, assert_near_t_, assert_near_a_ - assert_near_e_);                \
        }                                                                                             \
    } while (0)

/** Fails unless actual <= bound. */
#define assert_at_most(actual, bound)                                                                    \
    do {                                                                                                 \
        const double assert_at_most_a_ = (double)(actual);                                               \
        const double assert_at_most_b_ = (double)(bound);                                                \
        if (!(assert_at_most_a_ <= assert_at_most_b_)) {                                                 \
            fail_msg("%s = %.6g exceeds the bound %.6g", #actual, assert_at_most_a_, assert_at_most_b_); \
        }                                                                                                \
    } while (0)

#endif /* RINS_TEST_SUPPORT_H */

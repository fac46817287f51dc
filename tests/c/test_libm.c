/*
 * test_libm.c — the core's elementary functions (rins_libm.h) against a
 * second, more precise implementation:
 *   - x86-64's 80-bit long double libm (glibc's sinl, cosl, atan2l, asinl:
 *     64-bit significands, so their own error is ~2^-11 of a double ulp),
 *     over dense random arguments in every range;
 *   - mpmath values to 200 bits at special and hard points
 *     (tests/vectors/libm_vectors.txt, made by tools/libm_vectors.py):
 *     the doubles nearest a multiple of pi/2 in every binade, huge
 *     arguments, zeros, subnormals, infinities, NaN, the atan2 axes;
 * and the identities: sin^2 + cos^2 = 1, odd and even symmetry bit for bit,
 * atan2's quadrants and signed zeros (C99 Annex F).
 *
 * The asserted bounds are rins_libm.h's documented maxima; the measured
 * maxima are printed.
 */
#include "test_support.h"

#include <float.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rins/rins_libm.h"

#define SIN_COS_MAX_ULP 1.0
#define ATAN2_MAX_ULP 1.5
#define ASIN_MAX_ULP 2.0
#define WRAP_MAX_ULP 1.0

/* |got - exact| in ulps of the exact value (of its binade as a double;
 * subnormal results in units of 2^-1074). */
static long double ulp_error(double got, long double exact)
{
    long double mag = fabsl(exact);
    long double ulp;
    int e;
    if (isnan(got) || isnan(exact)) {
        return (isnan(got) && isnan(exact)) ? 0.0L : (long double)INFINITY;
    }
    if (isinf(exact) || isinf(got)) {
        return ((long double)got == exact) ? 0.0L : (long double)INFINITY;
    }
    (void)frexpl(mag, &e); /* mag = f 2^e, f in [0.5, 1) */
    ulp = (e - 1 < -1022) ? ldexpl(1.0L, -1074) : ldexpl(1.0L, e - 1 - 52);
    return fabsl((long double)got - exact) / ulp;
}

/* xorshift64: reproducible arguments */
static uint64_t rng_state = 0x9e3779b97f4a7c15u;
static uint64_t next_u64(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return rng_state;
}
static double uniform(double lo, double hi)
{
    return lo + (hi - lo) * ((double)(next_u64() >> 11) * 0x1p-53);
}
/* a double with a random significand, exponent in [lo, hi] and sign */
static double random_binade(int lo, int hi)
{
    const int e = lo + (int)(next_u64() % (uint64_t)(hi - lo + 1));
    const double m = uniform(1.0, 2.0);
    return ((next_u64() & 1u) ? -1.0 : 1.0) * ldexp(m, e);
}

/* The exact wrap of x to (-pi, pi] from long double sin and cos (glibc's
 * sinl/cosl reduce exactly for every argument). */
static long double wrap_reference(double x)
{
    return atan2l(sinl((long double)x), cosl((long double)x));
}

typedef struct {
    long double max_ulp;
    double worst_x;
} tally_t;

static void note(tally_t *t, long double ulps, double x)
{
    if (ulps > t->max_ulp || (isnan((double)ulps))) {
        t->max_ulp = ulps;
        t->worst_x = x;
    }
}

static double sin_cos_argument(int i)
{
    switch (i % 6) {
    case 0:
        return uniform(-0.8, 0.8);
    case 1:
        return uniform(-10.0, 10.0);
    case 2:
        return uniform(-1e5, 1e5);
    case 3:
        return uniform(-0x1p21, 0x1p21);
    case 4:
        return random_binade(-40, 1023);
    default:
        /* near a multiple of pi/2: k pi/2 rounded, plus a few ulps */
        return (double)((long double)(next_u64() % 2000000u) * 1.57079632679489661923132169163975144L) +
               (double)((int)(next_u64() % 9u) - 4) * 0x1p-52;
    }
}

static void test_sin_cos_dense_against_long_double(void **state)
{
    tally_t ts = {0.0L, 0.0};
    tally_t tc = {0.0L, 0.0};
    int i;
    (void)state;
    for (i = 0; i < 3000000; ++i) {
        const double x = sin_cos_argument(i);
        note(&ts, ulp_error(rins_sin(x), sinl((long double)x)), x);
        note(&tc, ulp_error(rins_cos(x), cosl((long double)x)), x);
    }
    print_message("sin: max %.3Lf ulp at %.17g; cos: max %.3Lf ulp at %.17g (3e6 arguments)\n", ts.max_ulp,
                  ts.worst_x, tc.max_ulp, tc.worst_x);
    assert_at_most((double)ts.max_ulp, SIN_COS_MAX_ULP);
    assert_at_most((double)tc.max_ulp, SIN_COS_MAX_ULP);
}

static void test_sincos_is_sin_and_cos_bit_for_bit(void **state)
{
    int i;
    (void)state;
    for (i = 0; i < 200000; ++i) {
        const double x = sin_cos_argument(i);
        double s;
        double c;
        const double s1 = rins_sin(x);
        const double c1 = rins_cos(x);
        rins_sincos(x, &s, &c);
        assert_memory_equal(&s, &s1, sizeof s);
        assert_memory_equal(&c, &c1, sizeof c);
    }
}

static void test_atan2_dense_against_long_double(void **state)
{
    tally_t t = {0.0L, 0.0};
    int i;
    (void)state;
    for (i = 0; i < 2000000; ++i) {
        double y;
        double x;
        switch (i % 4) {
        case 0:
            y = uniform(-3.0, 3.0);
            x = uniform(-3.0, 3.0);
            break;
        case 1:
            y = random_binade(-30, 30);
            x = random_binade(-30, 30);
            break;
        case 2:
            y = random_binade(-1074, 1023);
            x = random_binade(-1074, 1023);
            break;
        default:
            /* near the diagonals and the table points k/8 of the reduction */
            x = random_binade(-5, 5);
            y = x * ((double)(next_u64() % 9u) / 8.0) * (1.0 + uniform(-1e-3, 1e-3));
            break;
        }
        note(&t, ulp_error(rins_atan2(y, x), atan2l((long double)y, (long double)x)), y);
    }
    print_message("atan2: max %.3Lf ulp (at y = %.17g; 2e6 pairs)\n", t.max_ulp, t.worst_x);
    assert_at_most((double)t.max_ulp, ATAN2_MAX_ULP);
}

static void test_asin_dense_against_long_double(void **state)
{
    tally_t t = {0.0L, 0.0};
    int i;
    (void)state;
    for (i = 0; i < 2000000; ++i) {
        double x;
        switch (i % 3) {
        case 0:
            x = uniform(-1.0, 1.0);
            break;
        case 1:
            x = (1.0 - ldexp(uniform(0.0, 1.0), -(int)(next_u64() % 53u))) * ((i & 1) ? 1.0 : -1.0);
            break;
        default:
            x = random_binade(-60, -1);
            break;
        }
        note(&t, ulp_error(rins_asin(x), asinl((long double)x)), x);
    }
    print_message("asin: max %.3Lf ulp at %.17g (2e6 arguments)\n", t.max_ulp, t.worst_x);
    assert_at_most((double)t.max_ulp, ASIN_MAX_ULP);
}

static void test_wrap_pi_dense_against_long_double(void **state)
{
    tally_t t = {0.0L, 0.0};
    int i;
    (void)state;
    for (i = 0; i < 1000000; ++i) {
        const double x = (i % 2 == 0) ? uniform(-20.0, 20.0) : sin_cos_argument(i);
        const double w = rins_wrap_pi(x);
        long double ref = wrap_reference(x);
        /* at the half-turn the exact wrap is +pi; keep the reference there */
        if (ref < 0.0L && w > 0.0 && ref < -3.14L) {
            ref += 2.0L * 3.14159265358979323846264338327950288L;
        }
        assert_true(w > -TEST_PI && w <= TEST_PI);
        note(&t, ulp_error(w, ref), x);
    }
    print_message("wrap_pi: max %.3Lf ulp at %.17g (1e6 angles)\n", t.max_ulp, t.worst_x);
    assert_at_most((double)t.max_ulp, WRAP_MAX_ULP);
    /* angles already in (-pi, pi] come back unchanged */
    assert_true(rins_wrap_pi(3.141592653589793) == 3.141592653589793);
    assert_true(rins_wrap_pi(-3.141592653589793) == -3.141592653589793);
    assert_true(rins_wrap_pi(-1e-300) == -1e-300);
}

/* ------------------------------------------------------ mpmath vectors */

static double parse(const char *text)
{
    if (strcmp(text, "nan") == 0) {
        return (double)NAN;
    }
    if (strcmp(text, "inf") == 0) {
        return (double)INFINITY;
    }
    if (strcmp(text, "-inf") == 0) {
        return -(double)INFINITY;
    }
    return strtod(text, NULL);
}

/* hi + lo, keeping the sign of a zero hi (-0 + 0 would be +0) */
static long double double_double(double hi, double lo)
{
    return (lo == 0.0) ? (long double)hi : (long double)hi + (long double)lo;
}

static void test_mpmath_vectors(void **state)
{
    FILE *f = fopen("tests/vectors/libm_vectors.txt", "r");
    char line[512];
    int counts[5] = {0, 0, 0, 0, 0};
    tally_t worst[5] = {{0.0L, 0.0}, {0.0L, 0.0}, {0.0L, 0.0}, {0.0L, 0.0}, {0.0L, 0.0}};
    static const char *const names[5] = {"sin", "cos", "wrap_pi", "atan2", "asin"};
    static const double bounds[5] = {SIN_COS_MAX_ULP, SIN_COS_MAX_ULP, WRAP_MAX_ULP, ATAN2_MAX_ULP, ASIN_MAX_ULP};
    int k;
    (void)state;
    if (f == NULL) {
        fail_msg("tests/vectors/libm_vectors.txt not found (run the tests from the repository root)");
    }
    while (fgets(line, sizeof line, f) != NULL) {
        char fn[16];
        char a[64];
        char b[64];
        char c[64];
        char d[64];
        double got;
        double x;
        long double exact;
        int n;
        if (line[0] == '#') {
            continue;
        }
        n = sscanf(line, "%15s %63s %63s %63s %63s", fn, a, b, c, d);
        x = parse(a);
        if (strcmp(fn, "atan2") == 0) {
            assert_int_equal(n, 5);
            got = rins_atan2(x, parse(b));
            exact = double_double(parse(c), parse(d));
            k = 3;
        } else {
            assert_int_equal(n, 4);
            exact = double_double(parse(b), parse(c));
            if (strcmp(fn, "sin") == 0) {
                got = rins_sin(x);
                k = 0;
            } else if (strcmp(fn, "cos") == 0) {
                got = rins_cos(x);
                k = 1;
            } else if (strcmp(fn, "wrap_pi") == 0) {
                got = rins_wrap_pi(x);
                k = 2;
            } else if (strcmp(fn, "asin") == 0) {
                got = rins_asin(x);
                k = 4;
            } else {
                fail_msg("unknown function in vector line: %s", line);
                return;
            }
        }
        ++counts[k];
        if (!(ulp_error(got, exact) <= (long double)bounds[k])) {
            fail_msg("%s(%s%s%s) = %a, exact %La: %.3Lf ulp", fn, a, (k == 3) ? ", " : "", (k == 3) ? b : "", got,
                     exact, ulp_error(got, exact));
        }
        if (exact == 0.0L && !(got == 0.0 && !signbit(got) == !signbit(exact))) {
            fail_msg("%s(%s%s%s) = %a, exact a zero of the other sign", fn, a, (k == 3) ? ", " : "", (k == 3) ? b : "", got);
        }
        note(&worst[k], ulp_error(got, exact), x);
    }
    fclose(f);
    for (k = 0; k < 5; ++k) {
        print_message("vectors: %-7s %4d values, max %.3Lf ulp\n", names[k], counts[k], worst[k].max_ulp);
        assert_true(counts[k] > 30);
    }
}

/* ----------------------------------------------------------- identities */

static void test_identities(void **state)
{
    int i;
    long double max_pythagoras = 0.0L;
    (void)state;
    for (i = 0; i < 500000; ++i) {
        const double x = sin_cos_argument(i);
        double s;
        double c;
        double s_neg;
        double c_neg;
        rins_sincos(x, &s, &c);
        rins_sincos(-x, &s_neg, &c_neg);
        /* odd and even, bit for bit */
        assert_true(s_neg == -s && c_neg == c);
        max_pythagoras = fmaxl(max_pythagoras, fabsl((long double)s * (long double)s + (long double)c * (long double)c - 1.0L));
        assert_true(fabs(s) <= 1.0 && fabs(c) <= 1.0);
    }
    /* two results within 1 ulp each: |s^2 + c^2 - 1| <= 2 (2^-53 s^2 + 2^-53 c^2) + rounding */
    print_message("identities: max |sin^2 + cos^2 - 1| = %.3Le\n", max_pythagoras);
    assert_at_most((double)max_pythagoras, 2.5 * DBL_EPSILON);
    for (i = 0; i < 200000; ++i) {
        const double y = random_binade(-20, 20);
        const double x = random_binade(-20, 20);
        const double a = rins_atan2(y, x);
        /* quadrant of (x, y) */
        if (y > 0.0) {
            assert_true(a > 0.0 && a <= TEST_PI);
            assert_true((x > 0.0) == (a < 0.5 * TEST_PI + 1e-15));
        } else {
            assert_true(a < 0.0 && a >= -TEST_PI);
            assert_true((x > 0.0) == (a > -0.5 * TEST_PI - 1e-15));
        }
        /* odd in y, bit for bit */
        assert_true(rins_atan2(-y, x) == -a);
        /* asin(sin t) = t on [-pi/2, pi/2] */
        {
            const double t = uniform(-1.5, 1.5);
            assert_near(rins_asin(rins_sin(t)), t, 4.0 * DBL_EPSILON);
        }
    }
}

static void test_special_values(void **state)
{
    (void)state;
    assert_true(isnan(rins_sin((double)NAN)) && isnan(rins_cos((double)NAN)) && isnan(rins_wrap_pi((double)NAN)));
    assert_true(isnan(rins_sin((double)INFINITY)) && isnan(rins_sin(-(double)INFINITY)));
    assert_true(isnan(rins_cos((double)INFINITY)) && isnan(rins_cos(-(double)INFINITY)));
    assert_true(isnan(rins_wrap_pi((double)INFINITY)) && isnan(rins_wrap_pi(-(double)INFINITY)));
    assert_true(isnan(rins_atan2((double)NAN, 1.0)) && isnan(rins_atan2(1.0, (double)NAN)));
    assert_true(isnan(rins_asin((double)NAN)) && isnan(rins_asin(1.0000000000000002)) && isnan(rins_asin(-(double)INFINITY)));
    assert_true(rins_sin(0.0) == 0.0 && !signbit(rins_sin(0.0)));
    assert_true(rins_sin(-0.0) == 0.0 && signbit(rins_sin(-0.0)));
    assert_true(rins_cos(-0.0) == 1.0 && rins_cos(5e-324) == 1.0);
    assert_true(rins_sin(5e-324) == 5e-324);
    assert_true(rins_asin(-0.0) == 0.0 && signbit(rins_asin(-0.0)));
    assert_true(rins_asin(1.0) == 0x1.921fb54442d18p+0 && rins_asin(-1.0) == -0x1.921fb54442d18p+0);
    /* C99 Annex F, F.9.1.4 */
    assert_true(rins_atan2(0.0, 0.0) == 0.0 && !signbit(rins_atan2(0.0, 0.0)));
    assert_true(rins_atan2(-0.0, 0.0) == 0.0 && signbit(rins_atan2(-0.0, 0.0)));
    assert_true(rins_atan2(0.0, -0.0) == 0x1.921fb54442d18p+1);
    assert_true(rins_atan2(-0.0, -0.0) == -0x1.921fb54442d18p+1);
    assert_true(rins_atan2(0.0, -1.0) == 0x1.921fb54442d18p+1 && rins_atan2(-0.0, -1.0) == -0x1.921fb54442d18p+1);
    assert_true(rins_atan2(-0.0, 1.0) == 0.0 && signbit(rins_atan2(-0.0, 1.0)));
    assert_true(rins_atan2(1.0, 0.0) == 0x1.921fb54442d18p+0 && rins_atan2(1.0, -0.0) == 0x1.921fb54442d18p+0);
    assert_true(rins_atan2(-1.0, 0.0) == -0x1.921fb54442d18p+0);
    assert_true(rins_atan2(1.0, -(double)INFINITY) == 0x1.921fb54442d18p+1);
    assert_true(rins_atan2(-1.0, -(double)INFINITY) == -0x1.921fb54442d18p+1);
    assert_true(rins_atan2(1.0, (double)INFINITY) == 0.0 && signbit(rins_atan2(-1.0, (double)INFINITY)));
    assert_true(rins_atan2((double)INFINITY, 5.0) == 0x1.921fb54442d18p+0 && rins_atan2(-(double)INFINITY, -5.0) == -0x1.921fb54442d18p+0);
    assert_true(rins_atan2((double)INFINITY, (double)INFINITY) == 0x1.921fb54442d18p-1);
    assert_true(rins_atan2(-(double)INFINITY, -(double)INFINITY) == -0x1.2d97c7f3321d2p+1);
    /* huge arguments are reduced exactly, not by a loop: one call each */
    assert_true(fabs(rins_sin(1e300)) <= 1.0 && fabs(rins_wrap_pi(DBL_MAX)) <= TEST_PI);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_special_values),
        cmocka_unit_test(test_mpmath_vectors),
        cmocka_unit_test(test_identities),
        cmocka_unit_test(test_sincos_is_sin_and_cos_bit_for_bit),
        cmocka_unit_test(test_sin_cos_dense_against_long_double),
        cmocka_unit_test(test_atan2_dense_against_long_double),
        cmocka_unit_test(test_asin_dense_against_long_double),
        cmocka_unit_test(test_wrap_pi_dense_against_long_double),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/*
 * test_number.c — the board's strtod-free number reader (fw_number.h)
 * against glibc's strtod as the second implementation: on random decimal
 * and hexadecimal strings of every shape, whatever the reader accepts is
 * strtod's double to the bit and ends where strtod ends; whatever it
 * refuses ends where strtod ends too.  It must accept every decimal of at
 * most 15 significant digits with an exponent in [-22, 22] (so a reader
 * that refuses everything fails), every double glibc prints with %a
 * (normal, subnormal, signed zero), and what `rins hil` writes.
 */
#include "test_support.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fw_number.h"

/* xorshift64*: a fixed sequence, so a failure repeats. */
static uint64_t next_random(uint64_t *state)
{
    *state ^= *state >> 12;
    *state ^= *state << 25;
    *state ^= *state >> 27;
    return *state * UINT64_C(2685821657736338717);
}

static unsigned below(uint64_t *state, unsigned n)
{
    return (unsigned)(next_random(state) % n);
}

static uint64_t bits_of(double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

/* Reads text with both; returns the reader's status after checking it
 * against strtod. */
static fw_number_status_t check_against_strtod(const char *text)
{
    const char *end = NULL;
    char *strtod_end = NULL;
    double value = 0.0;
    const double expected = strtod(text, &strtod_end);
    const fw_number_status_t status = fw_number_parse(text, &end, &value);
    if (status == FW_NUMBER_NONE) {
        if (strtod_end != text) {
            fail_msg("'%s': refused as no number, strtod read %zu characters", text, (size_t)(strtod_end - text));
        }
        assert_ptr_equal(end, text);
        return status;
    }
    if (end != strtod_end) {
        fail_msg("'%s': ends after %zu characters, strtod after %zu", text, (size_t)(end - text),
                 (size_t)(strtod_end - text));
    }
    if (status == FW_NUMBER_OK && bits_of(value) != bits_of(expected)) {
        fail_msg("'%s': %.17g (%016llx), strtod %.17g (%016llx)", text, value, (unsigned long long)bits_of(value),
                 expected, (unsigned long long)bits_of(expected));
    }
    return status;
}

static size_t put_digits(char *p, uint64_t *rng, unsigned n)
{
    unsigned i;
    for (i = 0; i < n; ++i) {
        p[i] = (char)('0' + below(rng, 10u));
    }
    return n;
}

/* A decimal of random shape: sign, 0..20 integer digits (leading zeros
 * and trailing zeros likely), a point and 0..20 more, an exponent of any
 * size or a malformed one. */
static void random_decimal(char *text, uint64_t *rng)
{
    char *p = text;
    const unsigned sign = below(rng, 3u);
    if (sign != 0u) {
        *p++ = (sign == 1u) ? '-' : '+';
    }
    if (below(rng, 4u) == 0u) {
        p += put_digits(p, rng, below(rng, 3u));
        memset(p, '0', 8u); /* runs of zeros: the pending-zero path */
        p += below(rng, 9u);
    }
    p += put_digits(p, rng, below(rng, 21u));
    if (below(rng, 3u) != 0u) {
        *p++ = '.';
        p += put_digits(p, rng, below(rng, 21u));
        if (below(rng, 4u) == 0u) {
            memset(p, '0', 10u);
            p += below(rng, 11u);
        }
    }
    switch (below(rng, 5u)) {
    case 0:
        break;
    case 1:
        p += sprintf(p, "e%d", (int)below(rng, 61u) - 30);
        break;
    case 2:
        p += sprintf(p, "E%+d", (int)below(rng, 801u) - 400);
        break;
    case 3:
        p += sprintf(p, "e%s", (below(rng, 2u) == 0u) ? "+" : ""); /* no digit: not part of the number */
        break;
    default:
        p += sprintf(p, "e%03d,", (int)below(rng, 23u));
        break;
    }
    *p = '\0';
}

static void test_random_decimals_are_strtods_double_or_refused(void **state)
{
    uint64_t rng = UINT64_C(0x9e3779b97f4a7c15);
    unsigned i, accepted = 0u;
    char text[128];
    (void)state;
    for (i = 0; i < 300000u; ++i) {
        random_decimal(text, &rng);
        accepted += (check_against_strtod(text) == FW_NUMBER_OK);
    }
    assert_true(accepted > 60000u); /* the shapes of short numbers are read */
}

/* M of 1..15 digits, exponent -22..22, positional or with an exponent. */
static void test_every_decimal_of_15_digits_and_exponent_within_22_is_read(void **state)
{
    uint64_t rng = UINT64_C(12345);
    unsigned i;
    char text[96];
    (void)state;
    for (i = 0; i < 300000u; ++i) {
        const unsigned n = 1u + below(&rng, 15u);
        const int e10 = (int)below(&rng, 45u) - 22;
        char digits[16];
        digits[put_digits(digits, &rng, n)] = '\0';
        digits[0] = (char)('1' + below(&rng, 9u)); /* n significant digits */
        if (e10 < 0 && -e10 < (int)n && below(&rng, 2u) == 0u) {
            const int int_digits = (int)n + e10;
            (void)sprintf(text, "%.*s.%s", int_digits, digits, digits + int_digits);
        } else if (e10 < 0 && -e10 >= (int)n && below(&rng, 2u) == 0u) {
            (void)sprintf(text, "-0.%0*d%s", -e10 - (int)n, 0, digits);
            if (-e10 == (int)n) {
                (void)sprintf(text, "-0.%s", digits);
            }
        } else {
            (void)sprintf(text, "%se%d", digits, e10);
        }
        if (check_against_strtod(text) != FW_NUMBER_OK) {
            fail_msg("'%s' refused", text);
        }
    }
}

static void test_numbers_beyond_the_fast_path_are_refused_not_rounded(void **state)
{
    const char *end = NULL;
    double v = 42.0;
    (void)state;
    /* 2^53 + 1: the first integer that is not a double */
    assert_int_equal(fw_number_parse("9007199254740993", &end, &v), FW_NUMBER_NOT_EXACT);
    assert_int_equal(check_against_strtod("9007199254740992"), FW_NUMBER_OK);
    /* Python's repr of pi/180 has 17 digits */
    assert_int_equal(fw_number_parse("0.017453292519943295", &end, &v), FW_NUMBER_NOT_EXACT);
    assert_int_equal(fw_number_parse("1e-23", &end, &v), FW_NUMBER_NOT_EXACT);
    assert_int_equal(fw_number_parse("1e400", &end, &v), FW_NUMBER_NOT_EXACT);
    assert_true(v == 42.0); /* untouched */
    assert_int_equal(check_against_strtod("1e23"), FW_NUMBER_OK); /* 10 x 1e22: exact operands, one rounding */
    assert_int_equal(check_against_strtod("123e30"), FW_NUMBER_OK);
    assert_int_equal(check_against_strtod("0e999999"), FW_NUMBER_OK);
    assert_int_equal(check_against_strtod("-0"), FW_NUMBER_OK);
    /* hex: 54 significant bits, beyond the largest double, below the least subnormal */
    assert_int_equal(fw_number_parse("0x1.0000000000001p0", &end, &v), FW_NUMBER_OK);
    assert_int_equal(fw_number_parse("0x1.00000000000008p0", &end, &v), FW_NUMBER_NOT_EXACT);
    assert_int_equal(fw_number_parse("0x1p1024", &end, &v), FW_NUMBER_NOT_EXACT);
    assert_int_equal(fw_number_parse("0x1p-1075", &end, &v), FW_NUMBER_NOT_EXACT);
    assert_int_equal(check_against_strtod("0x1p-1074"), FW_NUMBER_OK);
    assert_int_equal(check_against_strtod("0x1.fffffffffffffp1023"), FW_NUMBER_OK);
    /* no number: what strtod does not read either */
    assert_int_equal(check_against_strtod("."), FW_NUMBER_NONE);
    assert_int_equal(check_against_strtod("-"), FW_NUMBER_NONE);
    assert_int_equal(check_against_strtod("e5"), FW_NUMBER_NONE);
    assert_int_equal(check_against_strtod(""), FW_NUMBER_NONE);
    assert_int_equal(check_against_strtod("0x"), FW_NUMBER_OK);    /* the 0 alone, as strtod */
    assert_int_equal(check_against_strtod("0x.p1"), FW_NUMBER_OK); /* likewise */
    assert_int_equal(fw_number_parse("inf", &end, &v), FW_NUMBER_NONE);
}

static void test_every_double_printed_with_percent_a_is_read_exactly(void **state)
{
    uint64_t rng = UINT64_C(777);
    unsigned i;
    char text[64];
    (void)state;
    for (i = 0; i < 300000u; ++i) {
        uint64_t u = next_random(&rng);
        double x;
        if (i % 4u == 1u) {
            u &= UINT64_C(0x800fffffffffffff); /* subnormals and zeros */
        } else if (i % 4u == 2u) {
            u = (u & UINT64_C(0x800fffffffffffff)) | ((uint64_t)(1023u + below(&rng, 40u) - 20u) << 52);
        }
        memcpy(&x, &u, sizeof x);
        if (!isfinite(x)) {
            continue;
        }
        (void)snprintf(text, sizeof text, (i % 3u == 0u) ? "%a" : (i % 3u == 1u) ? "%A"
                                                                                 : "%.20a",
                       x);
        if (check_against_strtod(text) != FW_NUMBER_OK) {
            fail_msg("'%s' refused", text);
        }
    }
}

/* Random hex strings, not only %a's: digits before and after the point,
 * runs of zeros, optional and malformed binary exponents. */
static void test_random_hex_floats_are_strtods_double_or_refused(void **state)
{
    static const char hex[] = "0123456789abcdefABCDEF";
    uint64_t rng = UINT64_C(4242);
    unsigned i, j, accepted = 0u;
    char text[128];
    (void)state;
    for (i = 0; i < 200000u; ++i) {
        char *p = text;
        if (below(&rng, 2u) == 0u) {
            *p++ = '-';
        }
        p += sprintf(p, "0%c", (below(&rng, 2u) == 0u) ? 'x' : 'X');
        for (j = below(&rng, 10u); j > 0u; --j) {
            *p++ = (below(&rng, 3u) == 0u) ? '0' : hex[below(&rng, 22u)];
        }
        if (below(&rng, 2u) == 0u) {
            *p++ = '.';
            for (j = below(&rng, 18u); j > 0u; --j) {
                *p++ = (below(&rng, 3u) == 0u) ? '0' : hex[below(&rng, 22u)];
            }
        }
        switch (below(&rng, 4u)) {
        case 0:
            break;
        case 1:
            p += sprintf(p, "p%d", (int)below(&rng, 2201u) - 1100);
            break;
        case 2:
            p += sprintf(p, "P%+d", (int)below(&rng, 61u) - 30);
            break;
        default:
            p += sprintf(p, "p-");
            break;
        }
        *p = '\0';
        accepted += (check_against_strtod(text) == FW_NUMBER_OK);
    }
    assert_true(accepted > 100000u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_random_decimals_are_strtods_double_or_refused),
        cmocka_unit_test(test_every_decimal_of_15_digits_and_exponent_within_22_is_read),
        cmocka_unit_test(test_numbers_beyond_the_fast_path_are_refused_not_rounded),
        cmocka_unit_test(test_every_double_printed_with_percent_a_is_read_exactly),
        cmocka_unit_test(test_random_hex_floats_are_strtods_double_or_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

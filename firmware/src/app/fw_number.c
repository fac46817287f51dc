/*
 * fw_number.c — the configuration's numbers without strtod (fw_number.h):
 * Clinger's fast path for decimals, exact scaling for hexadecimal floats;
 * anything else is refused rather than rounded twice.
 */
#include "fw_number.h"

#include <stdint.h>

#define TWO_POW_53 (UINT64_C(1) << 53)
#define EXPONENT_CLAMP 100000L /* beyond it every exponent means out of range */

/* 10^0 .. 10^22: the powers of ten that are exact doubles (5^22 < 2^53). */
static const double exact_power_of_ten[23] = {1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7,
                                              1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                              1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

static int is_digit(char c)
{
    return c >= '0' && c <= '9';
}

static int hex_value(char c)
{
    if (is_digit(c)) {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

/* The significand's digits in one base (10 or 16): value = M x base^scale
 * once the pending zeros are folded in; `overflow` once M would not hold
 * the digits (more than 2^53 for decimals; more than 2^60 for hex). */
typedef struct {
    uint64_t m;
    unsigned long pending_zeros; /* zeros after the last nonzero digit, not yet in m */
    long scale;                  /* digits after the point, negated, folded or not */
    int overflow;
    int digits;                  /* digits read at all */
} significand_t;

static void add_digit(significand_t *s, unsigned digit, unsigned base, uint64_t limit, int after_point)
{
    ++s->digits;
    if (after_point && s->scale > -EXPONENT_CLAMP) {
        --s->scale;
    }
    if (digit == 0u) {
        if (s->m != 0u) {
            ++s->pending_zeros; /* leading zeros are nothing */
        }
        return;
    }
    for (; s->pending_zeros > 0u && !s->overflow; --s->pending_zeros) {
        if (s->m > limit / base) {
            s->overflow = 1;
        } else {
            s->m *= base;
        }
    }
    if (s->overflow || s->m > (limit - digit) / base) {
        s->overflow = 1;
        return;
    }
    s->m = s->m * base + digit;
}

/* Reads the digits (and one point) at *p; returns the digits read. */
static int read_significand(const char **p, significand_t *s, unsigned base, uint64_t limit)
{
    const char *q = *p;
    int after_point = 0;
    s->m = 0u;
    s->pending_zeros = 0u;
    s->scale = 0;
    s->overflow = 0;
    s->digits = 0;
    for (;; ++q) {
        const int d = (base == 16u) ? hex_value(*q) : (is_digit(*q) ? *q - '0' : -1);
        if (d >= 0) {
            add_digit(s, (unsigned)d, base, limit, after_point);
        } else if (*q == '.' && !after_point) {
            after_point = 1;
        } else {
            break;
        }
    }
    if (s->digits > 0) {
        *p = q;
    }
    return s->digits;
}

/* An optional exponent (marker e or p, sign, digits) at *p, clamped;
 * consumed only if it has a digit, as strtod does. */
static long read_exponent(const char **p, char marker)
{
    const char *q = *p;
    long value = 0;
    int negative = 0;
    if (*q != marker && *q != (char)(marker - 'a' + 'A')) {
        return 0;
    }
    ++q;
    if (*q == '+' || *q == '-') {
        negative = (*q == '-');
        ++q;
    }
    if (!is_digit(*q)) {
        return 0;
    }
    for (; is_digit(*q); ++q) {
        if (value < EXPONENT_CLAMP) {
            value = value * 10 + (*q - '0');
        }
    }
    *p = q;
    return negative ? -value : value;
}

static long clamp_exponent(long e)
{
    return (e > EXPONENT_CLAMP) ? EXPONENT_CLAMP : (e < -EXPONENT_CLAMP) ? -EXPONENT_CLAMP
                                                                         : e;
}

/* M x 10^e10, if one correctly rounded operation gives it. */
static fw_number_status_t decimal_value(uint64_t m, long e10, double *out)
{
    if (m == 0u) {
        *out = 0.0;
        return FW_NUMBER_OK;
    }
    for (; e10 > 22; --e10) { /* 1e25 is 1000 x 1e22: exact while M stays small */
        if (m > TWO_POW_53 / 10u) {
            return FW_NUMBER_NOT_EXACT;
        }
        m *= 10u;
    }
    if (e10 < -22) {
        return FW_NUMBER_NOT_EXACT;
    }
    *out = (e10 >= 0) ? (double)m * exact_power_of_ten[e10] : (double)m / exact_power_of_ten[-e10];
    return FW_NUMBER_OK;
}

/* M x 2^e2, if it is a double: exact. */
static fw_number_status_t binary_value(uint64_t m, long e2, double *out)
{
    int bits = 0;
    uint64_t t;
    double x;
    if (m == 0u) {
        *out = 0.0;
        return FW_NUMBER_OK;
    }
    while ((m & 1u) == 0u) {
        m >>= 1;
        ++e2;
    }
    for (t = m; t != 0u; t >>= 1) {
        ++bits;
    }
    if (bits > 53 || e2 < -1074 || e2 + bits - 1 > 1023) {
        return FW_NUMBER_NOT_EXACT;
    }
    /* Every partial product is M x 2^k with k between 0 and e2: a double,
     * so every step is exact. */
    x = (double)m;
    while (e2 > 0) {
        const long k = (e2 > 60) ? 60 : e2;
        x *= (double)(UINT64_C(1) << k);
        e2 -= k;
    }
    while (e2 < 0) {
        const long k = (e2 < -60) ? 60 : -e2;
        x /= (double)(UINT64_C(1) << k);
        e2 += k;
    }
    *out = x;
    return FW_NUMBER_OK;
}

fw_number_status_t fw_number_parse(const char *text, const char **end, double *value)
{
    const char *p = text;
    significand_t s;
    int negative = 0;
    fw_number_status_t status;
    double x = 0.0;
    *end = text;
    if (*p == '+' || *p == '-') {
        negative = (*p == '-');
        ++p;
    }
    if (p[0] == '0' && (p[1] == 'x' || p[1] == 'X')) {
        const char *q = p + 2;
        if (read_significand(&q, &s, 16u, UINT64_C(1) << 60) > 0) {
            long e2 = clamp_exponent(4 * (s.scale + (long)s.pending_zeros));
            e2 = clamp_exponent(e2 + read_exponent(&q, 'p'));
            *end = q;
            status = s.overflow ? FW_NUMBER_NOT_EXACT : binary_value(s.m, e2, &x);
            if (status == FW_NUMBER_OK) {
                *value = negative ? -x : x;
            }
            return status;
        }
        /* "0x" without a hex digit: strtod reads the 0 alone */
    }
    if (read_significand(&p, &s, 10u, TWO_POW_53) == 0) {
        return FW_NUMBER_NONE;
    }
    {
        const long e10 = clamp_exponent(s.scale + (long)s.pending_zeros + read_exponent(&p, 'e'));
        *end = p;
        status = s.overflow ? FW_NUMBER_NOT_EXACT : decimal_value(s.m, e10, &x);
    }
    if (status == FW_NUMBER_OK) {
        *value = negative ? -x : x;
    }
    return status;
}

/*
 * fw_number.h — reads a number of the configuration text exactly without
 * strtod, for targets whose strtod needs a heap (newlib's allocates for its
 * big-number arithmetic; the board has no heap: docs/mcu.md).  It reads the
 * numbers it can read exactly with one correctly rounded operation, and
 * refuses the rest, so what it returns is always the double C99's strtod
 * returns in round-to-nearest (tests/c/test_number.c checks it against
 * glibc's strtod on random strings of every shape):
 *
 *   decimal   [+-] digits [. digits] [e [+-] digits], or [+-] . digits [...]:
 *             read when its significant digits make an integer M <= 2^53
 *             (any number of at most 15 significant digits) and its
 *             exponent e10 (after folding trailing zeros) is in [-22, 22],
 *             or larger with M x 10^(e10 - 22) still <= 2^53.  Then M and
 *             10^|e10| are exact doubles and M x 10^e10 (or M / 10^-e10) is
 *             one IEEE 754 operation, correctly rounded (Clinger's fast
 *             path, "How to read floating point numbers accurately", 1990).
 *   hex float [+-] 0x hexdigits [. hexdigits] [p [+-] digits] (C99 %a,
 *             Python float.hex()): read when its significand has at most
 *             53 significant bits and the value is a double (normal, or
 *             subnormal without lost bits): then the result is exact.
 *
 * `rins hil` writes every number in one of these forms (a decimal where
 * Python's shortest repr is one, the hex float otherwise), which glibc's
 * strtod on the Linux target reads to the same bits.
 *
 * Pure C99, no libm, no heap, no globals; time linear in the text.  Needs
 * IEEE 754 binary64 doubles evaluated in double precision (FLT_EVAL_METHOD
 * 0: x86-64 SSE2, the Cortex-M7's FPv5-D16), round-to-nearest.
 */
#ifndef FW_NUMBER_H
#define FW_NUMBER_H

typedef enum {
    FW_NUMBER_OK = 0,
    FW_NUMBER_NONE = -1,     /**< no number at the text (nothing read) */
    FW_NUMBER_NOT_EXACT = -2 /**< a number this reader cannot read exactly (see above), or out of range */
} fw_number_status_t;

/** What fw_number_parse reads, for error messages. */
#define FW_NUMBER_FORMS                                                                            \
    "at most 15 significant digits with an exponent in [-22, 22], or a hexadecimal float such as " \
    "0x1.921fb54442d18p+1 (C99 %a, Python float.hex())"

/**
 * Reads the number at the start of text (no leading spaces).  Returns
 * FW_NUMBER_OK with the value in *value and *end just past the number (as
 * strtod sets it); FW_NUMBER_NOT_EXACT with *end past the number and
 * *value untouched; FW_NUMBER_NONE with *end = text.
 */
fw_number_status_t fw_number_parse(const char *text, const char **end, double *value);

#endif /* FW_NUMBER_H */

/*
 * test_board_format.c — the board's printf-free formatter (the image's
 * snprintf, firmware/src/platform/mps2/board_format.h) against glibc's
 * snprintf as the second implementation, conversion by conversion: every
 * flag, width, precision and length the formatter claims, every value
 * class (0, extremes, negatives), and truncation at every buffer size.
 */
#include "test_support.h"

#include <limits.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "board_format.h"

static int ours(char *buffer, size_t size, const char *format, ...)
{
    va_list args;
    int n;
    va_start(args, format);
    n = board_vsnprintf(buffer, size, format, args);
    va_end(args);
    return n;
}

/* Formats with both at every buffer size up to the full length + 1 and
 * fails on the first difference (the format is a literal in each use, so
 * -Wformat checks the arguments). */
#define SAME(...)                                                                                     \
    do {                                                                                              \
        char expected[256];                                                                           \
        char actual[256];                                                                             \
        const int n_expected = snprintf(expected, sizeof expected, __VA_ARGS__);                      \
        size_t size;                                                                                  \
        assert_int_equal(ours(actual, sizeof actual, __VA_ARGS__), n_expected);                       \
        assert_string_equal(actual, expected);                                                        \
        for (size = 0u; size <= (size_t)n_expected + 1u; ++size) {                                    \
            memset(actual, 'x', sizeof actual);                                                       \
            memset(expected, 'x', sizeof expected);                                                   \
            assert_int_equal(ours(actual, size, __VA_ARGS__), snprintf(expected, size, __VA_ARGS__)); \
            assert_memory_equal(actual, expected, size + 1u);                                         \
        }                                                                                             \
        ++checked;                                                                                    \
    } while (0)

static int checked;

static void test_integers_as_glibc(void **state)
{
    static const int ints[] = {0, 1, -1, 42, -42, 9, 10, 99999, INT_MAX, INT_MIN};
    static const unsigned long ulongs[] = {0ul, 1ul, 4294967295ul, ULONG_MAX};
    static const long long llongs[] = {0ll, -1ll, LLONG_MAX, LLONG_MIN};
    size_t i;
    (void)state;
    for (i = 0u; i < sizeof ints / sizeof ints[0]; ++i) {
        const int v = ints[i];
        SAME("%d", v);
        SAME("%i|%5d|%-5d|%05d|%+d|% d|%.3d|%8.3d|%-8.3d|%.0d", v, v, v, v, v, v, v, v, v, v);
        SAME("%u|%x|%X|%o|%#x|%#X|%#o|%08x|%#08x|%.0x", (unsigned)v, (unsigned)v, (unsigned)v, (unsigned)v,
             (unsigned)v, (unsigned)v, (unsigned)v, (unsigned)v, (unsigned)v, (unsigned)v);
        /* an int for %hh / %h on purpose: the formatter must narrow it as C says
         * (clang's -Wformat would rather see a narrowed argument, so not here) */
#if defined(__clang__)
#pragma clang diagnostic push
#pragma clang diagnostic ignored "-Wformat"
#endif
        SAME("%hhd|%hd|%hhu|%hu|%hhx", v, v, (unsigned)v, (unsigned)v, (unsigned)v);
#if defined(__clang__)
#pragma clang diagnostic pop
#endif
        SAME("%*d|%-*d|%.*d|%*.*d", 7, v, 7, v, 4, v, 9, 4, v);
        SAME("%*d", -6, v);
    }
    for (i = 0u; i < sizeof ulongs / sizeof ulongs[0]; ++i) {
        SAME("%lu|%lx|%08lx|%#lo|%20lu", ulongs[i], ulongs[i], ulongs[i], ulongs[i], ulongs[i]);
        SAME("%zu|%zx", (size_t)ulongs[i], (size_t)ulongs[i]);
    }
    for (i = 0u; i < sizeof llongs / sizeof llongs[0]; ++i) {
        SAME("%lld|%llu|%016llx|%+lld|%jd|%td", llongs[i], (unsigned long long)llongs[i],
             (unsigned long long)llongs[i], llongs[i], (intmax_t)llongs[i], (ptrdiff_t)llongs[i]);
    }
}

static void test_strings_characters_and_literals_as_glibc(void **state)
{
    (void)state;
    SAME("plain text");
    SAME("%s", "");
    SAME("%s|%10s|%-10s|%.3s|%10.3s|%-10.3s|%.*s", "navigation", "nav", "nav", "navigation", "navigation",
         "navigation", 2, "navigation");
    SAME("%c%c%c|%3c|%-3c|", 'r', 'i', 'n', 's', 's');
    SAME("100%% |%%d| %s%%", "done");
    /* the firmware's own messages */
    SAME("run ended: %lu samples, %lu missing", 60000ul, 0ul);
    SAME("%s[%d]: out of range; allowed: %s", "gyro.alpha_rad", 2, "[-pi, pi]");
    SAME("PARAM_SET %s: value out of range, unchanged", "ROT_SCHEME");
    SAME("%s:%u: expected 'key = value'", "config", 12u);
    SAME("pc=0x%08lx lr=0x%08lx", 0x00000fc6ul, 0xFFFFFFF9ul);
    SAME("steps=%llu ticks=%llu", 100000ull, 90630000ull);
    print_message("%d formats agree with glibc at every buffer size\n", checked);
}

static void test_floating_point_is_refused_visibly_without_shifting_arguments(void **state)
{
    char buffer[64];
    (void)state;
    assert_int_equal(ours(buffer, sizeof buffer, "%d %f %d %g %s", 1, 2.5, 3, 4.0, "x"), 9);
    assert_string_equal(buffer, "1 ? 3 ? x");
    assert_int_equal(ours(buffer, sizeof buffer, "%k%"), 2); /* unknown: shown as written; a lone % at the end */
    assert_string_equal(buffer, "%k");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_integers_as_glibc),
        cmocka_unit_test(test_strings_characters_and_literals_as_glibc),
        cmocka_unit_test(test_floating_point_is_refused_visibly_without_shifting_arguments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

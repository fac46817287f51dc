/*
 * board_format.c — printf-style formatting without newlib's stdio (see board_format.h).
 */
#include "board_format.h"

#include <stdint.h>
#include <string.h>

typedef struct {
    char *buffer;
    size_t size;
    size_t length; /* what the whole output would need */
} sink_t;

static void put(sink_t *s, char c)
{
    if (s->length + 1u < s->size) {
        s->buffer[s->length] = c;
    }
    ++s->length;
}

static void put_repeated(sink_t *s, char c, int count)
{
    while (count-- > 0) {
        put(s, c);
    }
}

typedef struct {
    int left;  /* '-' */
    int zero;  /* '0' */
    int plus;  /* '+' */
    int space; /* ' ' */
    int alt;   /* '#' */
    int width;
    int precision; /* -1: none */
} spec_t;

/* An integer: digits of magnitude in base, with sign or prefix, padded. */
static void put_integer(sink_t *s, const spec_t *spec, uintmax_t magnitude, int negative, unsigned base, int upper)
{
    char digits[3 * sizeof(uintmax_t) + 2];
    const char *alphabet = upper ? "0123456789ABCDEF" : "0123456789abcdef";
    char sign = 0;
    const char *prefix = "";
    int n = 0;
    int zeros;
    int total;
    while (magnitude != 0u) {
        digits[n++] = alphabet[magnitude % base];
        magnitude /= base;
    }
    if (negative) {
        sign = '-';
    } else if (spec->plus) {
        sign = '+';
    } else if (spec->space) {
        sign = ' ';
    }
    if (spec->alt && base == 16u && n > 0) {
        prefix = upper ? "0X" : "0x";
    }
    /* Precision: minimum digits (0 with value 0 prints nothing); the
     * alternative octal form forces a leading zero. */
    zeros = (spec->precision >= 0) ? spec->precision - n : ((n == 0) ? 1 : 0);
    if (spec->alt && base == 8u && zeros <= 0 && (n == 0 || digits[n - 1] != '0')) {
        zeros = 1;
    }
    if (zeros < 0) {
        zeros = 0;
    }
    total = n + zeros + (sign ? 1 : 0) + (int)strlen(prefix);
    if (spec->zero && !spec->left && spec->precision < 0 && spec->width > total) {
        zeros += spec->width - total;
        total = spec->width;
    }
    if (!spec->left) {
        put_repeated(s, ' ', spec->width - total);
    }
    if (sign) {
        put(s, sign);
    }
    while (*prefix != '\0') {
        put(s, *prefix++);
    }
    put_repeated(s, '0', zeros);
    while (n > 0) {
        put(s, digits[--n]);
    }
    if (spec->left) {
        put_repeated(s, ' ', spec->width - total);
    }
}

static void put_text(sink_t *s, const spec_t *spec, const char *text)
{
    int n = 0;
    if (text == NULL) {
        text = "(null)";
    }
    while (text[n] != '\0' && (spec->precision < 0 || n < spec->precision)) {
        ++n;
    }
    if (!spec->left) {
        put_repeated(s, ' ', spec->width - n);
    }
    for (int i = 0; i < n; ++i) {
        put(s, text[i]);
    }
    if (spec->left) {
        put_repeated(s, ' ', spec->width - n);
    }
}

static int read_number(const char **p)
{
    int n = 0;
    while (**p >= '0' && **p <= '9') {
        if (n < 100000) {
            n = n * 10 + (**p - '0');
        }
        ++*p;
    }
    return n;
}

enum { LEN_NONE,
       LEN_HH,
       LEN_H,
       LEN_L,
       LEN_LL,
       LEN_Z,
       LEN_T,
       LEN_J };

static uintmax_t unsigned_argument(va_list *args, int length)
{
    switch (length) {
    case LEN_HH:
        return (unsigned char)va_arg(*args, unsigned int);
    case LEN_H:
        return (unsigned short)va_arg(*args, unsigned int);
    case LEN_L:
        return va_arg(*args, unsigned long);
    case LEN_LL:
        return va_arg(*args, unsigned long long);
    case LEN_Z:
        return va_arg(*args, size_t);
    case LEN_T:
        return (uintmax_t)va_arg(*args, ptrdiff_t);
    case LEN_J:
        return va_arg(*args, uintmax_t);
    default:
        return va_arg(*args, unsigned int);
    }
}

static intmax_t signed_argument(va_list *args, int length)
{
    switch (length) {
    case LEN_HH:
        return (signed char)va_arg(*args, int);
    case LEN_H:
        return (short)va_arg(*args, int);
    case LEN_L:
        return va_arg(*args, long);
    case LEN_LL:
        return va_arg(*args, long long);
    case LEN_Z:
        return (intmax_t)va_arg(*args, size_t);
    case LEN_T:
        return va_arg(*args, ptrdiff_t);
    case LEN_J:
        return va_arg(*args, intmax_t);
    default:
        return va_arg(*args, int);
    }
}

static int read_length(const char **p)
{
    switch (**p) {
    case 'h':
        ++*p;
        if (**p == 'h') {
            ++*p;
            return LEN_HH;
        }
        return LEN_H;
    case 'l':
        ++*p;
        if (**p == 'l') {
            ++*p;
            return LEN_LL;
        }
        return LEN_L;
    case 'z':
        ++*p;
        return LEN_Z;
    case 't':
        ++*p;
        return LEN_T;
    case 'j':
        ++*p;
        return LEN_J;
    default:
        return LEN_NONE;
    }
}

/* Flags, width and precision of the conversion at *p (after the '%'). */
static void read_spec(const char **p, va_list *args, spec_t *spec)
{
    memset(spec, 0, sizeof *spec);
    spec->precision = -1;
    for (;; ++*p) {
        if (**p == '-') {
            spec->left = 1;
        } else if (**p == '0') {
            spec->zero = 1;
        } else if (**p == '+') {
            spec->plus = 1;
        } else if (**p == ' ') {
            spec->space = 1;
        } else if (**p == '#') {
            spec->alt = 1;
        } else {
            break;
        }
    }
    if (**p == '*') {
        spec->width = va_arg(*args, int);
        if (spec->width < 0) {
            spec->left = 1;
            spec->width = -spec->width;
        }
        ++*p;
    } else {
        spec->width = read_number(p);
    }
    if (**p == '.') {
        ++*p;
        if (**p == '*') {
            spec->precision = va_arg(*args, int);
            ++*p;
        } else {
            spec->precision = read_number(p);
        }
    }
}

static void put_conversion(sink_t *s, const spec_t *spec, int length, char conversion, va_list *args)
{
    switch (conversion) {
    case 'd':
    case 'i': {
        const intmax_t v = signed_argument(args, length);
        const uintmax_t magnitude = (v < 0) ? (uintmax_t)0 - (uintmax_t)v : (uintmax_t)v;
        put_integer(s, spec, magnitude, v < 0, 10u, 0);
        return;
    }
    case 'u':
        put_integer(s, spec, unsigned_argument(args, length), 0, 10u, 0);
        return;
    case 'x':
    case 'X':
        put_integer(s, spec, unsigned_argument(args, length), 0, 16u, conversion == 'X');
        return;
    case 'o':
        put_integer(s, spec, unsigned_argument(args, length), 0, 8u, 0);
        return;
    case 'p': {
        spec_t pointer = *spec;
        pointer.alt = 1;
        put_integer(s, &pointer, (uintmax_t)(uintptr_t)va_arg(*args, void *), 0, 16u, 0);
        return;
    }
    case 'c': {
        const char c[2] = {(char)va_arg(*args, int), '\0'};
        spec_t one = *spec;
        one.precision = -1;
        if (c[0] == '\0') { /* a NUL character is output, and counts */
            put_repeated(s, ' ', one.left ? 0 : one.width - 1);
            put(s, '\0');
            put_repeated(s, ' ', one.left ? one.width - 1 : 0);
            return;
        }
        put_text(s, &one, c);
        return;
    }
    case 's':
        put_text(s, spec, va_arg(*args, const char *));
        return;
    case 'f':
    case 'F':
    case 'e':
    case 'E':
    case 'g':
    case 'G':
    case 'a':
    case 'A':
        (void)va_arg(*args, double);
        put(s, '?');
        return;
    case '%':
        put(s, '%');
        return;
    default:
        /* An unknown conversion: shown as written. */
        put(s, '%');
        put(s, conversion);
        return;
    }
}

int board_vsnprintf(char *buffer, size_t size, const char *format, va_list args)
{
    sink_t s;
    const char *p = format;
    va_list ap;
    s.buffer = buffer;
    s.size = size;
    s.length = 0u;
    va_copy(ap, args);
    while (*p != '\0') {
        spec_t spec;
        int length;
        char conversion;
        if (*p != '%') {
            put(&s, *p++);
            continue;
        }
        ++p;
        read_spec(&p, &ap, &spec);
        length = read_length(&p);
        conversion = *p;
        if (conversion == '\0') {
            break;
        }
        ++p;
        put_conversion(&s, &spec, length, conversion, &ap);
    }
    va_end(ap);
    if (size > 0u) {
        buffer[(s.length < size) ? s.length : size - 1u] = '\0';
    }
    return (s.length > 0x7FFFFFFFu) ? 0x7FFFFFFF : (int)s.length;
}

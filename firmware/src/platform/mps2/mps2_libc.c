/*
 * mps2_libc.c — what the image provides to newlib itself: snprintf and
 * vsnprintf without newlib's stdio (board_format.h), and the assertion
 * handler newlib's own code may call, reporting through the board's panic
 * instead of newlib's fiprintf, which would pull its stdio in.  No _sbrk:
 * the image has no heap.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "board.h"
#include "board_format.h"

int vsnprintf(char *buffer, size_t size, const char *format, va_list args)
{
    return board_vsnprintf(buffer, size, format, args);
}

int snprintf(char *buffer, size_t size, const char *format, ...)
{
    va_list args;
    int n;
    va_start(args, format);
    n = board_vsnprintf(buffer, size, format, args);
    va_end(args);
    return n;
}

/* No heap: no _sbrk either, so that anything in newlib that would
 * allocate (strtod's big numbers, stdio's buffers) fails to link instead
 * of finding one.  The configuration's numbers are read by fw_number.h. */

/* --------------------------------------------------------- assertions */

void __assert_func(const char *file, int line, const char *function, const char *expression);

void __assert_func(const char *file, int line, const char *function, const char *expression)
{
    char text[160];
    (void)snprintf(text, sizeof text, "assertion failed: %s:%d: %s: %s", file, line,
                   (function != NULL) ? function : "?", expression);
    board_panic(text);
}

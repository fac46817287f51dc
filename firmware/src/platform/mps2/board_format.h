/*
 * board_format.h — printf-style formatting without newlib's stdio: what the
 * image's snprintf and vsnprintf are (mps2_libc.c; the board's code calls
 * them by their standard names), so that the app's
 * messages (STATUSTEXT, configuration errors) come out as on the Linux
 * target without linking newlib's printf family (tools/mcu-report.sh fails
 * the image if it is linked).
 *
 * Conversions: d i u x X o c s p %, with the flags - 0 + space #, a width and
 * a precision (numbers or *) and the length modifiers hh h l ll z t j: the
 * C99 semantics for these, checked against glibc's snprintf by
 * tests/c/test_board_format.c.  Floating point (f F e E g G a A) is not
 * formatted: the argument is consumed and "?" is written, so that nothing
 * silently shifts the arguments after it (the firmware prints no floating
 * point number: doubles go out as MAVLink fields or hex bits).
 *
 * Pure C99: no heap, no globals; time linear in the output.
 */
#ifndef BOARD_FORMAT_H
#define BOARD_FORMAT_H

#include <stdarg.h>
#include <stddef.h>

/** As vsnprintf: writes at most size - 1 characters and a NUL (if size >
 *  0) and returns the length the whole output would have had. */
int board_vsnprintf(char *buffer, size_t size, const char *format, va_list args);

#endif /* BOARD_FORMAT_H */

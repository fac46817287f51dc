/*
 * config_file.c — reads the configuration file for the app's parser (see config_file.h).
 *
 * A byte at a time through stdio's buffer, so that a line of any length is
 * one line: the parser never sees a piece of one (the tail of a long comment
 * is never taken for a key), line numbers count real lines, and the time is
 * bounded by the file's size (FW_CONFIG_FILE_MAX).
 */
#define _POSIX_C_SOURCE 200809L

#include "config_file.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

static int read_failed(const char *name, char *error, size_t error_size)
{
    (void)snprintf(error, error_size, "%s: cannot read: %s", name, strerror(errno != 0 ? errno : EIO));
    return -1;
}

/* One complete line of the text (n bytes in line, NUL-terminated); too_long:
 * bytes were dropped past FW_CONFIG_LINE_MAX. */
static int take_line(fw_config_t *config, char *line, int too_long, const char *name, unsigned line_no,
                     char *error, size_t error_size)
{
    if (too_long && strchr(line, '#') == NULL) {
        /* Only a comment may run past the limit: its tail is dropped unread. */
        (void)snprintf(error, error_size, "%s:%u: line longer than %d bytes (only a # comment may be longer)", name,
                       line_no, FW_CONFIG_LINE_MAX);
        return -1;
    }
    return fw_config_parse_line(config, line, name, line_no, error, error_size);
}

int fw_config_load_stream(fw_config_t *config, FILE *file, const char *name, char *error, size_t error_size)
{
    char line[FW_CONFIG_LINE_MAX + 1];
    size_t n = 0u;
    size_t total = 0u;
    int too_long = 0;
    unsigned line_no = 1u;
    for (;;) {
        const int c = getc(file);
        if (c == EOF) {
            if (ferror(file)) {
                return read_failed(name, error, error_size);
            }
            if (n == 0u && !too_long) {
                return 0; /* the last line had its newline, or the file is empty */
            }
            line[n] = '\0';
            return take_line(config, line, too_long, name, line_no, error, error_size);
        }
        if (++total > (size_t)FW_CONFIG_FILE_MAX) {
            (void)snprintf(error, error_size, "%s: larger than %d bytes: not a configuration file", name,
                           FW_CONFIG_FILE_MAX);
            return -1;
        }
        if (c == '\0') {
            (void)snprintf(error, error_size, "%s:%u: a NUL byte: not a text file", name, line_no);
            return -1;
        }
        if (c == '\n') {
            line[n] = '\0';
            if (take_line(config, line, too_long, name, line_no, error, error_size) != 0) {
                return -1;
            }
            n = 0u;
            too_long = 0;
            ++line_no;
        } else if (n < (size_t)FW_CONFIG_LINE_MAX) {
            line[n++] = (char)c;
        } else {
            too_long = 1;
        }
    }
}

int fw_config_load_file(fw_config_t *config, const char *path, char *error, size_t error_size)
{
    struct stat st;
    int rc;
    FILE *file = fopen(path, "r");
    if (file == NULL) {
        (void)snprintf(error, error_size, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    /* A directory opens but reads nothing; a device or pipe may never end. */
    if (fstat(fileno(file), &st) != 0 || !S_ISREG(st.st_mode)) {
        (void)snprintf(error, error_size, "%s: not a regular file (a directory, device or pipe)", path);
        (void)fclose(file);
        return -1;
    }
    errno = 0;
    rc = fw_config_load_stream(config, file, path, error, error_size);
    (void)fclose(file);
    return rc;
}

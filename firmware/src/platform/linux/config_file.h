/*
 * config_file.h — the Linux target's configuration file: read a line at a
 * time and handed to the app's parser (fw_config.h).
 */
#ifndef CONFIG_FILE_H
#define CONFIG_FILE_H

#include <stddef.h>
#include <stdio.h>

#include "fw_config.h"

/** Longest line, newline excluded: a longer one is an error unless it holds
 *  a `#` within these bytes (a comment's tail is dropped unread). */
#define FW_CONFIG_LINE_MAX 1023
/** Largest configuration text (bytes): reading is bounded by it. */
#define FW_CONFIG_FILE_MAX (1024 * 1024)

/**
 * Reads the file at `path` over *config.  Returns 0, or -1 with a message in
 * error[0 .. error_size): "path: cannot open: reason", "path: not a regular
 * file (...)" (a directory, device, FIFO: refused before reading), or what
 * fw_config_load_stream() says.
 */
int fw_config_load_file(fw_config_t *config, const char *path, char *error, size_t error_size);

/**
 * Reads a configuration text from `file` (name is for messages) line by
 * line into fw_config_parse_line().  Lines of any length are whole lines;
 * a line longer than FW_CONFIG_LINE_MAX is "name:line: line longer than ..."
 * unless it is a comment; a NUL byte ("not a text file"), a read error or
 * more than FW_CONFIG_FILE_MAX bytes stop it with a message too.  The last
 * line needs no newline.  Returns 0 or -1.
 */
int fw_config_load_stream(fw_config_t *config, FILE *file, const char *name, char *error, size_t error_size);

#endif /* CONFIG_FILE_H */

/*
 * args.h — rins-fw's command line (main.c's top comment lists the options
 * and what they do): the options, and the configuration they make, the
 * defaults (fw_config_default) overridden by the file of --config and then
 * by each -s KEY=VALUE, in the order given.
 */
#ifndef ARGS_H
#define ARGS_H

#include <stddef.h>
#include <stdint.h>

#include "fw_config.h"
#include "mavlink_udp.h" /* FW_MAVLINK_UDP_ALLOW_MAX */

/** The options of one run (strings point into argv). */
typedef struct {
    const char *can_spec;
    const char *config_path;
    const char *mavlink_target;
    const char *mavlink_key_path;
    const char *mavlink_allow[FW_MAVLINK_UDP_ALLOW_MAX];
    size_t n_mavlink_allow;
    char mavlink_bind_host[64];
    uint16_t mavlink_bind_port;
    int exit_on_end;
    int parent_death;
    double idle_timeout_s; /* 0: none */
    int quiet;
} fw_args_t;

/**
 * Parses argv[1 .. argc) into *args (MAVLink target udp:127.0.0.1:14550 and
 * bind address 127.0.0.1:0 unless given) and *config.  Returns 0, or -1 after
 * one line "rins-fw: what is wrong" on stderr (with the usage after an
 * unknown option or without --can, which is required).  --help and -h print
 * the usage on stdout and exit with status 0.
 */
int fw_args_parse(int argc, char **argv, fw_args_t *args, fw_config_t *config);

#endif /* ARGS_H */

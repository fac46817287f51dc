/*
 * args.c — rins-fw's command line into options and the configuration (see
 * args.h).
 */
#include "args.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config_file.h"

/* Longest KEY of -s KEY=VALUE (the value may be of any length). */
#define ASSIGNMENT_KEY_MAX 127

static void usage(FILE *to)
{
    fprintf(to, "usage: rins-fw --can SPEC [--config FILE] [-s KEY=VALUE]... [--mavlink udp:HOST:PORT]\n"
                "               [--mavlink-bind HOST:PORT] [--mavlink-allow HOST[:PORT]]... [--mavlink-key FILE]\n"
                "               [--exit-on-end] [--parent-death] [--idle-timeout S] [--quiet]\n"
                "  SPEC: socketcan:IFNAME | udp:127.0.0.1:LOCALPORT:PEERPORT\n");
}

static int parse_bind(const char *text, fw_args_t *o)
{
    const char *colon = strrchr(text, ':');
    char *end = NULL;
    long port;
    size_t n;
    if (colon == NULL) {
        return -1;
    }
    n = (size_t)(colon - text);
    if (n == 0u || n >= sizeof o->mavlink_bind_host) {
        return -1;
    }
    memcpy(o->mavlink_bind_host, text, n);
    o->mavlink_bind_host[n] = '\0';
    port = strtol(colon + 1, &end, 10);
    if (end == colon + 1 || *end != '\0' || port < 0 || port > 65535) {
        return -1;
    }
    o->mavlink_bind_port = (uint16_t)port;
    return 0;
}

/* Options and the configuration (file first, then -s overrides in order). */
int fw_args_parse(int argc, char **argv, fw_args_t *o, fw_config_t *config)
{
    int i;
    char error[512];
    memset(o, 0, sizeof *o);
    o->mavlink_target = "udp:127.0.0.1:14550";
    (void)snprintf(o->mavlink_bind_host, sizeof o->mavlink_bind_host, "127.0.0.1");
    fw_config_default(config);
    for (i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--config") == 0 && i + 1 < argc) {
            o->config_path = argv[++i];
            if (fw_config_load_file(config, o->config_path, error, sizeof error) != 0) {
                fprintf(stderr, "rins-fw: %s\n", error);
                return -1;
            }
        } else if (strcmp(argv[i], "-s") == 0 && i + 1 < argc) {
            /* The key is copied (bounded), the value used where it is: no
             * length limit, nothing cut off. */
            const char *assignment = argv[++i];
            const char *eq = strchr(assignment, '=');
            char key[ASSIGNMENT_KEY_MAX + 1];
            size_t key_length;
            if (eq == NULL) {
                fprintf(stderr, "rins-fw: -s %s: expected KEY=VALUE\n", assignment);
                return -1;
            }
            key_length = (size_t)(eq - assignment);
            if (key_length > ASSIGNMENT_KEY_MAX) {
                fprintf(stderr, "rins-fw: -s: key longer than %d characters (see docs/firmware.md for the keys)\n",
                        ASSIGNMENT_KEY_MAX);
                return -1;
            }
            memcpy(key, assignment, key_length);
            key[key_length] = '\0';
            if (fw_config_set(config, key, eq + 1, error, sizeof error) != 0) {
                fprintf(stderr, "rins-fw: -s: %s\n", error);
                return -1;
            }
        } else if (strcmp(argv[i], "--can") == 0 && i + 1 < argc) {
            o->can_spec = argv[++i];
        } else if (strcmp(argv[i], "--mavlink") == 0 && i + 1 < argc) {
            o->mavlink_target = argv[++i];
        } else if (strcmp(argv[i], "--mavlink-bind") == 0 && i + 1 < argc) {
            if (parse_bind(argv[++i], o) != 0) {
                fprintf(stderr, "rins-fw: --mavlink-bind %s: expected HOST:PORT\n", argv[i]);
                return -1;
            }
        } else if (strcmp(argv[i], "--mavlink-key") == 0 && i + 1 < argc) {
            o->mavlink_key_path = argv[++i];
        } else if (strcmp(argv[i], "--mavlink-allow") == 0 && i + 1 < argc) {
            if (o->n_mavlink_allow >= FW_MAVLINK_UDP_ALLOW_MAX) {
                fprintf(stderr, "rins-fw: --mavlink-allow: at most %d senders\n", FW_MAVLINK_UDP_ALLOW_MAX);
                return -1;
            }
            o->mavlink_allow[o->n_mavlink_allow++] = argv[++i];
        } else if (strcmp(argv[i], "--exit-on-end") == 0) {
            o->exit_on_end = 1;
        } else if (strcmp(argv[i], "--parent-death") == 0) {
            o->parent_death = 1;
        } else if (strcmp(argv[i], "--idle-timeout") == 0 && i + 1 < argc) {
            char *end = NULL;
            const double v = strtod(argv[++i], &end);
            if (end == argv[i] || *end != '\0' || !(v > 0.0 && v <= 86400.0)) {
                fprintf(stderr, "rins-fw: --idle-timeout %s: expected seconds in (0, 86400]\n", argv[i]);
                return -1;
            }
            o->idle_timeout_s = v;
        } else if (strcmp(argv[i], "--quiet") == 0) {
            o->quiet = 1;
        } else if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            usage(stdout);
            exit(0);
        } else {
            fprintf(stderr, "rins-fw: unknown or incomplete option '%s'\n", argv[i]);
            usage(stderr);
            return -1;
        }
    }
    if (o->can_spec == NULL) {
        fprintf(stderr, "rins-fw: --can is required\n");
        usage(stderr);
        return -1;
    }
    return 0;
}

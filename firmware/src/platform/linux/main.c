/*
 * main.c — the Linux virtual target: rins-fw.
 *
 *   rins-fw --can SPEC [--config FILE] [-s KEY=VALUE]... [--mavlink udp:HOST:PORT]
 *           [--mavlink-bind HOST:PORT] [--exit-on-end] [--quiet]
 *
 *   --can socketcan:vcan0 | udp:127.0.0.1:LOCALPORT:PEERPORT   (rins_can.h)
 *   --mavlink     where the telemetry goes (default udp:127.0.0.1:14550)
 *   --mavlink-bind the local MAVLink socket, where a GCS sends PARAM_* and
 *                 COMMAND_LONG (default 127.0.0.1:0, printed at start)
 *   --exit-on-end  exit after HOST_CONTROL run_end has been answered
 *
 * One thread, one poll loop over the CAN link, the MAVLink socket and a
 * signalfd: SIGINT and SIGTERM are read from the signalfd (no handler, no
 * global flag), so the loop stops cleanly, sends its last status, flushes
 * and closes.  Each turn of the loop is bounded: at most FRAMES_PER_TURN
 * frames read and STEPS_PER_TURN navigation steps (the app takes at most
 * FW_APP_MAX_STEPS_PER_CALL per call, fw_app.h), so however the input
 * floods, acks, MAVLink and signals are served every turn.  Frames to send
 * wait in a queue until the link takes them (can_tx_queue.h): none is lost
 * to a full transmit queue; while the queue is nearly full, no input is read.  The navigation runs on the samples' clock (sample count x
 * step), never on the wall clock; the wall clock only times out late samples.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <time.h>
#include <unistd.h>

#include "can_tx_queue.h"
#include "config_file.h"
#include "fw_app.h"
#include "fw_config.h"
#include "fw_mavlink.h"
#include "mavlink_udp.h"
#include "rins_can.h"

/* The bounds of one main-loop turn (see the top of this file). */
#define FRAMES_PER_TURN 256u
#define STEPS_PER_TURN 256u
#define POLL_CALLS_PER_TURN (STEPS_PER_TURN / FW_APP_MAX_STEPS_PER_CALL)

typedef struct {
    const char *can_spec;
    const char *config_path;
    const char *mavlink_target;
    char mavlink_bind_host[64];
    uint16_t mavlink_bind_port;
    int exit_on_end;
    int quiet;
} options_t;

static void usage(FILE *to)
{
    fprintf(to, "usage: rins-fw --can SPEC [--config FILE] [-s KEY=VALUE]... [--mavlink udp:HOST:PORT]\n"
                "               [--mavlink-bind HOST:PORT] [--exit-on-end] [--quiet]\n"
                "  SPEC: socketcan:IFNAME | udp:127.0.0.1:LOCALPORT:PEERPORT\n");
}

static double wall_seconds(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int parse_bind(const char *text, options_t *o)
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
static int parse_arguments(int argc, char **argv, options_t *o, fw_config_t *config)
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
            char assignment[512];
            char *eq;
            (void)snprintf(assignment, sizeof assignment, "%s", argv[++i]);
            eq = strchr(assignment, '=');
            if (eq == NULL) {
                fprintf(stderr, "rins-fw: -s %s: expected KEY=VALUE\n", assignment);
                return -1;
            }
            *eq = '\0';
            if (fw_config_set(config, assignment, eq + 1, error, sizeof error) != 0) {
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
        } else if (strcmp(argv[i], "--exit-on-end") == 0) {
            o->exit_on_end = 1;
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

/* Moves what the application produced on: CAN frames into the transmit
 * queue, telemetry and texts into MAVLink. */
static void drain(fw_outbox_t *out, fw_app_t *app, can_tx_queue_t *txq, fw_mavlink_t *mav)
{
    size_t i;
    for (i = 0u; i < out->n_frames; ++i) {
        if (can_tx_queue_push(txq, &out->frames[i]) != 0) {
            ++app->counters.outbox_overflow; /* counted, never silent (the back-pressure prevents it) */
        }
    }
    for (i = 0u; i < out->n_telemetry; ++i) {
        fw_mavlink_pack_telemetry(mav, app, &out->telemetry[i]);
    }
    for (i = 0u; i < out->n_texts; ++i) {
        fw_mavlink_pack_text(mav, out->texts[i].severity, out->texts[i].text);
    }
    out->n_frames = 0u;
    out->n_telemetry = 0u;
    out->n_texts = 0u;
}

/* Room in the transmit queue for everything one more call can produce. */
static int may_produce(const can_tx_queue_t *txq)
{
    return can_tx_queue_room(txq) >= FW_OUTBOX_FRAMES;
}

static int make_signalfd(void)
{
    sigset_t mask;
    (void)sigemptyset(&mask);
    (void)sigaddset(&mask, SIGINT);
    (void)sigaddset(&mask, SIGTERM);
    if (sigprocmask(SIG_BLOCK, &mask, NULL) != 0) {
        return -1;
    }
    return signalfd(-1, &mask, SFD_CLOEXEC);
}

/* A fw_app_t is big (it holds the navigation state): it lives here, in
 * main's frame, for the whole run, and is passed by pointer. */
static int run(const options_t *o, const fw_config_t *config)
{
    fw_app_t app;
    fw_outbox_t out;
    rins_can_link_t link;
    can_tx_queue_t txq;
    fw_mavlink_udp_t udp;
    fw_mavlink_t *mav = &udp.mav;
    char error[512];
    int sig_fd;
    int rc;
    int status = 0;
    double last_hello = 0.0;
    double last_idle_heartbeat = 0.0;
    int ended_reported = 0;
    int more_work = 0;

    if (fw_app_init(&app, config, error, sizeof error) != 0) {
        fprintf(stderr, "rins-fw: invalid configuration: %s\n", error);
        return 2;
    }
    memset(&out, 0, sizeof out);
    can_tx_queue_init(&txq);
    rc = rins_can_open(&link, o->can_spec);
    if (rc != 0) {
        fprintf(stderr, "rins-fw: --can %s: %s\n", o->can_spec, rins_can_strerror(rc));
        return 2;
    }
    if (fw_mavlink_udp_open(&udp, o->mavlink_target, o->mavlink_bind_host, o->mavlink_bind_port, config->system_id,
                        config->component_id) != 0) {
        fprintf(stderr, "rins-fw: MAVLink %s (bind %s:%u): %s\n", o->mavlink_target, o->mavlink_bind_host,
                (unsigned)o->mavlink_bind_port, strerror(errno));
        rins_can_close(&link);
        return 2;
    }
    sig_fd = make_signalfd();
    if (sig_fd < 0) {
        fprintf(stderr, "rins-fw: signalfd: %s\n", strerror(errno));
        fw_mavlink_udp_close(&udp);
        rins_can_close(&link);
        return 2;
    }
    if (!o->quiet) {
        fprintf(stderr, "rins-fw: CAN %s, MAVLink to %s, MAVLink commands on port %d\n", o->can_spec,
                o->mavlink_target, fw_mavlink_udp_local_port(&udp));
    }
    fw_mavlink_pack_text(mav, 6u, "rins-fw started");
    fw_mavlink_flush(mav);

    for (;;) {
        struct pollfd fds[3];
        rins_can_frame_t frame;
        double now;
        int ready;
        int tx_busy = 0;
        uint32_t frames = 0u;
        uint32_t steps = 0u;
        uint32_t calls;
        fds[0].fd = rins_can_fileno(&link);
        fds[0].events = POLLIN;
        fds[1].fd = udp.fd;
        fds[1].events = POLLIN;
        fds[2].fd = sig_fd;
        fds[2].events = POLLIN;
        /* no wait while work is left from the last turn (budget, backlog, busy link) */
        ready = poll(fds, 3, more_work ? 0 : 50);
        now = wall_seconds();
        if (ready < 0 && errno != EINTR) {
            fprintf(stderr, "rins-fw: poll: %s\n", strerror(errno));
            status = 1;
            break;
        }
        if (ready > 0 && (fds[2].revents & POLLIN) != 0) {
            struct signalfd_siginfo info;
            (void)read(sig_fd, &info, sizeof info);
            if (!o->quiet) {
                fprintf(stderr, "rins-fw: signal %u: stopping\n", (unsigned)info.ssi_signo);
            }
            break;
        }
        /* Input, within the turn's budget (a UDP link may hold frames of a
         * datagram read earlier while its socket is not readable: always
         * try).  Acks go out batched, once per turn. */
        while (frames < FRAMES_PER_TURN && steps < STEPS_PER_TURN && fw_app_ready(&app) && may_produce(&txq)) {
            /* a receive error (e.g. ICMP port unreachable on UDP) is not fatal: try again next turn */
            if (rins_can_receive(&link, &frame, 0) != 1) {
                break;
            }
            steps += fw_app_on_frame(&app, &frame, now, &out);
            ++frames;
            if (out.n_frames > FW_OUTBOX_FRAMES / 2u || out.n_telemetry > 0u || out.n_texts > 0u) {
                drain(&out, &app, &txq, mav);
            }
        }
        /* Work left by the frames (a gap being filled, a full reorder
         * buffer, a run end) and timeouts, still within the budget. */
        for (calls = 0u; calls < POLL_CALLS_PER_TURN && may_produce(&txq); ++calls) {
            steps += fw_app_poll(&app, now, &out);
            drain(&out, &app, &txq, mav);
            if (steps >= STEPS_PER_TURN || !fw_app_pending(&app)) {
                break;
            }
        }
        fw_app_flush_ack(&app, &out);
        if (ready > 0 && (fds[1].revents & POLLIN) != 0) {
            fw_mavlink_udp_poll(&udp, &app, &out);
        }
        if (!app.started && now - last_hello >= 0.1) {
            fw_app_hello(&app, &out);
            last_hello = now;
        }
        if (!app.started && now - last_idle_heartbeat >= 1.0) {
            /* Before the samples start, a GCS still sees the component. */
            fw_mavlink_pack_status(mav, &app, fw_app_faults(&app));
            last_idle_heartbeat = now;
        }
        drain(&out, &app, &txq, mav);
        app.counters.frames_sent += (uint32_t)can_tx_queue_pump(&txq, &link, &tx_busy);
        fw_mavlink_flush(mav);
        more_work = frames >= FRAMES_PER_TURN || steps >= STEPS_PER_TURN || !fw_app_ready(&app) ||
                    fw_app_pending(&app) || tx_busy || !may_produce(&txq);
        if (app.ended && !ended_reported && txq.count == 0u && !tx_busy) {
            ended_reported = 1;
            if (o->exit_on_end) {
                break;
            }
        }
    }

    /* Clean stop: last status out, everything flushed and closed. */
    fw_app_status_frames(&app, &out);
    drain(&out, &app, &txq, mav);
    {
        /* the last frames get a few more tries (each waits RINS_CAN_TX_WAIT_MS at most) */
        int tries;
        int tx_busy = 1;
        for (tries = 0; tries < 10 && tx_busy; ++tries) {
            app.counters.frames_sent += (uint32_t)can_tx_queue_pump(&txq, &link, &tx_busy);
        }
    }
    fw_mavlink_pack_status(mav, &app, fw_app_faults(&app));
    fw_mavlink_pack_text(mav, 5u, "rins-fw stopped");
    fw_mavlink_flush(mav);
    if (!o->quiet) {
        const fw_counters_t *c = &app.counters;
        rins_can_stats_t ls;
        rins_can_get_stats(&link, &ls);
        fprintf(stderr, "rins-fw: CAN transmit: %lu retries on a full queue, %lu waits of %d ms given up and "
                        "sent later, %lu failed; %lu frames left unsent\n",
                (unsigned long)ls.tx_retries, (unsigned long)ls.tx_busy, RINS_CAN_TX_WAIT_MS,
                (unsigned long)(ls.tx_errors + txq.failed), (unsigned long)txq.count);
        fprintf(stderr,
                "rins-fw: %lu steps; IMU frames %lu, missing %lu, duplicate %lu, out of order %lu, timeouts %lu; "
                "encoder stale %lu, jumps %lu; unknown %lu, malformed %lu; frames sent %lu; outbox overflow %lu\n",
                (unsigned long)c->steps, (unsigned long)c->imu_received, (unsigned long)c->imu_missing,
                (unsigned long)c->imu_duplicate, (unsigned long)c->imu_out_of_order, (unsigned long)c->imu_timeouts,
                (unsigned long)c->encoder_stale, (unsigned long)c->encoder_jump, (unsigned long)c->unknown_frames,
                (unsigned long)c->malformed_frames, (unsigned long)c->frames_sent, (unsigned long)c->outbox_overflow);
    }
    (void)close(sig_fd);
    fw_mavlink_udp_close(&udp);
    rins_can_close(&link);
    return status;
}

int main(int argc, char **argv)
{
    options_t options;
    fw_config_t config;
    if (parse_arguments(argc, argv, &options, &config) != 0) {
        return 2;
    }
    return run(&options, &config);
}

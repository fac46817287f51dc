/*
 * main.c — the Linux virtual target: rins-fw.
 *
 *   rins-fw --can SPEC [--config FILE] [-s KEY=VALUE]... [--mavlink udp:HOST:PORT]
 *           [--mavlink-bind HOST:PORT] [--mavlink-allow HOST[:PORT]]... [--mavlink-key FILE]
 *           [--exit-on-end] [--parent-death] [--idle-timeout S] [--quiet]
 *
 *   --can socketcan:vcan0 | udp:127.0.0.1:LOCALPORT:PEERPORT   (rins_can.h)
 *   --mavlink     where the telemetry goes (default udp:127.0.0.1:14550)
 *   --mavlink-bind the local MAVLink socket, where a GCS sends PARAM_* and
 *                 COMMAND_* (default 127.0.0.1:0, printed at start)
 *   --mavlink-allow only these senders may talk to it (repeatable; default: anyone)
 *   --mavlink-key  MAVLink 2 signing with the key in FILE (64 hex digits, or a
 *                 MAVProxy passphrase: fw_mavlink.h, docs/hil.md)
 *   --exit-on-end  exit after HOST_CONTROL run_end has been answered
 *   --parent-death exit when the process that started rins-fw exits, however
 *                  it ends (SIGKILL included): PR_SET_PDEATHSIG, plus a check
 *                  of the parent every loop turn (for the race at start)
 *   --idle-timeout S  exit after S seconds (wall time) without any CAN
 *                  input, before the run starts or during it
 *
 * Exit status (the stop's reason is also one stderr line, "rins-fw:
 * stopped: REASON", printed even with --quiet, and a STATUSTEXT):
 *   0  stopped as asked: end of run (--exit-on-end), SIGINT or SIGTERM
 *   1  an I/O failure during the run (poll; a CAN send that failed, which
 *      is also reported on stderr when it first happens)
 *   2  usage, configuration or opening the sockets
 *   3  idle timeout (--idle-timeout)
 *   4  the parent process exited (--parent-death)
 *
 * One thread, one poll loop over the CAN link, the MAVLink socket and a
 * signalfd: SIGINT and SIGTERM are read from the signalfd (no handler, no
 * global flag), so the loop stops cleanly, sends its last status, flushes
 * and closes.  Each turn of the loop is bounded: at most FRAMES_PER_TURN
 * frames read and STEPS_PER_TURN navigation steps (the app takes at most
 * FW_APP_MAX_STEPS_PER_CALL per call, fw_app.h), so however the input
 * floods, acks, MAVLink and signals are served every turn.  Frames to send
 * wait in a queue until the link takes them (can_tx_queue.h): none is lost
 * to a full transmit queue; while the queue is nearly full, no input is
 * read.  The navigation runs on the samples' clock (sample count x step),
 * never on the wall clock; the wall clock only times out late samples and
 * an idle link.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/signalfd.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

#include "args.h"
#include "can_tx_queue.h"
#include "fw_app.h"
#include "fw_config.h"
#include "fw_mavlink.h"
#include "mavlink_udp.h"
#include "rins_can.h"

/* Exit status (see the top of this file). */
#define EXIT_STOPPED 0
#define EXIT_IO_FAILURE 1
#define EXIT_USAGE 2
#define EXIT_IDLE 3
#define EXIT_PARENT_DIED 4

/* The bounds of one main-loop turn (see the top of this file). */
#define FRAMES_PER_TURN 256u
#define STEPS_PER_TURN 256u
#define POLL_CALLS_PER_TURN (STEPS_PER_TURN / FW_APP_MAX_STEPS_PER_CALL)

static double wall_seconds(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* MAVLink 2 signing's clock: 10 us units since 2015-01-01 00:00 UTC. */
static uint64_t signing_time(void)
{
    struct timespec ts;
    const time_t epoch_2015 = 1420070400;
    (void)clock_gettime(CLOCK_REALTIME, &ts);
    if (ts.tv_sec < epoch_2015) {
        return 0u;
    }
    return (uint64_t)(ts.tv_sec - epoch_2015) * 100000u + (uint64_t)ts.tv_nsec / 10000u;
}

/* The key file (fw_mavlink_key_from_text says what it may hold). */
static int load_key(const char *path, uint8_t key[FW_MAVLINK_KEY_LEN])
{
    char text[1024];
    size_t n;
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "rins-fw: --mavlink-key %s: %s\n", path, strerror(errno));
        return -1;
    }
    n = fread(text, 1u, sizeof text, f);
    (void)fclose(f);
    if (n == sizeof text || fw_mavlink_key_from_text(text, n, key) < 0) {
        fprintf(stderr,
                "rins-fw: --mavlink-key %s: not a key (expected 64 hex digits, or a passphrase: one word of "
                "printable ASCII, 1 to 255 characters)\n",
                path);
        return -1;
    }
    return 0;
}

/* The link's counters for the app (FW_LINK_STATUS, NAMED_VALUE_FLOAT). */
static void link_stats_source(void *context, fw_link_stats_t *stats)
{
    rins_can_stats_t s;
    rins_can_get_stats((const rins_can_link_t *)context, &s);
    stats->rx_malformed = fw_app_saturate_u32(s.rx_malformed);
    stats->rx_foreign = fw_app_saturate_u32(s.rx_foreign);
    stats->rx_seq_gaps = fw_app_saturate_u32(s.rx_seq_gaps);
    stats->tx_errors = fw_app_saturate_u32(s.tx_errors);
    stats->tx_retries = fw_app_saturate_u32(s.tx_retries);
}

/* Frames the link refused with a hard error since the last look (the
 * transmit queue counts them): said at once on stderr and in a STATUSTEXT
 * the first time, counted every time (the stop line, exit status 1). */
static void check_send_failures(const can_tx_queue_t *txq, const rins_can_link_t *link, uint64_t *reported,
                                int *failures, fw_mavlink_t *mav)
{
    if (txq->failed == *reported) {
        return;
    }
    if (*failures == 0) {
        fprintf(stderr, "rins-fw: CAN send failed: %s%s%s; frames dropped, exit status will be 1\n",
                rins_can_strerror(txq->last_error), (link->os_errno != 0) ? ": " : "",
                (link->os_errno != 0) ? strerror(link->os_errno) : "");
        fw_mavlink_pack_text(mav, 3u, "CAN send failed: frames dropped");
    }
    *failures += (int)(txq->failed - *reported);
    *reported = txq->failed;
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

/* Why the loop stopped: the exit status and the words for stderr and STATUSTEXT. */
typedef struct {
    int status;
    char text[FW_TEXT_LEN + 1];
} stop_t;

static void stop_because(stop_t *stop, int status, const char *text)
{
    stop->status = status;
    (void)snprintf(stop->text, sizeof stop->text, "%s", text);
}

/* The parent is gone when getppid() no longer gives the one we started with. */
static int parent_gone(const fw_args_t *o, pid_t parent)
{
    return o->parent_death && getppid() != parent;
}

static void print_counters(const fw_app_t *app, const rins_can_link_t *link)
{
    const fw_counters_t *c = &app->counters;
    rins_can_stats_t s;
    rins_can_get_stats(link, &s);
    fprintf(stderr,
            "rins-fw: %lu steps; IMU frames %lu, missing %lu, duplicate %lu, out of order %lu, re-sequenced %lu, "
            "timeouts %lu; "
            "encoder stale %lu, jumps %lu; unknown %lu, malformed %lu; frames sent %lu; outbox overflow %lu; "
            "navigation invalid %lu, re-initialised %lu; link: malformed %lu, foreign %lu, seq gaps %lu, "
            "tx errors %lu, tx retries %lu\n",
            (unsigned long)c->steps, (unsigned long)c->imu_received, (unsigned long)c->imu_missing,
            (unsigned long)c->imu_duplicate, (unsigned long)c->imu_out_of_order, (unsigned long)c->imu_reordered,
            (unsigned long)c->imu_timeouts, (unsigned long)c->encoder_stale, (unsigned long)c->encoder_jump,
            (unsigned long)c->unknown_frames, (unsigned long)c->malformed_frames, (unsigned long)c->frames_sent,
            (unsigned long)c->outbox_overflow, (unsigned long)c->nav_invalid, (unsigned long)c->nav_reinits, (unsigned long)s.rx_malformed,
            (unsigned long)s.rx_foreign, (unsigned long)s.rx_seq_gaps, (unsigned long)s.tx_errors,
            (unsigned long)s.tx_retries);
}

/* A fw_app_t is big (it holds the navigation state): it lives here, in
 * main's frame, for the whole run, and is passed by pointer. */
static int run(const fw_args_t *o, const fw_config_t *config)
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
    int send_failures = 0;
    double last_hello = 0.0;
    double last_idle_heartbeat = 0.0;
    double last_can_input;
    int ended_reported = 0;
    size_t i;
    const pid_t parent = getppid();
    stop_t stop;
    int more_work = 0;
    uint64_t failures_reported = 0u;

    stop_because(&stop, EXIT_STOPPED, "");
    if (fw_app_init(&app, config, error, sizeof error) != 0) {
        fprintf(stderr, "rins-fw: invalid configuration: %s\n", error);
        return EXIT_USAGE;
    }
    memset(&out, 0, sizeof out);
    /* Before any socket: a parent already gone is not waited for. */
    if (o->parent_death && (prctl(PR_SET_PDEATHSIG, SIGTERM) != 0 || parent_gone(o, parent))) {
        fprintf(stderr, "rins-fw: --parent-death: %s\n",
                parent_gone(o, parent) ? "the parent process has already exited" : strerror(errno));
        return EXIT_PARENT_DIED;
    }
    can_tx_queue_init(&txq);
    rc = rins_can_open(&link, o->can_spec);
    if (rc != 0) {
        fprintf(stderr, "rins-fw: --can %s: %s\n", o->can_spec, rins_can_strerror(rc));
        return EXIT_USAGE;
    }
    fw_app_set_link_stats_source(&app, link_stats_source, &link);
    if (fw_mavlink_udp_open(&udp, o->mavlink_target, o->mavlink_bind_host, o->mavlink_bind_port, config->system_id,
                            config->component_id) != 0) {
        fprintf(stderr, "rins-fw: MAVLink %s (bind %s:%u): %s\n", o->mavlink_target, o->mavlink_bind_host,
                (unsigned)o->mavlink_bind_port, strerror(errno));
        rins_can_close(&link);
        return EXIT_USAGE;
    }
    for (i = 0u; i < o->n_mavlink_allow; ++i) {
        if (fw_mavlink_udp_allow(&udp, o->mavlink_allow[i]) != 0) {
            fprintf(stderr, "rins-fw: --mavlink-allow %s: expected HOST or HOST:PORT (an IPv4 address)\n",
                    o->mavlink_allow[i]);
            fw_mavlink_udp_close(&udp);
            rins_can_close(&link);
            return EXIT_USAGE;
        }
    }
    if (o->mavlink_key_path != NULL) {
        uint8_t key[FW_MAVLINK_KEY_LEN];
        const int loaded = load_key(o->mavlink_key_path, key);
        if (loaded == 0) {
            (void)fw_mavlink_set_key(mav, key, signing_time());
        }
        memset(key, 0, sizeof key);
        if (loaded != 0) {
            fw_mavlink_udp_close(&udp);
            rins_can_close(&link);
            return EXIT_USAGE;
        }
    }
    sig_fd = make_signalfd();
    if (sig_fd < 0) {
        fprintf(stderr, "rins-fw: signalfd: %s\n", strerror(errno));
        fw_mavlink_udp_close(&udp);
        rins_can_close(&link);
        return EXIT_USAGE;
    }
    if (!o->quiet) {
        fprintf(stderr, "rins-fw: CAN %s, MAVLink to %s, MAVLink commands on port %d%s\n", o->can_spec,
                o->mavlink_target, fw_mavlink_udp_local_port(&udp), mav->signing_on ? " (signed)" : "");
    }
    fw_mavlink_pack_text(mav, 6u, "rins-fw started");
    fw_mavlink_flush(mav);
    last_can_input = wall_seconds();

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
        fw_mavlink_clock(mav, signing_time());
        if (ready < 0 && errno != EINTR) {
            char text[FW_TEXT_LEN + 1];
            (void)snprintf(text, sizeof text, "poll failed: %s", strerror(errno));
            stop_because(&stop, EXIT_IO_FAILURE, text);
            break;
        }
        if (ready > 0 && (fds[2].revents & POLLIN) != 0) {
            struct signalfd_siginfo info;
            char text[FW_TEXT_LEN + 1];
            if (read(sig_fd, &info, sizeof info) != (ssize_t)sizeof info) {
                info.ssi_signo = 0u;
            }
            if (parent_gone(o, parent)) {
                stop_because(&stop, EXIT_PARENT_DIED, "parent process exited");
            } else {
                (void)snprintf(text, sizeof text, "signal %u", (unsigned)info.ssi_signo);
                stop_because(&stop, EXIT_STOPPED, text);
            }
            break;
        }
        if (parent_gone(o, parent)) {
            stop_because(&stop, EXIT_PARENT_DIED, "parent process exited");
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
            last_can_input = now;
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
        check_send_failures(&txq, &link, &failures_reported, &send_failures, mav);
        fw_mavlink_flush(mav);
        more_work = frames >= FRAMES_PER_TURN || steps >= STEPS_PER_TURN || !fw_app_ready(&app) ||
                    fw_app_pending(&app) || tx_busy || !may_produce(&txq);
        if (app.ended && !ended_reported && txq.count == 0u && !tx_busy) {
            ended_reported = 1;
            if (o->exit_on_end) {
                stop_because(&stop, EXIT_STOPPED, "run ended");
                break;
            }
        }
        if (o->idle_timeout_s > 0.0 && now - last_can_input > o->idle_timeout_s) {
            char text[FW_TEXT_LEN + 1];
            (void)snprintf(text, sizeof text, "idle timeout: no CAN input for %g s", o->idle_timeout_s);
            stop_because(&stop, EXIT_IDLE, text);
            break;
        }
    }
    if (send_failures > 0 && stop.status == EXIT_STOPPED) {
        stop.status = EXIT_IO_FAILURE;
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
        check_send_failures(&txq, &link, &failures_reported, &send_failures, mav);
    }
    fw_mavlink_pack_status(mav, &app, fw_app_faults(&app));
    {
        char text[2 * FW_TEXT_LEN]; /* fw_mavlink_pack_text keeps FW_TEXT_LEN characters */
        (void)snprintf(text, sizeof text, "stopped: %s", stop.text);
        fw_mavlink_pack_text(mav, (stop.status == EXIT_STOPPED) ? 5u : 3u, text);
    }
    fw_mavlink_flush(mav);
    if (send_failures > 0) {
        fprintf(stderr, "rins-fw: stopped: %s (exit %d; %d CAN sends failed)\n", stop.text, stop.status,
                send_failures);
    } else {
        fprintf(stderr, "rins-fw: stopped: %s (exit %d)\n", stop.text, stop.status);
    }
    if (!o->quiet || stop.status != EXIT_STOPPED) {
        rins_can_stats_t ls;
        print_counters(&app, &link);
        rins_can_get_stats(&link, &ls);
        fprintf(stderr, "rins-fw: CAN transmit: %lu retries on a full queue, %lu waits of %d ms given up and "
                        "sent later, %lu failed; %lu frames left unsent\n",
                (unsigned long)ls.tx_retries, (unsigned long)ls.tx_busy, RINS_CAN_TX_WAIT_MS,
                (unsigned long)(ls.tx_errors + txq.failed), (unsigned long)txq.count);
        fprintf(stderr,
                "rins-fw: MAVLink: %lu messages received, %lu bad CRC, %lu unsigned and %lu wrongly signed rejected; "
                "%lu datagrams refused (allow-list), %lu empty\n",
                (unsigned long)mav->received, (unsigned long)mav->parse_errors, (unsigned long)mav->rejected_unsigned,
                (unsigned long)mav->rejected_bad_signature, (unsigned long)udp.refused, (unsigned long)udp.empty);
    }
    (void)close(sig_fd);
    fw_mavlink_udp_close(&udp);
    rins_can_close(&link);
    return stop.status;
}

int main(int argc, char **argv)
{
    fw_args_t options;
    fw_config_t config;
    if (fw_args_parse(argc, argv, &options, &config) != 0) {
        return EXIT_USAGE;
    }
    return run(&options, &config);
}

/*
 * main.c — the firmware on the mps2-an500 board (build/mcu/rins-fw-m7.elf):
 * the same application and core objects as the Linux target, with the
 * board's byte I/O and clock.
 *
 *   UART0  SLCAN: the firmware answers as a CANable 2.0 adapter with the
 *          node behind it (fw_slcan.h); the host's python-can `slcan` Bus
 *          sends the simulator's frames, gets the firmware's back
 *   UART1  MAVLink 2 (fw_mavlink.h): telemetry out, parameters and commands in
 *   UART2  console: banner, configuration errors, the run report, panics
 *
 * The configuration is the key = value text of the Linux target's file
 * (fw_config.h), read at reset from the configuration sector
 * (MPS2_CONFIG_SECTOR_ADDR, NUL-terminated or full), plus the board's own
 * keys: board.serial_number (SLCAN N), board.fault_test = 1 (a deliberate
 * UsageFault after the banner: the panic path's test).  A bad line stops
 * the board with a panic naming the line, the key and the allowed range.
 * An empty sector means the defaults.
 *
 * One loop, no RTOS: received SLCAN lines become frames for fw_app_on_frame;
 * its outbox goes out as SLCAN lines and MAVLink; an acknowledgement is
 * flushed when the receive ring runs dry or every ACK_EVERY samples; the
 * CPU sleeps (WFI) when there is nothing to do, and the time asleep is
 * measured, so the run report gives the CPU time per navigation step.
 * SLCAN output waits for room (a lost lock-step frame would be a fault);
 * MAVLink output is dropped a whole buffer at a time when its ring is full
 * (a stalled ground station must not stall the navigation) and counted.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "board.h"
#include "board_bench.h"
#include "cm7.h"
#include "fw_app.h"
#include "fw_config.h"
#include "fw_mavlink.h"
#include "fw_slcan.h"

#define FIRMWARE_NAME "rins-fw-m7"
#define HELLO_PERIOD_S 0.1
#define IDLE_HEARTBEAT_PERIOD_S 1.0
/* Acknowledgements: one every ACK_EVERY samples while they stream in, and
 * one when the line has been quiet for ACK_QUIET_MS (the host waits for it
 * at the end of its window); every byte on the line costs the MCU an
 * interrupt and the emulator a system call. */
#define ACK_EVERY 16u
#define ACK_QUIET_MS 1u
/* The main loop's period when nothing arrives: timeouts, hello, heartbeat. */
#define POLL_MS 10u
#define SERIAL_NUMBER_DEFAULT 0xA500u
#define CONFIG_LINE_MAX 1024u

typedef struct {
    uint32_t mavlink_chunks_dropped; /* stream buffers not sent: UART1 ring full */
    uint32_t mavlink_bytes_dropped;
    uint32_t reported_overruns;      /* receive-ring overruns already announced */
} io_counters_t;

typedef struct {
    board_t *board;
    fw_app_t app;
    fw_outbox_t out;
    fw_slcan_t slcan;
    fw_mavlink_t mav;
    uint8_t mav_stream[512];
    io_counters_t io;
    /* UART0 output gathered per batch (replies and frames, in order) */
    uint8_t can_out[1024];
    size_t can_out_len;
    uint32_t last_input_ms;    /* when UART0 bytes were last taken */
    uint32_t samples_since_ack;
    /* the run: from the first sample to the end (CPU time per step) */
    int running;
    uint64_t run_start_ticks;
    uint64_t run_start_idle;
    uint64_t run_ticks;
    uint64_t run_idle;
    uint32_t run_start_waits;
    uint32_t run_waits;
} firmware_t;

/* -------------------------------------------------------- configuration */

typedef struct {
    uint16_t serial_number;
    int fault_test;
} board_config_t;

/* A board.* key: 1 if the line was one (applied), 0 if not (it goes to
 * fw_config), -1 with the problem in error. */
static int board_key(char *line, board_config_t *board, char *error, size_t size, unsigned line_no)
{
    char *key = line;
    char *value;
    char *end;
    char *tail;
    unsigned long v;
    while (*key == ' ' || *key == '\t') {
        ++key;
    }
    if (strncmp(key, "board.", 6u) != 0) {
        return 0;
    }
    value = strchr(key, '=');
    if (value == NULL) {
        (void)snprintf(error, size, "config:%u: expected 'key = value'", line_no);
        return -1;
    }
    *value++ = '\0';
    for (tail = value + strlen(value); tail > key && (tail[-1] == ' ' || tail[-1] == '\t' || tail[-1] == '\r');
         --tail) {
        tail[-1] = '\0';
    }
    for (tail = key + strlen(key); tail > key && (tail[-1] == ' ' || tail[-1] == '\t'); --tail) {
        tail[-1] = '\0';
    }
    v = strtoul(value, &end, 0);
    if (end != value && *end == '\0') {
        if (strcmp(key, "board.serial_number") == 0 && v <= 0xFFFFu) {
            board->serial_number = (uint16_t)v;
            return 1;
        }
        if (strcmp(key, "board.fault_test") == 0 && v <= 1u) {
            board->fault_test = (int)v;
            return 1;
        }
    }
    (void)snprintf(error, size,
                   "config:%u: %.40s: unknown board key or value out of range (allowed: board.serial_number "
                   "0..65535, board.fault_test 0..1)",
                   line_no, key);
    return -1;
}

/* Reads the configuration sector into *config and *board; 0, or -1 with the problem in error. */
static int read_config(fw_config_t *config, board_config_t *board, unsigned *lines, char *error, size_t size)
{
    const char *text = (const char *)MPS2_CONFIG_SECTOR_ADDR;
    const char *end = text + MPS2_CONFIG_SECTOR_SIZE;
    unsigned line_no = 0u;
    fw_config_default(config);
    board->serial_number = SERIAL_NUMBER_DEFAULT;
    board->fault_test = 0;
    while (text < end && *text != '\0') {
        char line[CONFIG_LINE_MAX];
        size_t n = 0u;
        int rc;
        while (text < end && *text != '\0' && *text != '\n') {
            if (n + 1u >= sizeof line) {
                (void)snprintf(error, size, "config:%u: line longer than %u characters", line_no + 1u,
                               (unsigned)(sizeof line - 1u));
                return -1;
            }
            line[n++] = *text++;
        }
        if (text < end && *text == '\n') {
            ++text;
        }
        line[n] = '\0';
        ++line_no;
        rc = board_key(line, board, error, size, line_no);
        if (rc < 0) {
            return -1;
        }
        if (rc == 0 && fw_config_parse_line(config, line, "config", line_no, error, size) != 0) {
            return -1;
        }
    }
    *lines = line_no;
    return 0;
}

/* ---------------------------------------------------------- MAVLink port */

static void mavlink_out(void *context, const uint8_t *bytes, size_t length)
{
    firmware_t *fw = context;
    if (board_uart_try_write(&fw->board->mavlink, bytes, length) != 0) {
        ++fw->io.mavlink_chunks_dropped;
        fw->io.mavlink_bytes_dropped += (uint32_t)length;
    }
}

/* ------------------------------------------------------------- sending */

static void can_flush(firmware_t *fw)
{
    if (fw->can_out_len > 0u) {
        board_uart_write(&fw->board->can, fw->can_out, fw->can_out_len);
        fw->can_out_len = 0u;
    }
}

/* SLCAN output, gathered: one UART write per batch instead of per line. */
static void can_put(firmware_t *fw, const char *bytes, size_t length)
{
    if (fw->can_out_len + length > sizeof fw->can_out) {
        can_flush(fw);
    }
    memcpy(fw->can_out + fw->can_out_len, bytes, length);
    fw->can_out_len += length;
}

static void send_frames(firmware_t *fw)
{
    size_t i;
    for (i = 0u; i < fw->out.n_frames; ++i) {
        char line[RINS_SLCAN_MAX_LINE + 1];
        const int n = fw_slcan_frame_line(&fw->slcan, &fw->out.frames[i], line, sizeof line);
        if (n > 0) {
            can_put(fw, line, (size_t)n);
            ++fw->app.counters.frames_sent;
        }
    }
    fw->out.n_frames = 0u;
}

static void drain(firmware_t *fw)
{
    size_t i;
    send_frames(fw);
    for (i = 0u; i < fw->out.n_telemetry; ++i) {
        fw_mavlink_pack_telemetry(&fw->mav, &fw->app, &fw->out.telemetry[i]);
    }
    for (i = 0u; i < fw->out.n_texts; ++i) {
        fw_mavlink_pack_text(&fw->mav, fw->out.texts[i].severity, fw->out.texts[i].text);
    }
    fw->out.n_telemetry = 0u;
    fw->out.n_texts = 0u;
}

/* ----------------------------------------------------------- receiving */

static void flush_ack(firmware_t *fw)
{
    fw_app_flush_ack(&fw->app, &fw->out);
    fw->samples_since_ack = 0u;
}

/* Every byte waiting on UART0 through the SLCAN adapter into the app. */
static void receive_can(firmware_t *fw, double now_s)
{
    uint8_t bytes[256];
    size_t n;
    while ((n = board_uart_read(&fw->board->can, bytes, sizeof bytes)) > 0u) {
        size_t at = 0u;
        fw->last_input_ms = fw->board->milliseconds;
        while (at < n) {
            fw_slcan_event_t event;
            at += fw_slcan_feed(&fw->slcan, bytes + at, n - at, &event);
            if (event.reply_len > 0u) {
                can_put(fw, event.reply, event.reply_len);
            }
            if (!event.has_frame) {
                continue;
            }
            fw->samples_since_ack += fw_app_on_frame(&fw->app, &event.frame, now_s, &fw->out);
            if (fw->samples_since_ack >= ACK_EVERY) {
                flush_ack(fw);
            }
            if (fw->out.n_frames > FW_OUTBOX_FRAMES / 2u || fw->out.n_telemetry > 0u || fw->out.n_texts > 0u) {
                drain(fw);
            }
        }
    }
    /* The line has gone quiet: the host may be waiting for this ack. */
    if (fw->board->milliseconds - fw->last_input_ms >= ACK_QUIET_MS) {
        flush_ack(fw);
    }
}

static void receive_mavlink(firmware_t *fw)
{
    uint8_t bytes[128];
    size_t n;
    while ((n = board_uart_read(&fw->board->mavlink, bytes, sizeof bytes)) > 0u) {
        fw_mavlink_receive(&fw->mav, &fw->app, bytes, n, &fw->out);
    }
}

/* When the sleep must end by itself: when an acknowledgement falls due
 * (the line quiet for ACK_QUIET_MS), else after the poll period (timeouts,
 * hello, heartbeat).  Lines and MAVLink bytes wake it anyway. */
static uint32_t wake_time(const firmware_t *fw)
{
    const uint32_t now = fw->board->milliseconds;
    if (fw->app.ack_pending) {
        return fw->last_input_ms + ACK_QUIET_MS;
    }
    return now + POLL_MS;
}

/* Bytes lost on a receive ring: flagged to the SLCAN host (F) and
 * announced once more each time the count grows. */
static void watch_overruns(firmware_t *fw)
{
    const board_uart_t *can = &fw->board->can;
    const uint32_t lost = can->rx_dropped + can->rx_hw_overruns + fw->board->mavlink.rx_dropped;
    if (lost != fw->io.reported_overruns) {
        char text[FW_TEXT_LEN + 1];
        fw->io.reported_overruns = lost;
        fw->slcan.status_flags |= FW_SLCAN_FLAG_DATA_OVERRUN;
        (void)snprintf(text, sizeof text, "UART receive overrun: %lu bytes lost", (unsigned long)lost);
        fw_mavlink_pack_text(&fw->mav, 3u, text);
        board_console(fw->board, text);
    }
}

/* ---------------------------------------------------------------- report */

static void report(firmware_t *fw)
{
    const fw_counters_t *c = &fw->app.counters;
    const fw_slcan_counters_t *s = &fw->slcan.counters;
    const board_t *b = fw->board;
    char line[320];
    (void)snprintf(line, sizeof line,
                   "run: steps=%lu imu_received=%lu imu_missing=%lu imu_duplicate=%lu imu_out_of_order=%lu "
                   "imu_timeouts=%lu encoder_stale=%lu encoder_jump=%lu unknown_frames=%lu "
                   "malformed_frames=%lu frames_sent=%lu outbox_overflow=%lu",
                   (unsigned long)c->steps, (unsigned long)c->imu_received, (unsigned long)c->imu_missing,
                   (unsigned long)c->imu_duplicate, (unsigned long)c->imu_out_of_order,
                   (unsigned long)c->imu_timeouts, (unsigned long)c->encoder_stale,
                   (unsigned long)c->encoder_jump, (unsigned long)c->unknown_frames,
                   (unsigned long)c->malformed_frames, (unsigned long)c->frames_sent,
                   (unsigned long)c->outbox_overflow);
    board_console(b, line);
    (void)snprintf(line, sizeof line,
                   "cpu: run_ticks=%llu idle_ticks=%llu wakeups=%lu tick_hz=%lu instructions_per_tick=%lu",
                   (unsigned long long)fw->run_ticks, (unsigned long long)fw->run_idle,
                   (unsigned long)fw->run_waits,
                   (unsigned long)BOARD_TICK_HZ, (unsigned long)BOARD_INSTRUCTIONS_PER_TICK);
    board_console(b, line);
    (void)snprintf(line, sizeof line,
                   "slcan: lines=%lu frames_in=%lu frames_out=%lu errors=%lu overlong=%lu closed_frames=%lu "
                   "remote_frames=%lu dropped_out=%lu",
                   (unsigned long)s->lines, (unsigned long)s->frames_in, (unsigned long)s->frames_out,
                   (unsigned long)s->errors, (unsigned long)s->overlong, (unsigned long)s->closed_frames,
                   (unsigned long)s->remote_frames, (unsigned long)s->dropped_out);
    board_console(b, line);
    (void)snprintf(line, sizeof line,
                   "uart: can_rx_bytes=%lu can_rx_dropped=%lu can_rx_hw_overruns=%lu can_rx_high_water=%lu "
                   "can_rx_capacity=%lu can_tx_waits=%lu mavlink_rx_dropped=%lu mavlink_chunks_dropped=%lu "
                   "mavlink_bytes_dropped=%lu mavlink_parse_errors=%lu",
                   (unsigned long)b->can.rx_bytes, (unsigned long)b->can.rx_dropped,
                   (unsigned long)b->can.rx_hw_overruns, (unsigned long)b->can.rx_high_water,
                   (unsigned long)BOARD_UART0_RX_BYTES, (unsigned long)b->can.tx_waits,
                   (unsigned long)b->mavlink.rx_dropped, (unsigned long)fw->io.mavlink_chunks_dropped,
                   (unsigned long)fw->io.mavlink_bytes_dropped, (unsigned long)fw->mav.parse_errors);
    board_console(b, line);
    (void)snprintf(line, sizeof line, "memory: stack_used=%lu", (unsigned long)board_stack_used());
    board_console(b, line);
}

/* ------------------------------------------------------------------ main */

static void run(firmware_t *fw)
{
    double last_hello = -1.0;
    double last_heartbeat = -1.0;
    int reported = 0;
    for (;;) {
        const double now = board_seconds(fw->board);
        const int was_started = fw->app.started;
        receive_can(fw, now);
        if (!was_started && fw->app.started) {
            fw->running = 1;
            fw->run_start_ticks = board_ticks(fw->board);
            fw->run_start_idle = fw->board->idle_ticks;
            fw->run_start_waits = fw->board->idle_waits;
        }
        receive_mavlink(fw);
        fw_app_poll(&fw->app, now, &fw->out);
        if (!fw->app.started && fw->slcan.open && now - last_hello >= HELLO_PERIOD_S) {
            fw_app_hello(&fw->app, &fw->out);
            last_hello = now;
        }
        if (!fw->app.started && now - last_heartbeat >= IDLE_HEARTBEAT_PERIOD_S) {
            /* Before the samples start, a ground station still sees the component. */
            fw_mavlink_pack_status(&fw->mav, &fw->app, fw_app_faults(&fw->app));
            last_heartbeat = now;
        }
        drain(fw);
        can_flush(fw);
        watch_overruns(fw);
        fw_mavlink_flush(&fw->mav);
        if (fw->app.ended && !reported) {
            reported = 1;
            if (fw->running) {
                fw->run_ticks = board_ticks(fw->board) - fw->run_start_ticks;
                fw->run_idle = fw->board->idle_ticks - fw->run_start_idle;
                fw->run_waits = fw->board->idle_waits - fw->run_start_waits;
                fw->running = 0;
            }
            report(fw);
        }
        (void)board_idle(fw->board, wake_time(fw));
    }
}

int main(void)
{
    /* The application's state lives here, in main's frame, for the whole
     * run (as on the Linux target), and is passed by pointer. */
    firmware_t fw;
    fw_config_t config;
    board_config_t board_config;
    fw_mavlink_port_t port;
    char error[256];
    char text[320];
    unsigned lines = 0u;

    memset(&fw, 0, sizeof fw);
    fw.board = board_get();
    if (board_init(fw.board) != 0) {
        board_panic("board_init: UART settings out of range");
    }
    (void)snprintf(text, sizeof text,
                   FIRMWARE_NAME " on mps2-an500 (Cortex-M7): UART0 SLCAN, UART1 MAVLink 2, UART2 console");
    board_console(fw.board, text);
    if (read_config(&config, &board_config, &lines, error, sizeof error) != 0) {
        (void)snprintf(text, sizeof text, "configuration: %s", error);
        board_panic(text);
    }
    if (board_config.fault_test) {
        board_console(fw.board, "board.fault_test: executing an undefined instruction");
        __asm__ __volatile__("udf #0");
    }
    if (board_bench_present()) {
        board_bench_run(fw.board, &config.nav);
        for (;;) {
            cm7_wfi();
        }
    }
    if (fw_app_init(&fw.app, &config, error, sizeof error) != 0) {
        (void)snprintf(text, sizeof text, "invalid configuration: %s", error);
        board_panic(text);
    }
    fw_slcan_init(&fw.slcan, board_config.serial_number);
    board_uart_set_event(&fw.board->can, &fw.board->events, BOARD_EVENT_CAN_LINE, '\r');
    port.context = &fw;
    port.send_stream = mavlink_out;
    port.send_reply = mavlink_out;
    if (fw_mavlink_init(&fw.mav, config.system_id, config.component_id, fw.mav_stream, sizeof fw.mav_stream, &port) !=
        FW_MAVLINK_OK) {
        board_panic("fw_mavlink_init failed");
    }
    (void)snprintf(text, sizeof text, "ready: %u configuration lines, SLCAN serial %04X", lines,
                   (unsigned)board_config.serial_number);
    board_console(fw.board, text);
    fw_mavlink_pack_text(&fw.mav, 6u, FIRMWARE_NAME " started");
    fw_mavlink_flush(&fw.mav);
    run(&fw);
    return 0;
}

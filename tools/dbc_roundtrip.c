/*
 * dbc-roundtrip: packs and unpacks the rins DBC messages with the code
 * cantools generates from firmware/can/rins.dbc (build/gen/can/rins_can_db.h),
 * so tests can check that the firmware and the host agree on every frame.
 *
 * Reads commands from stdin, one a line, and answers each with one line:
 *
 *   list                        -> "MSG sig:type sig:type ..." for every message, then "end"
 *   pack MSG_NAME v1 v2 ...     -> packed data bytes as lowercase hex
 *   unpack MSG_NAME HEX         -> raw values, space-separated
 *   anything wrong              -> "error <reason>"
 *
 * Values are raw (the struct members of the generated code) in signal order;
 * doubles are printed with %.17g and parsed with strtod.  The member types
 * (u8..u64, i8..i64, f32, f64) are not written down here: they are probed
 * from the generated structs (size, and the value of an all-ones member).
 * Only the member names are listed by hand, and `list` lets the tests compare
 * them (and the probed types) with the DBC.
 */

#include <ctype.h>
#include <errno.h>
#include <inttypes.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rins_can_db.h"

enum kind {
    KIND_UNSIGNED,
    KIND_SIGNED,
    KIND_FLOAT
};

struct field {
    const char *name;
    size_t offset;
    size_t size;
    enum kind (*probe)(void);
};

struct message {
    const char *name;
    size_t length;
    int (*pack)(uint8_t *dst, const void *src, size_t size);
    int (*unpack)(void *dst, const uint8_t *src, size_t size);
    const struct field *fields;
    size_t nfields;
};

/* Storage for any message struct, suitably aligned. */
union any_message {
    struct rins_can_db_host_control_t host_control;
    struct rins_can_db_imu_sample_t imu_sample;
    struct rins_can_db_tt_encoder_t tt_encoder;
    struct rins_can_db_tt_command_t tt_command;
    struct rins_can_db_fw_ack_t fw_ack;
    struct rins_can_db_fw_status_t fw_status;
    struct rins_can_db_fw_status2_t fw_status2;
    struct rins_can_db_fw_link_status_t fw_link_status;
};

/* Type-correct wrappers around the generated pack/unpack functions. */
#define WRAP(msg)                                                                              \
    static int pack_##msg(uint8_t *dst, const void *src, size_t size)                          \
    {                                                                                          \
        return rins_can_db_##msg##_pack(dst, (const struct rins_can_db_##msg##_t *)src, size); \
    }                                                                                          \
    static int unpack_##msg(void *dst, const uint8_t *src, size_t size)                        \
    {                                                                                          \
        return rins_can_db_##msg##_unpack((struct rins_can_db_##msg##_t *)dst, src, size);     \
    }

/* Signedness of a struct member, from the value of its all-ones bit pattern:
 * NaN for a float, negative for a signed integer, positive for an unsigned one. */
#define PROBE(msg, member)                            \
    static enum kind probe_##msg##_##member(void)     \
    {                                                 \
        struct rins_can_db_##msg##_t s;               \
        double v;                                     \
        memset(&s, 0xff, sizeof s);                   \
        v = (double)s.member;                         \
        if (v != v) {                                 \
            return KIND_FLOAT;                        \
        }                                             \
        return v < 0.0 ? KIND_SIGNED : KIND_UNSIGNED; \
    }

#define FIELD(msg, member)                                    \
    {#member, offsetof(struct rins_can_db_##msg##_t, member), \
     sizeof(((struct rins_can_db_##msg##_t *)0)->member), probe_##msg##_##member}

#define MESSAGE(msg, NAME, fields)                                                     \
    {RINS_CAN_DB_##NAME##_NAME, RINS_CAN_DB_##NAME##_LENGTH, pack_##msg, unpack_##msg, \
     fields, sizeof(fields) / sizeof(fields[0])}

WRAP(host_control)
PROBE(host_control, command)
PROBE(host_control, last_seq)
static const struct field host_control_fields[] = {
    FIELD(host_control, command),
    FIELD(host_control, last_seq),
};

WRAP(imu_sample)
PROBE(imu_sample, seq)
PROBE(imu_sample, status)
PROBE(imu_sample, dtheta_1)
PROBE(imu_sample, dtheta_2)
PROBE(imu_sample, dtheta_3)
PROBE(imu_sample, dv_1)
PROBE(imu_sample, dv_2)
PROBE(imu_sample, dv_3)
static const struct field imu_sample_fields[] = {
    FIELD(imu_sample, seq),
    FIELD(imu_sample, status),
    FIELD(imu_sample, dtheta_1),
    FIELD(imu_sample, dtheta_2),
    FIELD(imu_sample, dtheta_3),
    FIELD(imu_sample, dv_1),
    FIELD(imu_sample, dv_2),
    FIELD(imu_sample, dv_3),
};

WRAP(tt_encoder)
PROBE(tt_encoder, seq)
PROBE(tt_encoder, angle)
PROBE(tt_encoder, rate)
PROBE(tt_encoder, status)
static const struct field tt_encoder_fields[] = {
    FIELD(tt_encoder, seq),
    FIELD(tt_encoder, angle),
    FIELD(tt_encoder, rate),
    FIELD(tt_encoder, status),
};

WRAP(tt_command)
PROBE(tt_command, seq)
PROBE(tt_command, mode)
PROBE(tt_command, rate)
PROBE(tt_command, angle)
static const struct field tt_command_fields[] = {
    FIELD(tt_command, seq),
    FIELD(tt_command, mode),
    FIELD(tt_command, rate),
    FIELD(tt_command, angle),
};

WRAP(fw_ack)
PROBE(fw_ack, seq)
PROBE(fw_ack, health)
PROBE(fw_ack, faults)
PROBE(fw_ack, commands)
static const struct field fw_ack_fields[] = {
    FIELD(fw_ack, seq),
    FIELD(fw_ack, health),
    FIELD(fw_ack, faults),
    FIELD(fw_ack, commands),
};

WRAP(fw_status)
PROBE(fw_status, imu_received)
PROBE(fw_status, imu_missing)
PROBE(fw_status, imu_duplicate)
PROBE(fw_status, imu_out_of_order)
PROBE(fw_status, encoder_stale)
PROBE(fw_status, encoder_jump)
PROBE(fw_status, unknown_frames)
PROBE(fw_status, malformed_frames)
static const struct field fw_status_fields[] = {
    FIELD(fw_status, imu_received),
    FIELD(fw_status, imu_missing),
    FIELD(fw_status, imu_duplicate),
    FIELD(fw_status, imu_out_of_order),
    FIELD(fw_status, encoder_stale),
    FIELD(fw_status, encoder_jump),
    FIELD(fw_status, unknown_frames),
    FIELD(fw_status, malformed_frames),
};

WRAP(fw_status2)
PROBE(fw_status2, imu_timeouts)
PROBE(fw_status2, steps)
PROBE(fw_status2, frames_sent)
PROBE(fw_status2, samples_rejected)
PROBE(fw_status2, outbox_overflow)
PROBE(fw_status2, imu_reordered)
static const struct field fw_status2_fields[] = {
    FIELD(fw_status2, imu_timeouts),
    FIELD(fw_status2, steps),
    FIELD(fw_status2, frames_sent),
    FIELD(fw_status2, samples_rejected),
    FIELD(fw_status2, outbox_overflow),
    FIELD(fw_status2, imu_reordered),
};

WRAP(fw_link_status)
PROBE(fw_link_status, rx_malformed)
PROBE(fw_link_status, rx_foreign)
PROBE(fw_link_status, rx_seq_gaps)
PROBE(fw_link_status, tx_errors)
PROBE(fw_link_status, tx_retries)
static const struct field fw_link_status_fields[] = {
    FIELD(fw_link_status, rx_malformed),
    FIELD(fw_link_status, rx_foreign),
    FIELD(fw_link_status, rx_seq_gaps),
    FIELD(fw_link_status, tx_errors),
    FIELD(fw_link_status, tx_retries),
};

static const struct message messages[] = {
    MESSAGE(host_control, HOST_CONTROL, host_control_fields),
    MESSAGE(imu_sample, IMU_SAMPLE, imu_sample_fields),
    MESSAGE(tt_encoder, TT_ENCODER, tt_encoder_fields),
    MESSAGE(tt_command, TT_COMMAND, tt_command_fields),
    MESSAGE(fw_ack, FW_ACK, fw_ack_fields),
    MESSAGE(fw_status, FW_STATUS, fw_status_fields),
    MESSAGE(fw_status2, FW_STATUS2, fw_status2_fields),
    MESSAGE(fw_link_status, FW_LINK_STATUS, fw_link_status_fields),
};

#define NMESSAGES (sizeof(messages) / sizeof(messages[0]))
#define MAX_LENGTH 64u
#define MAX_TOKENS 80u

static const struct message *find_message(const char *name)
{
    size_t i;
    for (i = 0u; i < NMESSAGES; i++) {
        if (strcmp(messages[i].name, name) == 0) {
            return &messages[i];
        }
    }
    return NULL;
}

/* Type name of a field, e.g. "u32"; NULL if the member is of no supported type. */
static const char *type_name(const struct field *f)
{
    static const char *const unsigned_names[] = {"u8", "u16", NULL, "u32", NULL, NULL, NULL, "u64"};
    static const char *const signed_names[] = {"i8", "i16", NULL, "i32", NULL, NULL, NULL, "i64"};
    static const char *const float_names[] = {NULL, NULL, NULL, "f32", NULL, NULL, NULL, "f64"};
    if (f->size < 1u || f->size > 8u) {
        return NULL;
    }
    switch (f->probe()) {
    case KIND_UNSIGNED:
        return unsigned_names[f->size - 1u];
    case KIND_SIGNED:
        return signed_names[f->size - 1u];
    case KIND_FLOAT:
        return float_names[f->size - 1u];
    }
    return NULL;
}

/* Stores the text of one raw value into the member; 0 on success. */
static int set_field(unsigned char *base, const struct field *f, const char *text)
{
    char *end = NULL;
    unsigned char *p = base + f->offset;
    enum kind k = f->probe();
    errno = 0;
    if (k == KIND_FLOAT) {
        double d = strtod(text, &end);
        if (end == text || *end != '\0') {
            return -1;
        }
        if (f->size == sizeof(double)) {
            memcpy(p, &d, sizeof d);
        } else if (f->size == sizeof(float)) {
            float x = (float)d;
            memcpy(p, &x, sizeof x);
        } else {
            return -1;
        }
        return 0;
    }
    if (k == KIND_SIGNED) {
        long long v = strtoll(text, &end, 10);
        long long lo;
        long long hi;
        if (end == text || *end != '\0' || errno != 0) {
            return -1;
        }
        switch (f->size) {
        case 1u:
            lo = INT8_MIN;
            hi = INT8_MAX;
            break;
        case 2u:
            lo = INT16_MIN;
            hi = INT16_MAX;
            break;
        case 4u:
            lo = INT32_MIN;
            hi = INT32_MAX;
            break;
        case 8u:
            lo = INT64_MIN;
            hi = INT64_MAX;
            break;
        default:
            return -1;
        }
        if (v < lo || v > hi) {
            return -1;
        }
        switch (f->size) {
        case 1u: {
            int8_t x = (int8_t)v;
            memcpy(p, &x, sizeof x);
            break;
        }
        case 2u: {
            int16_t x = (int16_t)v;
            memcpy(p, &x, sizeof x);
            break;
        }
        case 4u: {
            int32_t x = (int32_t)v;
            memcpy(p, &x, sizeof x);
            break;
        }
        default: {
            int64_t x = (int64_t)v;
            memcpy(p, &x, sizeof x);
            break;
        }
        }
        return 0;
    }
    {
        unsigned long long v;
        unsigned long long hi;
        if (text[0] == '-' || text[0] == '+') {
            return -1;
        }
        v = strtoull(text, &end, 10);
        if (end == text || *end != '\0' || errno != 0) {
            return -1;
        }
        switch (f->size) {
        case 1u:
            hi = UINT8_MAX;
            break;
        case 2u:
            hi = UINT16_MAX;
            break;
        case 4u:
            hi = UINT32_MAX;
            break;
        case 8u:
            hi = UINT64_MAX;
            break;
        default:
            return -1;
        }
        if (v > hi) {
            return -1;
        }
        switch (f->size) {
        case 1u: {
            uint8_t x = (uint8_t)v;
            memcpy(p, &x, sizeof x);
            break;
        }
        case 2u: {
            uint16_t x = (uint16_t)v;
            memcpy(p, &x, sizeof x);
            break;
        }
        case 4u: {
            uint32_t x = (uint32_t)v;
            memcpy(p, &x, sizeof x);
            break;
        }
        default: {
            uint64_t x = (uint64_t)v;
            memcpy(p, &x, sizeof x);
            break;
        }
        }
        return 0;
    }
}

static void print_field(const unsigned char *base, const struct field *f)
{
    const unsigned char *p = base + f->offset;
    switch (f->probe()) {
    case KIND_FLOAT:
        if (f->size == sizeof(double)) {
            double d;
            memcpy(&d, p, sizeof d);
            printf("%.17g", d);
        } else {
            float x;
            memcpy(&x, p, sizeof x);
            printf("%.9g", (double)x);
        }
        break;
    case KIND_SIGNED: {
        int64_t v;
        switch (f->size) {
        case 1u: {
            int8_t x;
            memcpy(&x, p, sizeof x);
            v = x;
            break;
        }
        case 2u: {
            int16_t x;
            memcpy(&x, p, sizeof x);
            v = x;
            break;
        }
        case 4u: {
            int32_t x;
            memcpy(&x, p, sizeof x);
            v = x;
            break;
        }
        default: {
            int64_t x;
            memcpy(&x, p, sizeof x);
            v = x;
            break;
        }
        }
        printf("%" PRId64, v);
        break;
    }
    case KIND_UNSIGNED: {
        uint64_t v;
        switch (f->size) {
        case 1u: {
            uint8_t x;
            memcpy(&x, p, sizeof x);
            v = x;
            break;
        }
        case 2u: {
            uint16_t x;
            memcpy(&x, p, sizeof x);
            v = x;
            break;
        }
        case 4u: {
            uint32_t x;
            memcpy(&x, p, sizeof x);
            v = x;
            break;
        }
        default: {
            uint64_t x;
            memcpy(&x, p, sizeof x);
            v = x;
            break;
        }
        }
        printf("%" PRIu64, v);
        break;
    }
    }
}

/* The byte of two hex digits at text, or -1 (the C library's digits). */
static int hex_byte(const char *text)
{
    const char pair[3] = {text[0], text[1], '\0'};
    if (!isxdigit((unsigned char)pair[0]) || !isxdigit((unsigned char)pair[1])) {
        return -1;
    }
    return (int)strtoul(pair, NULL, 16);
}

static void do_list(void)
{
    size_t i;
    size_t j;
    for (i = 0u; i < NMESSAGES; i++) {
        const struct message *m = &messages[i];
        printf("%s", m->name);
        for (j = 0u; j < m->nfields; j++) {
            const char *t = type_name(&m->fields[j]);
            printf(" %s:%s", m->fields[j].name, t != NULL ? t : "unsupported");
        }
        printf("\n");
    }
    printf("end\n");
}

static void do_pack(char **tokens, size_t ntokens)
{
    const struct message *m;
    union any_message s;
    uint8_t data[MAX_LENGTH];
    size_t i;
    int n;

    if (ntokens < 2u) {
        printf("error pack needs a message name\n");
        return;
    }
    m = find_message(tokens[1]);
    if (m == NULL) {
        printf("error unknown message %s\n", tokens[1]);
        return;
    }
    if (ntokens - 2u != m->nfields) {
        printf("error %s has %zu signals, %zu values given\n", m->name, m->nfields, ntokens - 2u);
        return;
    }
    memset(&s, 0, sizeof s);
    for (i = 0u; i < m->nfields; i++) {
        if (set_field((unsigned char *)&s, &m->fields[i], tokens[2u + i]) != 0) {
            printf("error bad value %s for %s.%s\n", tokens[2u + i], m->name, m->fields[i].name);
            return;
        }
    }
    n = m->pack(data, &s, sizeof data);
    if (n < 0 || (size_t)n != m->length) {
        printf("error pack of %s returned %d\n", m->name, n);
        return;
    }
    for (i = 0u; i < (size_t)n; i++) {
        printf("%02x", (unsigned)data[i]);
    }
    printf("\n");
}

static void do_unpack(char **tokens, size_t ntokens)
{
    const struct message *m;
    union any_message s;
    uint8_t data[MAX_LENGTH];
    size_t len;
    size_t i;
    int rc;

    if (ntokens != 3u) {
        printf("error unpack needs a message name and hex data\n");
        return;
    }
    m = find_message(tokens[1]);
    if (m == NULL) {
        printf("error unknown message %s\n", tokens[1]);
        return;
    }
    len = strlen(tokens[2]);
    if (len % 2u != 0u || len / 2u > sizeof data) {
        printf("error bad hex data\n");
        return;
    }
    len /= 2u;
    for (i = 0u; i < len; i++) {
        const int byte = hex_byte(&tokens[2][2u * i]);
        if (byte < 0) {
            printf("error bad hex data\n");
            return;
        }
        data[i] = (uint8_t)byte;
    }
    if (len != m->length) {
        printf("error %s is %zu bytes, %zu given\n", m->name, m->length, len);
        return;
    }
    memset(&s, 0, sizeof s);
    rc = m->unpack(&s, data, len);
    if (rc != 0) {
        printf("error unpack of %s returned %d\n", m->name, rc);
        return;
    }
    for (i = 0u; i < m->nfields; i++) {
        if (i > 0u) {
            printf(" ");
        }
        print_field((const unsigned char *)&s, &m->fields[i]);
    }
    printf("\n");
}

int main(void)
{
    char line[4096];
    char *tokens[MAX_TOKENS];

    while (fgets(line, sizeof line, stdin) != NULL) {
        size_t ntokens = 0u;
        size_t len = strlen(line);
        char *tok;

        if (len > 0u && line[len - 1u] != '\n' && !feof(stdin)) {
            int c;
            while ((c = getchar()) != EOF && c != '\n') {
            }
            printf("error line too long\n");
            fflush(stdout);
            continue;
        }
        for (tok = strtok(line, " \t\r\n"); tok != NULL; tok = strtok(NULL, " \t\r\n")) {
            if (ntokens == MAX_TOKENS) {
                break;
            }
            tokens[ntokens++] = tok;
        }
        if (ntokens == 0u) {
            printf("error empty line\n");
        } else if (ntokens == MAX_TOKENS) {
            printf("error too many values\n");
        } else if (strcmp(tokens[0], "list") == 0 && ntokens == 1u) {
            do_list();
        } else if (strcmp(tokens[0], "pack") == 0) {
            do_pack(tokens, ntokens);
        } else if (strcmp(tokens[0], "unpack") == 0) {
            do_unpack(tokens, ntokens);
        } else {
            printf("error unknown command %s\n", tokens[0]);
        }
        fflush(stdout);
    }
    return 0;
}

/*
 * fuzz_support.h — what the libFuzzer targets share: a reader over the
 * fuzzer's bytes (every read is defined, past the end it gives zeros) and
 * the contract check (a broken contract aborts, so libFuzzer reports it as
 * a crash with the input that broke it).
 */
#ifndef RINS_FUZZ_SUPPORT_H
#define RINS_FUZZ_SUPPORT_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/** The fuzzer's entry point (libFuzzer calls it once per input). */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/** Aborts with the condition's text unless it holds. */
#define FUZZ_CONTRACT(condition)                                                             \
    do {                                                                                     \
        if (!(condition)) {                                                                  \
            fprintf(stderr, "%s:%d: contract broken: %s\n", __FILE__, __LINE__, #condition); \
            abort();                                                                         \
        }                                                                                    \
    } while (0)

typedef struct {
    const uint8_t *data;
    size_t size;
    size_t offset;
} fuzz_reader_t;

static inline fuzz_reader_t fuzz_reader(const uint8_t *data, size_t size)
{
    fuzz_reader_t r;
    r.data = data;
    r.size = size;
    r.offset = 0u;
    return r;
}

static inline int fuzz_more(const fuzz_reader_t *r)
{
    return r->offset < r->size;
}

static inline size_t fuzz_left(const fuzz_reader_t *r)
{
    return r->size - r->offset;
}

/** n bytes into out (zeros past the end of the input). */
static inline void fuzz_bytes(fuzz_reader_t *r, void *out, size_t n)
{
    const size_t take = (n < fuzz_left(r)) ? n : fuzz_left(r);
    memset(out, 0, n);
    if (take > 0u) {
        memcpy(out, r->data + r->offset, take);
    }
    r->offset += take;
}

static inline uint8_t fuzz_u8(fuzz_reader_t *r)
{
    uint8_t v;
    fuzz_bytes(r, &v, sizeof v);
    return v;
}

static inline uint16_t fuzz_u16(fuzz_reader_t *r)
{
    uint8_t b[2];
    fuzz_bytes(r, b, sizeof b);
    return (uint16_t)(b[0] | (uint16_t)(b[1] << 8));
}

static inline uint32_t fuzz_u32(fuzz_reader_t *r)
{
    uint8_t b[4];
    fuzz_bytes(r, b, sizeof b);
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

/** Any double, NaN and infinities included (its bits from the input). */
static inline double fuzz_double(fuzz_reader_t *r)
{
    double v;
    fuzz_bytes(r, &v, sizeof v);
    return v;
}

static inline float fuzz_float(fuzz_reader_t *r)
{
    float v;
    fuzz_bytes(r, &v, sizeof v);
    return v;
}

#endif /* RINS_FUZZ_SUPPORT_H */

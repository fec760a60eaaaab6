/* fmu_state.h -- the one serialized FMU-state format of both pairs (docs/interop.md, "FMU
 * states: the serialized format").
 *
 * Included by both FMI layers (fmi2Functions.c, for both pairs), which keep
 * each live state in this form too: a state is its serialized bytes.  A header (magic,
 * format version, total size, CRC-32 of all that follows the checksum, mode, model
 * identifier, GUID and the counts) and a payload of doubles in the byte order of the
 * machine (little-endian on linux64 and win64): time, start time, internal step bound,
 * the inputs' holds, the state vector and every parameter value.  The CRC-32 is zlib's
 * (orchestration/cosim/fmu_state.py uses zlib.crc32, the only other reader).
 */
#ifndef PRHTS_FMU_STATE_H
#define PRHTS_FMU_STATE_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "fmi2_modes.h"

#define STATE_MAGIC "PRHTS_ST" /* 8 bytes, no terminator */
#define STATE_VERSION 1u
#define STATE_ID_LEN 64 /* model identifier and GUID fields, NUL-padded */

/* fmi2SetFMUstate of a state taken before initialization into an initialized instance,
 * in both layers */
#define STATE_BEFORE_INIT "the FMU state was taken before initialization: it holds no state"

/* byte offsets of the header's fields (docs/interop.md has the table) */
enum {
    STATE_AT_VERSION = 8,
    STATE_AT_SIZE = 12,
    STATE_AT_CRC = 16,
    STATE_AT_MODE = 20,
    STATE_AT_IDENTIFIER = 24,
    STATE_AT_GUID = STATE_AT_IDENTIFIER + STATE_ID_LEN,
    STATE_AT_COUNTS = STATE_AT_GUID + STATE_ID_LEN, /* n_inputs, n_y, n_values, reserved */
    STATE_AT_PAYLOAD = STATE_AT_COUNTS + 16         /* 168: 8-aligned */
};

/* The content of a state; the arrays point into the serialized bytes (state_view) or
 * at the instance's own data (state_write). */
typedef struct {
    int32_t mode; /* fmi2_modes.h: Instantiated (before initialisation), Step Complete, ... */
    int32_t n_inputs, n_y, n_values;
    double time, start_time, h_max;
    const double *inputs; /* 3 n_inputs: value, rate, time set of each, fmu_ode's order */
    const double *y;      /* n_y: physical states, then the port work (none before init) */
    const double *values; /* n_values: every parameter, in the model description's order */
} state_content;

static inline size_t state_size(int32_t n_inputs, int32_t n_y, int32_t n_values)
{
    return STATE_AT_PAYLOAD + sizeof(double) * (3 + 3 * (size_t)n_inputs + (size_t)n_y +
                                                (size_t)n_values);
}

/* CRC-32 (IEEE 802.3, reflected, as zlib.crc32) of n bytes: a state is a few hundred. */
static inline uint32_t state_crc32(const unsigned char *p, size_t n)
{
    uint32_t crc = 0xFFFFFFFFu;
    while (n--) {
        crc ^= *p++;
        for (int k = 0; k < 8; k++)
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

static inline void state_put_u32(unsigned char *at, uint32_t x) { memcpy(at, &x, 4); }
static inline uint32_t state_u32(const unsigned char *at)
{
    uint32_t x;
    memcpy(&x, at, 4);
    return x;
}

/* Write s, a state of the FMU (identifier, guid), into out (state_size bytes). */
static inline void state_write(unsigned char *out, const state_content *s,
                               const char *identifier, const char *guid)
{
    size_t size = state_size(s->n_inputs, s->n_y, s->n_values);
    int32_t counts[4] = {s->n_inputs, s->n_y, s->n_values, 0};
    double head[3] = {s->time, s->start_time, s->h_max};
    memset(out, 0, STATE_AT_PAYLOAD);
    memcpy(out, STATE_MAGIC, 8);
    state_put_u32(out + STATE_AT_VERSION, STATE_VERSION);
    state_put_u32(out + STATE_AT_SIZE, (uint32_t)size);
    memcpy(out + STATE_AT_MODE, &s->mode, 4);
    strncpy((char *)out + STATE_AT_IDENTIFIER, identifier, STATE_ID_LEN - 1);
    strncpy((char *)out + STATE_AT_GUID, guid, STATE_ID_LEN - 1);
    memcpy(out + STATE_AT_COUNTS, counts, sizeof counts);
    unsigned char *d = out + STATE_AT_PAYLOAD;
    memcpy(d, head, sizeof head);
    d += sizeof head;
    memcpy(d, s->inputs, sizeof(double) * 3 * (size_t)s->n_inputs);
    d += sizeof(double) * 3 * (size_t)s->n_inputs;
    if (s->n_y > 0)
        memcpy(d, s->y, sizeof(double) * (size_t)s->n_y);
    d += sizeof(double) * (size_t)s->n_y;
    memcpy(d, s->values, sizeof(double) * (size_t)s->n_values);
    state_put_u32(out + STATE_AT_CRC, state_crc32(out + STATE_AT_MODE, size - STATE_AT_MODE));
}

/* The content of bytes that state_check accepted (or that state_write wrote); the
 * arrays point into them, which must be 8-aligned (a malloc'd copy); read them with
 * memcpy (the bytes may have come from a host's buffer). */
static inline state_content state_view(const unsigned char *in)
{
    state_content s;
    int32_t counts[4];
    double head[3];
    memcpy(&s.mode, in + STATE_AT_MODE, 4);
    memcpy(counts, in + STATE_AT_COUNTS, sizeof counts);
    memcpy(head, in + STATE_AT_PAYLOAD, sizeof head);
    s.n_inputs = counts[0], s.n_y = counts[1], s.n_values = counts[2];
    s.time = head[0], s.start_time = head[1], s.h_max = head[2];
    s.inputs = (const double *)(const void *)(in + STATE_AT_PAYLOAD + sizeof head);
    s.y = s.inputs + 3 * s.n_inputs;
    s.values = s.y + s.n_y;
    return s;
}

/* 0 if the n bytes at in are an intact state of the FMU (identifier, guid) with n_inputs
 * inputs, n_values parameters and at most max_y states; else -1 with the reason in why.
 * in need not be aligned. */
static inline int state_check(const unsigned char *in, size_t n, const char *identifier,
                              const char *guid, int32_t n_inputs, int32_t n_values,
                              int32_t max_y, char *why, size_t len)
{
    char id[STATE_ID_LEN], g[STATE_ID_LEN];
    int32_t counts[4], mode;
    if (n < STATE_AT_PAYLOAD || memcmp(in, STATE_MAGIC, 8) != 0) {
        snprintf(why, len, "%zu bytes that are not a serialized prhts FMU state", n);
        return -1;
    }
    if (state_u32(in + STATE_AT_VERSION) != STATE_VERSION) {
        snprintf(why, len, "a state of format version %u; this FMU reads version %u",
                 state_u32(in + STATE_AT_VERSION), STATE_VERSION);
        return -1;
    }
    if (state_u32(in + STATE_AT_SIZE) != n) {
        snprintf(why, len, "%zu bytes, the state's header says %u: truncated or extended", n,
                 state_u32(in + STATE_AT_SIZE));
        return -1;
    }
    uint32_t crc = state_crc32(in + STATE_AT_MODE, n - STATE_AT_MODE);
    if (crc != state_u32(in + STATE_AT_CRC)) {
        snprintf(why, len, "checksum mismatch (CRC-32 %08x, the header says %08x): the state "
                 "is corrupt", crc, state_u32(in + STATE_AT_CRC));
        return -1;
    }
    memcpy(id, in + STATE_AT_IDENTIFIER, STATE_ID_LEN);
    memcpy(g, in + STATE_AT_GUID, STATE_ID_LEN);
    id[STATE_ID_LEN - 1] = g[STATE_ID_LEN - 1] = '\0';
    if (strncmp(id, identifier, STATE_ID_LEN - 1) != 0) {
        snprintf(why, len, "a state of %s, not of %s", id, identifier);
        return -1;
    }
    if (strncmp(g, guid, STATE_ID_LEN - 1) != 0) {
        snprintf(why, len, "a state of another build of %s (GUID %s, this FMU's %s)", id, g,
                 guid);
        return -1;
    }
    memcpy(&mode, in + STATE_AT_MODE, 4);
    memcpy(counts, in + STATE_AT_COUNTS, sizeof counts);
    if (!state_mode_valid(mode)) {
        snprintf(why, len, "the serialized state records mode %d (%s), which no state has",
                 (int)mode, mode_name(mode));
        return -1;
    }
    if (counts[0] != n_inputs || counts[2] != n_values || counts[1] < 0 || counts[1] > max_y ||
        (mode == MODE_INSTANTIATED) != (counts[1] == 0) ||
        n != state_size(counts[0], counts[1], counts[2])) {
        snprintf(why, len, "the serialized state is inconsistent (mode %s, %d inputs, %d "
                 "states, %d parameters)", mode_name(mode), (int)counts[0], (int)counts[1],
                 (int)counts[2]);
        return -1;
    }
    size_t n_doubles = (n - STATE_AT_PAYLOAD) / sizeof(double);
    for (size_t i = 0; i < n_doubles; i++) {
        double x;
        memcpy(&x, in + STATE_AT_PAYLOAD + sizeof(double) * i, sizeof x);
        if (!isfinite(x)) {
            snprintf(why, len, "the serialized state holds a non-finite value");
            return -1;
        }
    }
    /* the step bound: > 0 once initialised (it bounds every internal step), 0 before */
    double h_max;
    memcpy(&h_max, in + STATE_AT_PAYLOAD + 2 * sizeof(double), sizeof h_max);
    if (mode == MODE_INSTANTIATED ? h_max != 0.0 : !(h_max > 0.0)) {
        snprintf(why, len, "the serialized state's internal step bound %.17g s is not %s",
                 h_max, mode == MODE_INSTANTIATED ? "0 (before initialization)" : "positive");
        return -1;
    }
    return 0;
}

#endif

/* Wire form of the core's records: see ap_record.h. Integer-only, portable (no assumption on the host's
 * byte order: every element goes through a uint64_t and is written byte by byte, little-endian). */
#include "ap_record.h"

#include <string.h>

static uint64_t load_element(const uint8_t *p, uint8_t size, uint8_t is_signed)
{
    switch (size) {
    case 1: {
        uint8_t u;
        memcpy(&u, p, 1);
        return is_signed ? (uint64_t)(int64_t)(int8_t)u : (uint64_t)u;
    }
    case 2: {
        uint16_t u;
        memcpy(&u, p, 2);
        return is_signed ? (uint64_t)(int64_t)(int16_t)u : (uint64_t)u;
    }
    case 4: {
        uint32_t u;
        memcpy(&u, p, 4);
        return is_signed ? (uint64_t)(int64_t)(int32_t)u : (uint64_t)u;
    }
    default: {
        uint64_t u;
        memcpy(&u, p, 8);
        return u;
    }
    }
}

static void store_element(uint8_t *p, uint8_t size, uint64_t v)
{
    switch (size) {
    case 1: {
        uint8_t u = (uint8_t)v;
        memcpy(p, &u, 1);
        break;
    }
    case 2: {
        uint16_t u = (uint16_t)v;
        memcpy(p, &u, 2);
        break;
    }
    case 4: {
        uint32_t u = (uint32_t)v;
        memcpy(p, &u, 4);
        break;
    }
    default:
        memcpy(p, &v, 8);
        break;
    }
}

void ap_record_pack(const ap_record_t *r, const void *rec, uint8_t *buf)
{
    const uint8_t *base = (const uint8_t *)rec;
    uint16_t i, k;
    uint8_t b;
    for (i = 0; i < r->n_fields; ++i) {
        const ap_field_t *f = &r->fields[i];
        for (k = 0; k < f->count; ++k) {
            uint64_t v = load_element(base + f->offset + (size_t)k * f->size, f->size, f->is_signed);
            for (b = 0; b < f->size; ++b) {
                *buf++ = (uint8_t)(v >> (8u * b));
            }
        }
    }
}

void ap_record_unpack(const ap_record_t *r, void *rec, const uint8_t *buf)
{
    uint8_t *base = (uint8_t *)rec;
    uint16_t i, k;
    uint8_t b;
    for (i = 0; i < r->n_fields; ++i) {
        const ap_field_t *f = &r->fields[i];
        for (k = 0; k < f->count; ++k) {
            uint64_t v = 0;
            for (b = 0; b < f->size; ++b) {
                v |= (uint64_t)(*buf++) << (8u * b);
            }
            store_element(base + f->offset + (size_t)k * f->size, f->size, v);
        }
    }
}

const ap_record_t *ap_record_get(int which)
{
    switch (which) {
    case 0:
        return &ap_record_config;
    case 1:
        return &ap_record_state;
    case 2:
        return &ap_record_inputs;
    case 3:
        return &ap_record_outputs;
    default:
        return NULL;
    }
}

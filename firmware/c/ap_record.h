/* Field descriptors of the core's records (configuration, state, inputs, outputs).
 *
 * Each record's fields are listed once, as an X-macro in ap_core.h; the struct and its descriptor table
 * are both expanded from that list, so they cannot drift apart. The descriptors serve the vector runner
 * (ap_run.c, on the host and on the Cortex-M4) and the Python equivalence harness (equivalence.py reads
 * them from the shared library). The control core itself never uses them: they are not part of its
 * flash figure.
 *
 * Wire form of a record (vector and output files): its fields in declaration order, each element in its
 * own size, little-endian, no padding. */
#ifndef AP_RECORD_H
#define AP_RECORD_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    const char *name;
    uint16_t offset;   /* byte offset of the first element in the struct */
    uint8_t size;      /* bytes per element: 1, 2, 4 or 8 */
    uint8_t is_signed; /* 1 for intN_t, 0 for uintN_t */
    uint16_t count;    /* elements: 1 for a scalar, N for an array member */
} ap_field_t;

typedef struct {
    const char *name;
    const ap_field_t *fields;
    uint16_t n_fields;
    uint16_t struct_size; /* sizeof the C struct */
    uint16_t wire_size;   /* bytes in the wire form */
} ap_record_t;

/* Field-list expanders. A list is written as
 *   #define AP_X_FIELDS(S, A) S(uint16_t, heading) A(int32_t, x, 3) ...
 * with S for a scalar and A for an array member. */
#define AP_STRUCT_SCALAR(type, name) type name;
#define AP_STRUCT_ARRAY(type, name, n) type name[n];

#define AP_IS_SIGNED(type) ((type)-1 < (type)0)
#define AP_DESC_SCALAR(stype, type, name) \
    {#name, (uint16_t)offsetof(stype, name), (uint8_t)sizeof(type), (uint8_t)AP_IS_SIGNED(type), 1u},
#define AP_DESC_ARRAY(stype, type, name, n) \
    {#name, (uint16_t)offsetof(stype, name), (uint8_t)sizeof(type), (uint8_t)AP_IS_SIGNED(type), (uint16_t)(n)},

#define AP_WIRE_SCALAR(type, name) + sizeof(type)
#define AP_WIRE_ARRAY(type, name, n) + sizeof(type) * (n)

/* Wire form <-> struct. buf holds r->wire_size bytes. */
void ap_record_pack(const ap_record_t *r, const void *rec, uint8_t *buf);
void ap_record_unpack(const ap_record_t *r, void *rec, const uint8_t *buf);

/* The four records of the core, and a lookup by index (0 config, 1 state, 2 inputs, 3 outputs) for the
 * harness. */
extern const ap_record_t ap_record_config;
extern const ap_record_t ap_record_state;
extern const ap_record_t ap_record_inputs;
extern const ap_record_t ap_record_outputs;
const ap_record_t *ap_record_get(int which);

#endif

/* STUB (pipeline test) */
#ifndef AP_CORE_H
#define AP_CORE_H
#include <stdint.h>
#include "ap_record.h"
#define AP_CONFIG_FIELDS(S, A) S(int32_t, kp) S(int16_t, limit)
#define AP_STATE_FIELDS(S, A) S(int32_t, acc) A(int16_t, hist, 3) S(uint16_t, ticks)
#define AP_INPUTS_FIELDS(S, A) S(uint16_t, heading) S(uint8_t, heading_fresh) S(int32_t, rot)
#define AP_OUTPUTS_FIELDS(S, A) S(int16_t, rudder_order) S(uint8_t, mode)
typedef struct { AP_CONFIG_FIELDS(AP_STRUCT_SCALAR, AP_STRUCT_ARRAY) } ap_config_t;
typedef struct { AP_STATE_FIELDS(AP_STRUCT_SCALAR, AP_STRUCT_ARRAY) } ap_state_t;
typedef struct { AP_INPUTS_FIELDS(AP_STRUCT_SCALAR, AP_STRUCT_ARRAY) } ap_inputs_t;
typedef struct { AP_OUTPUTS_FIELDS(AP_STRUCT_SCALAR, AP_STRUCT_ARRAY) } ap_outputs_t;
void ap_config_default(ap_config_t *cfg);
void ap_init(const ap_config_t *cfg, ap_state_t *st);
void ap_step(const ap_config_t *cfg, ap_state_t *st, const ap_inputs_t *in, ap_outputs_t *out);
#endif

/* Descriptor tables of the core's records, expanded from the field lists in ap_core.h. */
#include "ap_core.h"
#include "ap_record.h"

#define RECORD(var, label, stype, LIST)                                                       \
    static const ap_field_t var##_fields[] = {LIST(var##_S, var##_A)};                         \
    const ap_record_t ap_record_##var = {label, var##_fields,                                  \
                                         (uint16_t)(sizeof var##_fields / sizeof(ap_field_t)), \
                                         (uint16_t)sizeof(stype), (uint16_t)(0 LIST(AP_WIRE_SCALAR, AP_WIRE_ARRAY))};

#define config_S(type, name) AP_DESC_SCALAR(ap_config_t, type, name)
#define config_A(type, name, n) AP_DESC_ARRAY(ap_config_t, type, name, n)
#define state_S(type, name) AP_DESC_SCALAR(ap_state_t, type, name)
#define state_A(type, name, n) AP_DESC_ARRAY(ap_state_t, type, name, n)
#define inputs_S(type, name) AP_DESC_SCALAR(ap_inputs_t, type, name)
#define inputs_A(type, name, n) AP_DESC_ARRAY(ap_inputs_t, type, name, n)
#define outputs_S(type, name) AP_DESC_SCALAR(ap_outputs_t, type, name)
#define outputs_A(type, name, n) AP_DESC_ARRAY(ap_outputs_t, type, name, n)

RECORD(config, "config", ap_config_t, AP_CONFIG_FIELDS)
RECORD(state, "state", ap_state_t, AP_STATE_FIELDS)
RECORD(inputs, "inputs", ap_inputs_t, AP_INPUTS_FIELDS)
RECORD(outputs, "outputs", ap_outputs_t, AP_OUTPUTS_FIELDS)

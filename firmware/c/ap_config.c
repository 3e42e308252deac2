/* The generated default configuration (gen/ap_tables.h AP_CONFIG_DEFAULT_INIT): constant data in flash, a
 * unit of its own so that `make size` shows it apart from the code. */
#include "ap_core.h"

const ap_config_t ap_config_default_table = AP_CONFIG_DEFAULT_INIT;

void ap_config_default(ap_config_t *cfg) { *cfg = ap_config_default_table; }

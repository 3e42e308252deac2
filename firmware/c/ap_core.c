#include "ap_core.h"
void ap_config_default(ap_config_t *cfg) { cfg->kp = 3; cfg->limit = 3000; }
void ap_init(const ap_config_t *cfg, ap_state_t *st) { (void)cfg; st->acc = 0; st->hist[0] = st->hist[1] = st->hist[2] = 0; st->ticks = 0; }
void ap_step(const ap_config_t *cfg, ap_state_t *st, const ap_inputs_t *in, ap_outputs_t *out) {
  int32_t e = (int32_t)in->heading - 31416;
  int32_t u = e * cfg->kp + (in->rot >> 10);
  if (u > cfg->limit) u = cfg->limit;
  if (u < -cfg->limit) u = -cfg->limit;
  st->acc += u; st->hist[2] = st->hist[1]; st->hist[1] = st->hist[0]; st->hist[0] = (int16_t)u;
  st->ticks = (uint16_t)(st->ticks + 1u);
  out->rudder_order = (int16_t)u; out->mode = in->heading_fresh;
}

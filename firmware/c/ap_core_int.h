/* The control core's internal interface: what its translation units (ap_core.c the step, commands and
 * supervision; ap_angle.c; ap_pid.c the paper's law; ap_planned.c the planned law; ap_track.c NAV;
 * ap_trial.c TRIAL; ap_config.c the default configuration; ap_fixed.c the arithmetic's one copy) call in
 * each other, as firmware/core/'s modules import each other. Not for the application: its API is ap_core.h.
 * The function names are the Python core's (angle.norm_fine is norm_fine, planned.turn_rate is
 * planned_turn_rate, track.step is nav_step, trial.step is trial_step). */
#ifndef AP_CORE_INT_H
#define AP_CORE_INT_H

#include <stdint.h>

#include "ap_core.h"
#include "ap_fixed.h"

/* The command conversions divide (64-bit): kept out of line, once each. */
#if defined(__GNUC__)
#define AP_NOINLINE __attribute__((noinline))
#else
#define AP_NOINLINE
#endif

#define FINE(x) ((int32_t)(x) * (1 << AP_FINE_SHIFT)) /* wire -> fine (|x| <= 2^16: fits int32) */
/* lshift64(x, ISHIFT) of an int32 x: below 2^47 in magnitude, never saturates (a product: no signed shift) */
#define ISCALE(x) ((int64_t)(x) * (INT64_C(1) << AP_ISHIFT))

/* ap_core.c: an input's age after a tick (0 when fresh, else one more up to AGE_MAX) */
uint16_t age_after(uint16_t age, uint8_t fresh);
/* ap_core.c: a tick counter's next value, clamp(n + 1, 0, COUNT_MAX) (also TRIAL's tcnt) */
int32_t count_up(int32_t n);

/* ap_angle.c: firmware/core/angle.py */
int32_t norm_wire(int32_t h);
int32_t norm_fine(int32_t x);
int32_t diff_fine(int32_t a, int32_t b);
uint16_t fine_to_wire(int32_t x);
int32_t sin_q14(int32_t ph);
int32_t heading_phase(int32_t h);

/* ap_pid.c: firmware/core/pid.py and the paper law's setpoint path (autopilot._setpoint_path,
 * _shaped_setpoint). pid_step: one tick in AUTO/TURN; *e the error, *sp the setpoint (fine); 1 when the
 * order was clamped. */
int pid_step(const ap_config_t *cfg, ap_state_t *st, int heading_ok, int switched, int32_t *e, int32_t *sp);

/* ap_planned.c: firmware/core/planned.py */
void planned_change_heading(ap_state_t *st, int32_t arg);
void planned_set_heading(ap_state_t *st, int32_t hts);
void planned_set_heading_dir(ap_state_t *st, int32_t hts, int port);
void planned_engage(const ap_config_t *cfg, ap_state_t *st);
void planned_heading_rate(ap_state_t *st, int32_t moved_fine, int fresh);
int planned_step(const ap_config_t *cfg, ap_state_t *st, int heading_ok);

/* ap_track.c: firmware/core/track.py (NAV) */
void nav_ages(const ap_config_t *cfg, const ap_inputs_t *in, ap_state_t *st);
int nav_position_ok(const ap_config_t *cfg, const ap_state_t *st);
void nav_set_xte_limit(ap_state_t *st, int32_t arg);
void nav_set_lookahead(ap_state_t *st, int32_t arg);
int nav_engage(const ap_config_t *cfg, ap_state_t *st);
void nav_leave(ap_state_t *st);
uint16_t nav_step(const ap_config_t *cfg, ap_state_t *st, int heading_ok);
uint16_t nav_event_alarms(const ap_state_t *st);

/* ap_trial.c: firmware/core/trial.py (TRIAL) */
void trial_start(const ap_config_t *cfg, ap_state_t *st, int32_t arg);
void trial_abort(ap_state_t *st);
int32_t trial_step(ap_state_t *st, int heading_ok);

#endif

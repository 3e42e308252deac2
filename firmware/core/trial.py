"""The TRIAL mode (``MODE_TRIAL``): the sea-trial rudder pattern the autopilot applies for commissioning.

Started by the panel's TRIAL command (65301 command 3, ``CMD_TRIAL``; its argument the PRBS amplitude in
0.0001 rad, 0 = ``TRIAL_AMP``; a negative argument: the two-level PRBS, at -arg and ``TRIAL_LEVEL2`` times it)
in AUTO with a valid heading; refused otherwise. Phases (``State.tph``):

1. ``TRIAL_PRBS``: a pseudo-random binary rudder sequence of ``TRIAL_BITS`` bits, ``TRIAL_HOLD_S`` each
   (7-bit LFSR x^7 + x^6 + 1 from ``TRIAL_SEED``: runs of 1 to 4 bits, 8 ones in 16), ±amplitude about the
   weather helm the heading hold had reached (its integrator, ``tbias``). The small-signal Nomoto model
   (K, T) is what a heading keeper needs; a ±1 deg PRBS with 30 s holds excites the slow yaw pole and stays
   in the linear range (docs/firmware.md "The TRIAL mode" says why not a zig-zag). Heading excursion
   bounded: a bit that would take the heading further than ``TRIAL_BOUND`` from the held heading
   (``thdg``) is inverted while it would. The two-level PRBS (a negative argument; ``tamp`` < 0 holds
   -amplitude): a bit's amplitude is the amplitude or ``TRIAL_LEVEL2`` times it, chosen by bit
   ``TRIAL_LEVEL_BIT`` of the LFSR (the sign six bits earlier: 7 of the 16 bits at the higher level, 9 at
   the lower, both signs at both), so one trial sees the yaw at two amplitudes (1 and 3 deg from the
   default): the nonlinear (cubic) term apart from K without the relay's 10 deg. No state of its own (C
   State stays 256 B); the order is clamped to the rudder limit as before.
2. ``TRIAL_RELAY``: a short relay (zig-zag) at ``TRIAL_RELAY_AMP`` about the same bias, switching when the
   heading passes ``±TRIAL_RELAY_BOUND``, for ``TRIAL_SWITCHES`` switches or ``TRIAL_RELAY_S``: the
   large-amplitude turn rate the turn planner needs (K at a second amplitude).
3. ``TRIAL_END``: rudder midships for ``TRIAL_END_S``, then STANDBY (the mode hands back by itself).

Heading lost or frozen, or a steering command of the operator (STANDBY, a heading, a change of heading,
TRIAL again) aborts: straight to phase 3 (midships, then STANDBY). ENGAGE and OVERRIDE leave the trial as
from any mode (AUTO bumpless from the present rudder; manual). Acknowledge and the limits do not abort.

Tick counts come from ``tsec`` (ticks per second, one division when the trial starts): no division per tick.
"""

from __future__ import annotations

from .angle import diff_fine
from .fixed import clamp, div_trunc, rshift_round, sat16
from .io import FINE_SHIFT, ISHIFT, MODE_STANDBY, MODE_TRIAL, Config, State

TRIAL_NONE = 0
TRIAL_PRBS = 1
TRIAL_RELAY = 2
TRIAL_END = 3
TRIAL_AMP = 175  # default PRBS amplitude, 0.0001 rad (1 deg)
TRIAL_AMP_MIN = 35  # 0.2 deg
TRIAL_AMP_MAX = 873  # 5 deg
TRIAL_HOLD_S = 30  # s per PRBS bit
TRIAL_BITS = 16  # 8 minutes of PRBS
TRIAL_SEED = 10  # LFSR start: bits 0011110010001011
TRIAL_BOUND = 1745  # PRBS heading excursion bound, 0.0001 rad (10 deg)
TRIAL_RELAY_AMP = 1745  # relay amplitude, 0.0001 rad (10 deg)
TRIAL_RELAY_BOUND = 1745  # relay switching heading, 0.0001 rad (10 deg)
TRIAL_SWITCHES = 3  # relay switches
TRIAL_RELAY_S = 100  # s at most in the relay
TRIAL_END_S = 10  # s of midships before STANDBY
TRIAL_LEVEL2 = 3  # the two-level PRBS: the higher level over the lower
TRIAL_LEVEL_BIT = 64  # the two-level PRBS: the LFSR's bit that chooses the higher level


def _lfsr(st: State) -> int:
    """The next PRBS bit as a rudder sign (+1 starboard, -1 port); advances ``st.tlf``."""
    lf = st.tlf
    b = ((lf >> 6) ^ (lf >> 5)) & 1
    st.tlf = ((lf << 1) | b) & 127
    if b != 0:
        return 1
    return -1


def start(cfg: Config, st: State, arg: int) -> None:
    """CMD_TRIAL in AUTO with a valid heading (the caller checks): phase 1 from the present heading."""
    lim = st.rudder_limit
    amp = clamp(arg, -TRIAL_AMP_MAX, TRIAL_AMP_MAX)
    if amp < 0:
        amp = -amp
    if amp == 0:
        amp = TRIAL_AMP
    amp = clamp(amp, TRIAL_AMP_MIN, TRIAL_AMP_MAX)
    if arg < 0:  # two-level: negative (its sign the pattern's flag)
        amp = -amp
    st.mode = MODE_TRIAL
    st.tph = TRIAL_PRBS
    st.tcnt = 0
    st.tbit = 0
    st.tamp = amp
    st.tsec = clamp(div_trunc(1000, cfg.ts_ms), 1, 1000)
    st.tbias = clamp(sat16(rshift_round(st.integ, ISHIFT + FINE_SHIFT)), -lim, lim)
    st.thdg = st.heading
    st.tlf = TRIAL_SEED
    st.tsg = _lfsr(st)


def abort(st: State) -> None:
    """Heading lost or an operator's steering command: midships, then STANDBY (phase 3)."""
    if st.tph != TRIAL_END:
        st.tph = TRIAL_END
        st.tcnt = 0


def step(cfg: Config, st: State, heading_ok: int) -> int:
    """One tick in TRIAL: sets ``st.order`` and ``st.u``; returns held heading - heading (fine, the outputs'
    heading error), 0 without a valid heading."""
    if heading_ok == 0:
        abort(st)
    st.tcnt = clamp(st.tcnt + 1, 0, 2147483647)
    e = 0
    if heading_ok != 0:
        e = diff_fine(st.heading << FINE_SHIFT, st.thdg << FINE_SHIFT)  # + = to starboard of the held
    lim = st.rudder_limit
    amp = 0
    if st.tph == TRIAL_PRBS and st.tcnt >= TRIAL_HOLD_S * st.tsec:
        st.tcnt = 0
        st.tbit = st.tbit + 1
        if st.tbit >= TRIAL_BITS:  # on to the relay, first towards the held heading
            st.tph = TRIAL_RELAY
            st.tbit = 0
            st.tsg = 1
            if e > 0:
                st.tsg = -1
        else:
            st.tsg = _lfsr(st)
    if st.tph == TRIAL_PRBS:
        amp = st.tamp
        if amp < 0:  # the two-level PRBS: the LFSR's level bit
            amp = -amp
            if (st.tlf & TRIAL_LEVEL_BIT) != 0:
                amp = amp * TRIAL_LEVEL2
        bound = TRIAL_BOUND << FINE_SHIFT
        if st.tsg > 0 and e > bound:
            st.tsg = -1
        elif st.tsg < 0 and e < -bound:
            st.tsg = 1
    elif st.tph == TRIAL_RELAY:
        amp = TRIAL_RELAY_AMP
        bound = TRIAL_RELAY_BOUND << FINE_SHIFT
        if (st.tsg > 0 and e > bound) or (st.tsg < 0 and e < -bound):
            st.tsg = -st.tsg
            st.tbit = st.tbit + 1
        if st.tbit >= TRIAL_SWITCHES or st.tcnt >= TRIAL_RELAY_S * st.tsec:
            abort(st)
    if st.tph == TRIAL_END:
        st.order = 0
        if st.tcnt >= TRIAL_END_S * st.tsec:
            st.mode = MODE_STANDBY
            st.tph = TRIAL_NONE
            st.tcnt = 0
    else:
        st.order = clamp(st.tbias + st.tsg * amp, -lim, lim)
    st.u = st.order << FINE_SHIFT
    return -e

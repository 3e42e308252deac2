"""The discretised PID of one working point (parallel form, all terms on the error).

    u[k]  = P[k] + I[k] + D[k]
    P[k]  = Kp e[k]
    I[k]  = I[k-1] + (Ki Ts / 2) (e[k] + e[k-1])            trapezoidal (Tustin) integrator
    ed[k] = a ed[k-1] + b (e[k] - e[k-1])                     Tustin of s / (1 + gamma s)
    D[k]  = Kd ed[k]                                          a = (2g - Ts)/(2g + Ts), b = 2/(2g + Ts)

Anti-windup: the integrator does not move when the output is at the rudder limit and the increment would push
it further (conditional integration), and the integrator itself is clamped to the limit. The clamped output is
stored (``state.u``). ``ed`` is the filtered error derivative, independent of the gains, so a switch of
controllers only needs the integrator re-seeded (bumpless transfer, :func:`pid_bumpless`; with
``Config.bumpless = 0`` the caller skips it: the paper's plain switching, the new gains act on the kept
state).
"""

from __future__ import annotations

from .fixed import add32, add64, clamp, lshift64, mul_shift32, mul_shift64, rshift_round, sub32
from .io import FINE_SHIFT, ISHIFT, Config, State


def pid_derivative(cfg: Config, st: State, p: int, e: int) -> None:
    """Update the filtered error derivative ``st.ed`` (fine units per second) with the error ``e`` (fine)."""
    de = sub32(e, st.e_prev)
    st.ed = add32(mul_shift32(st.ed, cfg.da_m[p], cfg.da_s[p]), mul_shift32(de, cfg.db_m[p], cfg.db_s[p]))


def pid_bumpless(cfg: Config, st: State, p: int, e: int) -> None:
    """Seed the integrator of point ``p`` so that P + I + D equals the last output ``st.u``."""
    lim = lshift64(st.rudder_limit << FINE_SHIFT, ISHIFT)
    pterm = mul_shift32(e, cfg.kp_m[p], cfg.kp_s[p])
    dterm = mul_shift32(st.ed, cfg.kd_m[p], cfg.kd_s[p])
    st.integ = clamp(lshift64(sub32(sub32(st.u, pterm), dterm), ISHIFT), -lim, lim)


def pid_output(cfg: Config, st: State, p: int, e: int, integrate: int) -> int:
    """One PID step for point ``p`` on error ``e`` (fine); returns the unclamped output (fine, int32).

    ``integrate`` = 0 freezes the integrator. Call :func:`pid_derivative` first. Stores ``st.u`` (clamped
    to the rudder limit) and ``st.e_prev``.
    """
    lim = st.rudder_limit << FINE_SHIFT
    pterm = mul_shift32(e, cfg.kp_m[p], cfg.kp_s[p])
    dterm = mul_shift32(st.ed, cfg.kd_m[p], cfg.kd_s[p])
    if integrate != 0:
        esum = add32(e, st.e_prev)
        s = cfg.ki_s[p] - ISHIFT
        if s >= 0:
            inc = mul_shift64(esum, cfg.ki_m[p], s)
        else:
            inc = lshift64(esum * cfg.ki_m[p], -s)
        pre = add32(add32(pterm, rshift_round(st.integ, ISHIFT)), dterm)
        if not ((pre >= lim and inc > 0) or (pre <= -lim and inc < 0)):
            ilim = lshift64(lim, ISHIFT)
            st.integ = clamp(add64(st.integ, inc), -ilim, ilim)
    u = add32(add32(pterm, rshift_round(st.integ, ISHIFT)), dterm)
    st.u = clamp(u, -lim, lim)
    st.e_prev = e
    return u

/* The HAL's NMEA 2000 input: decoding, validation, drop counters, accept-from, the input latch and the
 * command queue; a port of firmware/hal/n2k_in.py (N2kInput, all-NMEA 2000 wiring: heading, rate of turn,
 * speed and rudder from NMEA 2000; the chart plotter's 129283 Cross Track Error and 129284 Navigation Data
 * for NAV mode, issue 19, with the next leg's bearing from 129285 Route/WP Information: ap_route.c),
 * inputs.py (InputLatch) and accept.py (AcceptPolicy.n2k_ok). Every
 * sample that is "not available", "error", out of range or a repeated SID is dropped and counted under
 * the same name as the Python HAL's (ap_app.h AP_APP_COUNTERS); only valid samples reach the core. */
#include "ap_app_int.h"

#define CMD_QUEUE_LEN 16u
#define SID_SLOTS 8u
#define NO_SID 255u

#define U16_NA 0xFFFFu
#define U16_ERR 0xFFFEu
#define S16_NA 0x7FFF
#define S16_ERR 0x7FFE
#define S32_NA 0x7FFFFFFF
#define S32_ERR 0x7FFFFFFE

uint8_t ap_in_unknown_source;

static struct {
    uint16_t heading;
    uint8_t heading_fresh;
    int32_t rot;
    uint8_t rot_fresh;
    uint16_t stw;
    uint8_t stw_fresh;
    int16_t rudder;
    uint8_t rudder_fresh;
    /* the plotter's track (NAV mode) */
    int32_t xte; /* 0.01 m, positive: right of the track */
    uint8_t xte_fresh;
    uint16_t btk, bwp; /* 0.0001 rad true */
    int32_t dwp; /* 0.01 m */
    uint8_t arrival; /* 1 arrival circle entered | 2 perpendicular crossed */
    uint8_t nav_fresh;
    uint16_t bnx; /* the next leg's bearing (from the route, 129285) */
    uint8_t bnx_ok;
} latch;

static struct {
    uint8_t cmd;
    int32_t arg;
} cmdq[CMD_QUEUE_LEN];
static uint8_t cmdq_head, cmdq_n;

static struct {
    uint8_t used;
    uint8_t which; /* 0 heading, 1 rate of turn, 2 speed, 3 cross-track error, 4 navigation data */
    uint8_t src;
    uint8_t sid;
} last_sid[SID_SLOTS];
static uint8_t sid_next;

static ap_app_params_t policy;

void ap_in_clear(void)
{
    ap_in_unknown_source = 0u;
    ap_zero(&latch, sizeof latch);
    ap_zero(cmdq, sizeof cmdq);
    cmdq_head = cmdq_n = 0u;
    ap_zero(last_sid, sizeof last_sid);
    sid_next = 0u;
    ap_zero(&policy, sizeof policy);
}

void ap_in_init(const ap_app_params_t *params) { policy = *params; }

uint16_t ap_in_heading(void) { return latch.heading; }

/* ---- the latch (InputLatch) ---- */

static void offer_command(uint8_t cmd, int32_t arg)
{
    if (cmdq_n >= CMD_QUEUE_LEN) {
        CNT(command_overflow);
        return;
    }
    cmdq[(cmdq_head + cmdq_n) % CMD_QUEUE_LEN].cmd = cmd;
    cmdq[(cmdq_head + cmdq_n) % CMD_QUEUE_LEN].arg = arg;
    cmdq_n++;
    CNT(acc_command);
}

void ap_in_fill(ap_inputs_t *in)
{
    in->heading = latch.heading;
    in->heading_fresh = latch.heading_fresh;
    in->rot = latch.rot;
    in->rot_fresh = latch.rot_fresh;
    in->stw = latch.stw;
    in->stw_fresh = latch.stw_fresh;
    in->rudder = latch.rudder;
    in->rudder_fresh = latch.rudder_fresh;
    in->xte = latch.xte;
    in->xte_fresh = latch.xte_fresh;
    in->btk = latch.btk;
    in->bwp = latch.bwp;
    in->dwp = latch.dwp;
    in->bnx = latch.bnx;
    in->bnx_ok = latch.bnx_ok;
    in->arrival = latch.arrival;
    in->nav_fresh = latch.nav_fresh;
    latch.xte_fresh = latch.nav_fresh = 0u;
    if (cmdq_n) {
        in->cmd = cmdq[cmdq_head].cmd;
        in->cmd_arg = cmdq[cmdq_head].arg;
        cmdq_head = (uint8_t)((cmdq_head + 1u) % CMD_QUEUE_LEN);
        cmdq_n--;
    } else {
        in->cmd = AP_CMD_NONE;
        in->cmd_arg = 0;
    }
    latch.heading_fresh = latch.rot_fresh = latch.stw_fresh = latch.rudder_fresh = 0u;
}

void ap_in_offer_heading(uint16_t h)
{
    latch.heading = h;
    latch.heading_fresh = 1u;
    CNT(acc_heading);
}

void ap_in_offer_rot(int32_t r)
{
    latch.rot = r;
    latch.rot_fresh = 1u;
    CNT(acc_rot);
}

void ap_in_offer_stw(uint16_t v)
{
    latch.stw = v;
    latch.stw_fresh = 1u;
    CNT(acc_stw);
}

/* a repeated SID from the same source is the same sample again */
static int stale(uint8_t which, uint8_t src, uint8_t sid)
{
    unsigned i;
    if (sid == NO_SID) {
        return 0;
    }
    for (i = 0u; i < SID_SLOTS; ++i) {
        if (last_sid[i].used && last_sid[i].which == which && last_sid[i].src == src) {
            if (last_sid[i].sid == sid) {
                return 1;
            }
            last_sid[i].sid = sid;
            return 0;
        }
    }
    for (i = 0u; i < SID_SLOTS; ++i) {
        if (!last_sid[i].used) {
            break;
        }
    }
    if (i == SID_SLOTS) { /* more sensor sources than slots: reuse one in turn */
        i = sid_next;
        sid_next = (uint8_t)((sid_next + 1u) % SID_SLOTS);
    }
    last_sid[i].used = 1u;
    last_sid[i].which = which;
    last_sid[i].src = src;
    last_sid[i].sid = sid;
    return 0;
}

/* ---- sensors ---- */

static void heading(uint8_t src, const uint8_t *p)
{
    uint16_t h = ap_get_u16(p + 1);
    if (h == U16_NA) {
        CNT(heading_na);
    } else if (h == U16_ERR) {
        CNT(heading_error);
    } else if ((p[7] & 3u) != 0u) {
        CNT(heading_reference);
    } else if (stale(0u, src, p[0])) {
        CNT(heading_stale);
    } else if (h <= AP_HAL_HEADING_MAX) {
        latch.heading = h;
        latch.heading_fresh = 1u;
        CNT(acc_heading);
    } else {
        CNT(heading_range);
    }
}

static void rot(uint8_t src, const uint8_t *p)
{
    int32_t r = (int32_t)ap_get_u32(p + 1);
    if (r == S32_NA) {
        CNT(rot_na);
    } else if (r == S32_ERR) {
        CNT(rot_error);
    } else if (stale(1u, src, p[0])) {
        CNT(rot_stale);
    } else if (r >= -AP_HAL_ROT_MAX && r <= AP_HAL_ROT_MAX) {
        latch.rot = r;
        latch.rot_fresh = 1u;
        CNT(acc_rot);
    } else {
        CNT(rot_range);
    }
}

static void speed(uint8_t src, const uint8_t *p)
{
    uint16_t v = ap_get_u16(p + 1);
    if (v == U16_NA) {
        CNT(stw_na);
    } else if (v == U16_ERR) {
        CNT(stw_error);
    } else if (stale(2u, src, p[0])) {
        CNT(stw_stale);
    } else if (v <= AP_HAL_STW_MAX) {
        latch.stw = v;
        latch.stw_fresh = 1u;
        CNT(acc_stw);
    } else {
        CNT(stw_range);
    }
}

static void rudder(const uint8_t *p)
{
    int16_t pos;
    if (p[0] != 0u) {
        return;
    }
    pos = ap_get_s16(p + 4);
    if (pos == S16_NA) {
        CNT(rudder_na); /* an order frame (another autopilot, a follow-up lever): not feedback */
    } else if (pos == S16_ERR) {
        CNT(rudder_error);
    } else if (pos >= -AP_HAL_RUDDER_MAX && pos <= AP_HAL_RUDDER_MAX) {
        latch.rudder = pos;
        latch.rudder_fresh = 1u;
        CNT(acc_rudder);
    } else {
        CNT(rudder_range);
    }
}

/* ---- the chart plotter's track (NAV mode, issue 19) ---- */

static void xte(uint8_t src, const uint8_t *p)
{
    int32_t x = (int32_t)ap_get_u32(p + 2);
    if (x == S32_NA) {
        CNT(xte_na);
    } else if (x == S32_ERR) {
        CNT(xte_error);
    } else if (ap_get_bits(p, 14u, 2u) == 1u) {
        CNT(xte_terminated);
    } else if (stale(3u, src, p[0])) {
        CNT(xte_stale);
    } else if (x >= -AP_HAL_XTE_MAX && x <= AP_HAL_XTE_MAX) {
        latch.xte = x;
        latch.xte_fresh = 1u;
        CNT(acc_xte);
    } else {
        CNT(xte_range);
    }
}

static void nav(uint8_t src, const uint8_t *p, uint16_t bnx)
{
    uint16_t btk = ap_get_u16(p + 12);
    uint16_t bwp = ap_get_u16(p + 14);
    uint32_t dist = ap_get_u32(p + 1);
    if (btk == U16_NA || bwp == U16_NA || dist == 0xFFFFFFFFu) {
        CNT(nav_na);
    } else if (btk > AP_HAL_HEADING_MAX || bwp > AP_HAL_HEADING_MAX || dist > AP_HAL_U32_MAX) {
        CNT(nav_error);
    } else if (ap_get_bits(p, 40u, 2u) != 0u) {
        CNT(nav_reference);
    } else if (stale(4u, src, p[0])) {
        CNT(nav_stale);
    } else {
        /* beyond 168 km the distance is clamped (no turn is that far ahead) */
        latch.btk = btk;
        latch.bwp = bwp;
        latch.dwp = dist < (uint32_t)AP_HAL_DIST_MAX ? (int32_t)dist : AP_HAL_DIST_MAX;
        latch.arrival = (uint8_t)((ap_get_bits(p, 44u, 2u) == 1u ? 1u : 0u) |
                                  (ap_get_bits(p, 42u, 2u) == 1u ? 2u : 0u));
        /* the next leg (ap_route_next_leg at the message's arrival), known or not */
        latch.bnx_ok = bnx <= AP_HAL_HEADING_MAX ? 1u : 0u;
        latch.bnx = latch.bnx_ok ? bnx : 0u;
        latch.nav_fresh = 1u;
        CNT(acc_nav);
    }
}

/* ---- commands ---- */

static int source_ok(uint8_t src, int which)
{
    uint64_t name;
    int known = ap_name_at(src, &name);
    unsigned i;
    if (policy.accept_any) {
        return 1;
    }
    for (i = 0u; i < policy.n_accept_addrs && i < AP_ACCEPT_MAX; ++i) {
        if (policy.accept_addrs[i] == src) {
            return 1;
        }
    }
    if (known) {
        for (i = 0u; i < policy.n_accept_names && i < AP_ACCEPT_MAX; ++i) {
            if (policy.accept_names[i] == name) {
                return 1;
            }
        }
    } else {
        ap_in_unknown_source = 1u;
    }
    if (which) {
        CNT(ign_command);
    } else {
        CNT(ign_127237);
    }
    return 0;
}

static void turn_orders(const uint8_t *p)
{
    int16_t rotv = ap_get_s16(p + 15);
    int16_t rad = ap_get_s16(p + 13);
    uint32_t tm = ap_get_bits(p, 11u, 3u);
    if (rotv != S16_NA) {
        int32_t r = (rotv < 0 ? -(int32_t)rotv : (int32_t)rotv) * AP_HAL_ROT_ORDER_SCALE;
        if (rotv >= S16_ERR - 1 || !(0 < r && r <= AP_HAL_ROT_MAX)) {
            CNT(command_range);
        } else {
            offer_command(AP_CMD_SET_ROT, r);
        }
    }
    if (rad != S16_NA) {
        int32_t a = rad < 0 ? -(int32_t)rad : (int32_t)rad;
        if (rad >= S16_ERR - 1 || !(AP_HAL_RADIUS_MIN <= a && a <= AP_HAL_RADIUS_MAX)) {
            CNT(command_range);
        } else {
            offer_command(AP_CMD_SET_RADIUS, a);
        }
    }
    if (tm == 1u) {
        offer_command(AP_CMD_SET_TURN_MODE, AP_TURN_RATE);
    } else if (tm == 2u) {
        offer_command(AP_CMD_SET_TURN_MODE, AP_TURN_RADIUS);
    } else if (tm == 0u) {
        CNT(command_unsupported); /* turn mode 0, rudder limit controlled */
    } else if (tm != 7u) {
        CNT(command_range);
    }
}

static void htc(uint8_t src, const uint8_t *p)
{
    uint16_t rl, ohl, hts;
    uint32_t mode;
    if (!source_ok(src, 0)) {
        return;
    }
    rl = ap_get_u16(p + 9);
    if (rl < U16_ERR - 1u) {
        if (rl <= AP_HAL_RUDDER_MAX) {
            offer_command(AP_CMD_SET_RUDDER_LIMIT, rl);
        } else {
            CNT(command_range);
        }
    }
    ohl = ap_get_u16(p + 11);
    if (ohl < U16_ERR - 1u) {
        if (ohl <= AP_HEADING_FULL / 2) {
            offer_command(AP_CMD_SET_OFF_HEADING_LIMIT, ohl);
        } else {
            CNT(command_range);
        }
    }
    turn_orders(p);
    mode = ap_get_bits(p, 8u, 3u);
    if (mode == 5u) {
        offer_command(AP_CMD_NAV, 0); /* Track Control: NAV mode (issue 19) */
    } else if (mode == 3u || mode == 4u) {
        offer_command(AP_CMD_ENGAGE, 0);
    } else if (mode <= 2u) {
        offer_command(AP_CMD_STANDBY, 0);
    }
    hts = ap_get_u16(p + 5);
    if (hts != U16_NA) {
        uint32_t dirn = ap_get_bits(p, 21u, 3u);
        if (hts > AP_HAL_HEADING_MAX) {
            CNT(command_range);
        } else if (dirn == 0u || dirn == 7u) {
            offer_command(AP_CMD_SET_HEADING, hts);
        } else if (dirn == 1u) {
            offer_command(AP_CMD_SET_HEADING_STBD, hts);
        } else if (dirn == 2u) {
            offer_command(AP_CMD_SET_HEADING_PORT, hts);
        } else {
            CNT(command_range);
        }
    }
}

static void proprietary_cmd(uint8_t src, const uint8_t *p, uint8_t n)
{
    uint8_t b[8];
    uint8_t i;
    uint8_t code;
    int32_t arg;
    if (n < 5u || ap_get_u16(p) != AP_PROPRIETARY_HEADER) {
        return; /* another manufacturer's proprietary frame: not ours */
    }
    if (!source_ok(src, 1)) {
        return;
    }
    for (i = 0u; i < 8u; ++i) {
        b[i] = i < n ? p[i] : 0xFFu;
    }
    code = b[2];
    arg = ap_get_s16(b + 3);
    if (code == 1u) {
        offer_command(AP_CMD_ACK, 0);
    } else if (code == 2u) {
        offer_command(AP_CMD_CHANGE_HEADING, arg);
    } else if (code == 3u) {
        offer_command(AP_CMD_TRIAL, arg);
    } else {
        CNT(command_unknown);
    }
}

void ap_in_feed(const ap_msg_t *m)
{
    /* the N2K layer has checked each PGN's length against its layout (decode_errors otherwise) */
    if (policy.n0183_sensors && (m->pgn == PGN_HEADING || m->pgn == PGN_ROT || m->pgn == PGN_SPEED)) {
        return; /* heading and speed from NMEA 0183: not read from NMEA 2000 (the Python node's handlers) */
    }
    switch (m->pgn) {
    case PGN_HEADING: heading(m->src, m->data); break;
    case PGN_ROT: rot(m->src, m->data); break;
    case PGN_SPEED: speed(m->src, m->data); break;
    case PGN_RUDDER: rudder(m->data); break;
    case PGN_XTE: xte(m->src, m->data); break;
    case PGN_NAV: nav(m->src, m->data, m->bnx); break;
    case PGN_HTC: htc(m->src, m->data); break;
    case PGN_COMMAND: proprietary_cmd(m->src, m->data, m->len); break;
    default: break;
    }
}

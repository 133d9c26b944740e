/* Hardware-independent core of the pan-tilt firmware (C99).
 * AVR note: int is 16 bit there, so every product that can exceed
 * 32767 is computed in int32_t explicitly. Divisions are kept out of the
 * 1 kHz path (Q16 gains, shifts) because a 32-bit divide costs ~40 us. */
#include "pantilt_core.h"
#include <string.h>

/* 32-bit literal on both AVR (int = 16 bit) and host (long = 64 bit), so
 * host tests overflow exactly where the AVR would */
#define I32(x) ((int32_t)(x))

enum { FR_IDLE = 0, FR_BODY, FR_CK1, FR_CK2, FR_END, FR_SKIP };

/* ------------------------------------------------------------------ */
/* framing                                                            */

uint8_t pt_checksum(const char *s, size_t n)
{
    uint8_t ck = 0;
    while (n--)
        ck ^= (uint8_t)*s++;
    return ck;
}

void pt_framer_init(pt_framer_t *f)
{
    memset(f, 0, sizeof(*f));
}

static void fr_start(pt_framer_t *f)
{
    f->state = FR_BODY;
    f->len = 0;
    f->ck = 0;
    f->hh = 0;
}

static int8_t hexval(uint8_t c)
{
    /* uppercase only: the protocol mandates two uppercase hex digits */
    if (c >= '0' && c <= '9')
        return (int8_t)(c - '0');
    if (c >= 'A' && c <= 'F')
        return (int8_t)(c - 'A' + 10);
    return -1;
}

pt_ev_t pt_framer_feed(pt_framer_t *f, uint8_t c)
{
    const uint8_t eol = (c == '\r' || c == '\n');
    int8_t h;

    switch (f->state) {
    case FR_IDLE:
        if (c == '$') {
            fr_start(f);
            return PT_EV_NONE;
        }
        return eol ? PT_EV_NONE : PT_EV_JUNK;
    case FR_BODY:
        if (c == '$') {              /* new frame before this one ended */
            fr_start(f);
            return PT_EV_TRUNC;
        }
        if (c == '*') {
            f->state = FR_CK1;
            return PT_EV_NONE;
        }
        if (eol) {                   /* line ended without *HH */
            f->state = FR_IDLE;
            return PT_EV_TRUNC;
        }
        if (c < 0x20 || c > 0x7e) {  /* binary noise inside a frame */
            f->state = FR_SKIP;
            return PT_EV_CKSUM;
        }
        if (f->len >= PT_MAX_BODY) {
            f->state = FR_SKIP;
            return PT_EV_LONG;
        }
        f->buf[f->len++] = (char)c;
        f->ck ^= c;
        return PT_EV_NONE;
    case FR_CK1:
    case FR_CK2:
        if (c == '$') {
            fr_start(f);
            return PT_EV_TRUNC;
        }
        if (eol) {
            f->state = FR_IDLE;
            return PT_EV_TRUNC;
        }
        h = hexval(c);
        if (h < 0) {
            f->state = FR_SKIP;
            return PT_EV_CKSUM;
        }
        if (f->state == FR_CK1) {
            f->hh = (uint8_t)(h << 4);
            f->state = FR_CK2;
        } else {
            f->hh |= (uint8_t)h;
            f->state = FR_END;
        }
        return PT_EV_NONE;
    case FR_END:
        if (eol) {
            f->state = FR_IDLE;
            if (f->hh != f->ck)
                return PT_EV_CKSUM;
            f->buf[f->len] = 0;
            return PT_EV_FRAME;
        }
        if (c == '$') {
            fr_start(f);
            return PT_EV_TRUNC;
        }
        f->state = FR_SKIP;          /* '*HH' not followed by CR/LF */
        return PT_EV_TRUNC;
    default: /* FR_SKIP: discard the rest of a rejected frame */
        if (c == '$')
            fr_start(f);
        else if (eol)
            f->state = FR_IDLE;
        return PT_EV_NONE;
    }
}

/* ------------------------------------------------------------------ */
/* formatting (no division: repeated subtraction is far cheaper on AVR) */

static const uint32_t P10_32[6] = {1000000000UL, 100000000UL, 10000000UL,
                                   1000000UL, 100000UL, 10000UL};

/* one decimal digit by repeated subtraction of a constant: with the
 * constant inlined this beats a table loop and a divide by far on AVR */
#define DIGIT16(P)                                                                                 \
    do {                                                                                           \
        d = '0';                                                                                   \
        while (w >= (P)) {                                                                         \
            w = (uint16_t)(w - (P));                                                               \
            d++;                                                                                   \
        }                                                                                          \
        if (d != '0' || started) {                                                                 \
            *p++ = (char)d;                                                                        \
            started = 1;                                                                           \
        }                                                                                          \
    } while (0)

size_t pt_fmt_uint(char *dst, uint32_t u)
{
    char *p = dst;
    uint16_t w;
    uint8_t started = 0, i, d;

    if (u >= 65536UL) { /* rare (t_ms): leading digits in 32 bit, down to 10^4 */
        for (i = 0; i < 6; i++) {
            d = '0';
            while (u >= P10_32[i]) {
                u -= P10_32[i];
                d++;
            }
            if (d != '0' || started) {
                *p++ = (char)d;
                started = 1;
            }
        }
        w = (uint16_t)u; /* < 10^4 */
    } else {
        w = (uint16_t)u; /* the common case runs entirely in 16 bit */
        DIGIT16(10000U);
    }
    DIGIT16(1000U);
    DIGIT16(100U);
    DIGIT16(10U);
    *p++ = (char)('0' + w);
    return (size_t)(p - dst);
}

size_t pt_fmt_int(char *dst, int32_t v)
{
    if (v < 0) {
        *dst = '-';
        return 1 + pt_fmt_uint(dst + 1, (uint32_t)(-(v + 1)) + 1u);
    }
    return pt_fmt_uint(dst, (uint32_t)v);
}

static const char HEX[] = "0123456789ABCDEF";

size_t pt_frame_wrap(char *dst, size_t cap, const char *body, size_t n)
{
    uint8_t ck;
    if (n + 7 > cap) /* '$' '*' H H CR LF NUL */
        return 0;
    ck = pt_checksum(body, n);
    dst[0] = '$';
    memcpy(dst + 1, body, n);
    dst[n + 1] = '*';
    dst[n + 2] = HEX[ck >> 4];
    dst[n + 3] = HEX[ck & 15];
    dst[n + 4] = '\r';
    dst[n + 5] = '\n';
    dst[n + 6] = 0;
    return n + 6;
}

/* tiny body builder */
typedef struct {
    char b[PT_MAX_BODY + 24];
    uint8_t n;
} body_t;

static void b_str(body_t *b, const char *s)
{
    while (*s && b->n < sizeof(b->b) - 1)
        b->b[b->n++] = *s++;
}

static void b_int(body_t *b, int32_t v)
{
    if ((size_t)b->n + 12 < sizeof(b->b))
        b->n = (uint8_t)(b->n + pt_fmt_int(b->b + b->n, v));
}

static void b_sep_int(body_t *b, int32_t v)
{
    b_str(b, ",");
    b_int(b, v);
}

static void b_uint(body_t *b, uint32_t v)
{
    if ((size_t)b->n + 12 < sizeof(b->b))
        b->n = (uint8_t)(b->n + pt_fmt_uint(b->b + b->n, v));
}

static void b_sep_uint(body_t *b, uint32_t v)
{
    b_str(b, ",");
    b_uint(b, v);
}

static void b_hex4(body_t *b, uint16_t v)
{
    if ((size_t)b->n + 4 < sizeof(b->b)) {
        b->b[b->n++] = HEX[(v >> 12) & 15];
        b->b[b->n++] = HEX[(v >> 8) & 15];
        b->b[b->n++] = HEX[(v >> 4) & 15];
        b->b[b->n++] = HEX[v & 15];
    }
}

static void telem_body(body_t *b, const pt_telem_t *t)
{
    b->n = 0;
    b_str(b, "PTTEL,");
    b_uint(b, t->t_ms);
    b_sep_int(b, t->pan);
    b_sep_int(b, t->tilt);
    b_sep_int(b, t->pan_tgt);
    b_sep_int(b, t->tilt_tgt);
    b_sep_int(b, t->pan_pwm);
    b_sep_int(b, t->tilt_pwm);
    b_sep_int(b, t->pan_ma);
    b_sep_int(b, t->tilt_ma);
    b_str(b, ",");
    b_hex4(b, t->flags);
    b_sep_int(b, t->loop);
}

size_t pt_fmt_telem(char *dst, size_t cap, const pt_telem_t *t)
{
    body_t b;
    telem_body(&b, t);
    return pt_frame_wrap(dst, cap, b.b, b.n);
}

/* ------------------------------------------------------------------ */
/* TX queue                                                           */

uint16_t pt_tx_free(const pt_t *pt)
{
    return (uint16_t)(PT_TXQ_SIZE - 1 - (uint8_t)(pt->tx_head - pt->tx_tail));
}

int pt_tx_empty(const pt_t *pt)
{
    return pt->tx_head == pt->tx_tail;
}

int pt_tx_pop(pt_t *pt, uint8_t *c)
{
    if (pt->tx_head == pt->tx_tail)
        return 0;
    *c = pt->txq[pt->tx_tail++];
    return 1;
}

static void tx_put(pt_t *pt, uint8_t c)
{
    pt->txq[pt->tx_head++] = c;
}

/* Queue a whole frame or nothing; keep `reserve` bytes free for telemetry. */
static int tx_frame(pt_t *pt, const body_t *b, uint16_t reserve)
{
    uint8_t i, ck;
    if ((uint16_t)(b->n + 6u + reserve) > pt_tx_free(pt)) {
        pt->cnt.tx_drop++;
        return 0;
    }
    ck = 0;
    tx_put(pt, '$');
    for (i = 0; i < b->n; i++) { /* checksum while copying: one pass */
        uint8_t c = (uint8_t)b->b[i];
        ck ^= c;
        tx_put(pt, c);
    }
    tx_put(pt, '*');
    tx_put(pt, (uint8_t)HEX[ck >> 4]);
    tx_put(pt, (uint8_t)HEX[ck & 15]);
    tx_put(pt, '\r');
    tx_put(pt, '\n');
    return 1;
}

#define TELEM_RESERVE 96u /* room kept for one telemetry frame */

static const char *const NAK_TEXT[] = {
    "", "CKSUM", "LONG", "TRUNC", "UNKNOWN", "ARGS", "RANGE", "FAULT"};

static void send_ack(pt_t *pt, const char *name, int32_t info)
{
    body_t b;
    b.n = 0;
    b_str(&b, "PTACK,");
    b_str(&b, name);
    b_sep_int(&b, info);
    b_sep_uint(&b, pt->now_ms);
    tx_frame(pt, &b, 0);
}

static void send_nak(pt_t *pt, const char *name, uint8_t code, uint16_t reserve)
{
    body_t b;
    b.n = 0;
    b_str(&b, "PTNAK,");
    b_str(&b, name);
    b_sep_int(&b, code);
    b_str(&b, ",");
    b_str(&b, NAK_TEXT[code]);
    b_sep_uint(&b, pt->now_ms);
    tx_frame(pt, &b, reserve);
}

/* ------------------------------------------------------------------ */
/* command parsing                                                    */

static int parse_int(const char *s, uint8_t n, int32_t *out)
{
    int32_t v = 0;
    uint8_t i = 0, neg = 0;
    if (n && s[0] == '-') {
        neg = 1;
        i = 1;
    }
    if (n - i < 1 || n - i > 6) /* 1..6 digits: |v| <= 999999 */
        return -1;
    for (; i < n; i++) {
        if (s[i] < '0' || s[i] > '9')
            return -1;
        v = v * 10 + (s[i] - '0');
    }
    *out = neg ? -v : v;
    return 0;
}

typedef struct {
    const char *name;
    uint8_t type;
    uint8_t nargs; /* fields after the name */
} cmd_def_t;

static const cmd_def_t CMDS[] = {
    {"TGT", PT_CMD_TGT, 2},  {"GAIN", PT_CMD_GAIN, 6}, {"GQ", PT_CMD_GQ, 1},
    {"STOP", PT_CMD_STOP, 0}, {"CLR", PT_CMD_CLR, 0},  {"PING", PT_CMD_PING, 0},
    {"VER", PT_CMD_VER, 0},  {"LIM", PT_CMD_LIM, 0},   {"STA", PT_CMD_STA, 0},
};

int pt_parse_cmd(const char *body, pt_cmd_t *cmd, char *name, size_t name_cap)
{
    const char *fs[8];
    uint8_t fl[8];
    uint8_t nf = 0, i;
    const char *p = body, *start = body;
    const cmd_def_t *def = 0;

    memset(cmd, 0, sizeof(*cmd));
    /* split on ',' */
    for (;; p++) {
        if (*p == ',' || *p == 0) {
            if (nf < 8) {
                fs[nf] = start;
                fl[nf] = (uint8_t)(p - start);
            }
            nf++;
            if (*p == 0)
                break;
            start = p + 1;
        }
    }
    /* sentence name for the reply: text after "PT", else "?" */
    if (name_cap) {
        size_t k = 0;
        if (fl[0] > 2 && fs[0][0] == 'P' && fs[0][1] == 'T') {
            for (i = 2; i < fl[0] && k + 1 < name_cap && k < 8; i++)
                name[k++] = fs[0][i];
        } else {
            name[k++] = '?';
        }
        name[k] = 0;
    }
    if (fl[0] <= 2 || fs[0][0] != 'P' || fs[0][1] != 'T')
        return PT_NAK_UNKNOWN;
    for (i = 0; i < sizeof(CMDS) / sizeof(CMDS[0]); i++) {
        size_t ln = strlen(CMDS[i].name);
        if (ln == (size_t)(fl[0] - 2) && memcmp(CMDS[i].name, fs[0] + 2, ln) == 0) {
            def = &CMDS[i];
            break;
        }
    }
    if (!def)
        return PT_NAK_UNKNOWN;
    if (nf != def->nargs + 1u)
        return PT_NAK_ARGS;
    cmd->type = def->type;

    i = 1;
    if (def->type == PT_CMD_GAIN || def->type == PT_CMD_GQ) {
        if (fl[1] != 1 || (fs[1][0] != 'P' && fs[1][0] != 'T'))
            return PT_NAK_ARGS;
        cmd->axis = fs[1][0] == 'P' ? PT_PAN : PT_TILT;
        i = 2;
    }
    for (; i < nf; i++) {
        uint8_t slot = (uint8_t)(i - (def->type == PT_CMD_GAIN ? 2 : 1));
        if (parse_int(fs[i], fl[i], &cmd->v[slot]) != 0)
            return PT_NAK_ARGS;
    }
    if (def->type == PT_CMD_GAIN) {
        if (cmd->v[0] < 0 || cmd->v[0] > PT_KP_MAX || cmd->v[1] < 0 || cmd->v[1] > PT_KD_MAX ||
            cmd->v[2] < 0 || cmd->v[2] > PT_KFF_MAX || cmd->v[3] < 0 || cmd->v[3] > PT_DEADBAND_MAX ||
            cmd->v[4] < PT_VMAX_MIN || cmd->v[4] > PT_VMAX_MAX)
            return PT_NAK_RANGE;
    }
    return 0;
}

/* ------------------------------------------------------------------ */
/* controller                                                         */

static void axis_set_gains(pt_axis_t *a, uint16_t kp, uint16_t kd, uint16_t kff,
                           uint8_t db, uint8_t vmax)
{
    a->kp = kp;
    a->kd = kd;
    a->kff = kff;
    a->deadband = db;
    a->vmax_dps = vmax;
    /* kp: PWM/deg x100 -> PWM/cdeg Q16 = kp * 65536 / 10000.
     * kd, kff: PWM/(deg/s) x1000 -> PWM/vq Q16; 1 vq = 1000/1024 cdeg/s,
     * so factor = 65536 / 100000 * 1000 / 1024 = 16 / 25. */
    a->kp_q = ((int32_t)kp * I32(65536) + I32(5000)) / I32(10000);
    a->kd_q = ((int32_t)kd * I32(16) + I32(12)) / I32(25);
    a->kff_q = ((int32_t)kff * I32(16) + I32(12)) / I32(25);
    /* deg/s -> vq: * 100 * 1024 / 1000 */
    a->vmax_q = ((int32_t)vmax * I32(1024) + I32(5)) / I32(10);
}

int32_t pt_counts_to_cdeg(const pt_axis_t *a, uint16_t counts)
{
    int32_t d = (int32_t)counts - a->zero_counts;
    int32_t x = d * a->scale_q16;
    /* round half away from zero so +-d map symmetrically */
    return x >= 0 ? (x + I32(32768)) >> 16 : -((-x + I32(32768)) >> 16);
}

int32_t pt_clamp_target(int32_t cdeg, uint8_t *clamped)
{
    *clamped = 0;
    if (cdeg > PT_LIMIT_CDEG) {
        *clamped = 1;
        return PT_LIMIT_CDEG;
    }
    if (cdeg < -PT_LIMIT_CDEG) {
        *clamped = 1;
        return -PT_LIMIT_CDEG;
    }
    return cdeg;
}

static void axis_init(pt_axis_t *a, int16_t zero, int16_t cpd_x100)
{
    memset(a, 0, sizeof(*a));
    a->zero_counts = zero;
    /* cdeg per count = 10000 / cpd_x100, in Q16 */
    a->scale_q16 = (I32(10000) * I32(65536)) / cpd_x100;
    axis_set_gains(a, PT_DEF_KP, PT_DEF_KD, PT_DEF_KFF, PT_DEF_DEADBAND, PT_DEF_VMAX_DPS);
}

static void axis_hold_here(pt_axis_t *a)
{
    a->target = a->meas;
    a->ref_q = a->meas * I32(1024);
    a->vr_q = 0;
}

static void axis_measure(pt_axis_t *a, uint16_t counts, uint8_t first)
{
    int32_t old;
    uint8_t i;
    a->meas = pt_counts_to_cdeg(a, counts);
    if (first)
        for (i = 0; i < 8; i++)
            a->hist[i] = a->meas;
    old = a->hist[a->hidx];
    a->hist[a->hidx] = a->meas;
    a->hidx = (uint8_t)((a->hidx + 1) & 7);
    /* 8 ms window difference (cdeg per 8 ticks -> vq is * 1024 / 8);
     * 1 count (~20 cdeg) -> ~25 deg/s resolution. A shorter window makes
     * the D term chatter on pot quantisation. */
    a->vel_q = (a->meas - old) * I32(128);
}

static int32_t clamp32(int32_t v, int32_t lo, int32_t hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

static int32_t abs32(int32_t v)
{
    return v < 0 ? -v : v;
}

/* arithmetic shift right, rounded, symmetric about zero */
static int32_t shr_round(int32_t x, uint8_t n)
{
    int32_t h = I32(1) << (n - 1);
    return x >= 0 ? (x + h) >> n : -((-x + h) >> n);
}

int32_t pt_ref_cdeg(const pt_axis_t *a)
{
    return shr_round(a->ref_q, 10);
}

int32_t pt_ref_vel_cdeg_s(const pt_axis_t *a)
{
    return (a->vr_q * I32(1000)) / I32(1024);
}

#define ACCEL_Q ((int32_t)((PT_AMAX_DPS2 * 1024L + 5000L) / 10000L)) /* vq per tick */
#define VMIN_Q I32(102)                                               /* 1 deg/s in vq */

/* Shape the reference toward the target, then PD + velocity feed-forward +
 * deadband compensation + saturation. Returns PWM. */
static int16_t axis_control(pt_axis_t *a)
{
    int32_t dist = a->target * I32(1024) - a->ref_q;
    int32_t vdes, base, e, ev, u;

    /* desired reference speed: exponential approach, capped at vmax */
    vdes = shr_round(dist, PT_REF_SHIFT);
    if (abs32(vdes) < VMIN_Q) /* finish the tail at >= 1 deg/s, landing exactly */
        vdes = clamp32(dist, -VMIN_Q, VMIN_Q);
    vdes = clamp32(vdes, -a->vmax_q, a->vmax_q);
    /* speeding up is acceleration-limited; slowing down follows vdes so
     * the reference can never overshoot the target */
    base = ((vdes > 0 && a->vr_q > 0) || (vdes < 0 && a->vr_q < 0)) ? a->vr_q : 0;
    if (abs32(vdes) <= abs32(base))
        a->vr_q = vdes;
    else
        a->vr_q = base + clamp32(vdes - base, -ACCEL_Q, ACCEL_Q);
    a->ref_q += a->vr_q;

    e = clamp32(shr_round(a->ref_q, 10) - a->meas, -15000, 15000);
    ev = clamp32(a->vr_q - a->vel_q, -32000, 32000);
    u = shr_round(a->kp_q * e, 16) + shr_round(a->kd_q * ev + a->kff_q * a->vr_q, 16);

    /* deadband compensation: add the static-friction PWM in the drive
     * direction, except when parked on target (prevents hunting) */
    if (u != 0 && (e > PT_HOLD_BAND_CDEG || e < -PT_HOLD_BAND_CDEG || a->vr_q != 0))
        u += u > 0 ? a->deadband : -(int32_t)a->deadband;
    return (int16_t)clamp32(u, -255, 255);
}

void pt_init(pt_t *pt)
{
    memset(pt, 0, sizeof(*pt));
    axis_init(&pt->ax[PT_PAN], PT_PAN_ZERO_COUNTS, PT_PAN_CPD_X100);
    axis_init(&pt->ax[PT_TILT], PT_TILT_ZERO_COUNTS, PT_TILT_CPD_X100);
    pt_framer_init(&pt->framer);
}

static uint8_t axis_inpos(const pt_axis_t *a)
{
    int32_t d = a->target - a->meas;
    return a->ref_q == a->target * I32(1024) && d <= PT_INPOS_CDEG && d >= -PT_INPOS_CDEG;
}

uint16_t pt_flags(const pt_t *pt)
{
    uint16_t f = 0;
    const pt_axis_t *p = &pt->ax[PT_PAN], *t = &pt->ax[PT_TILT];
    if (p->meas >= PT_LIMIT_CDEG - PT_LIMIT_FLAG_CDEG || p->meas <= -PT_LIMIT_CDEG + PT_LIMIT_FLAG_CDEG)
        f |= PT_F_PAN_LIMIT;
    if (t->meas >= PT_LIMIT_CDEG - PT_LIMIT_FLAG_CDEG || t->meas <= -PT_LIMIT_CDEG + PT_LIMIT_FLAG_CDEG)
        f |= PT_F_TILT_LIMIT;
    if (p->clamped)
        f |= PT_F_PAN_CLAMP;
    if (t->clamped)
        f |= PT_F_TILT_CLAMP;
    if (p->oc)
        f |= PT_F_PAN_OC;
    if (t->oc)
        f |= PT_F_TILT_OC;
    if (pt->watchdog)
        f |= PT_F_WATCHDOG;
    if (pt->stopped)
        f |= PT_F_STOPPED;
    if (axis_inpos(p))
        f |= PT_F_PAN_INPOS;
    if (axis_inpos(t))
        f |= PT_F_TILT_INPOS;
    if (pt->overrun_flag)
        f |= PT_F_OVERRUN;
    if (pt->rx_err_flag)
        f |= PT_F_RX_ERROR;
    return f;
}

void pt_get_telem(const pt_t *pt, pt_telem_t *t)
{
    t->t_ms = pt->now_ms;
    t->pan = pt->ax[PT_PAN].meas;
    t->tilt = pt->ax[PT_TILT].meas;
    t->pan_tgt = pt->ax[PT_PAN].target;
    t->tilt_tgt = pt->ax[PT_TILT].target;
    t->pan_pwm = pt->ax[PT_PAN].pwm;
    t->tilt_pwm = pt->ax[PT_TILT].pwm;
    t->pan_ma = (uint16_t)(pt->ax[PT_PAN].cur_f16 >> 4);
    t->tilt_ma = (uint16_t)(pt->ax[PT_TILT].cur_f16 >> 4);
    t->flags = pt_flags(pt);
    t->loop = pt->loop;
}

static void send_status(pt_t *pt, uint16_t reserve)
{
    body_t b;
    b.n = 0;
    b_str(&b, "PTSTA");
    b_sep_uint(&b, pt->now_ms);
    b_sep_int(&b, pt->cnt.rx_ok);
    b_sep_int(&b, pt->cnt.rx_cksum);
    b_sep_int(&b, pt->cnt.rx_trunc);
    b_sep_int(&b, pt->cnt.rx_long);
    b_sep_int(&b, pt->cnt.rx_nak);
    b_sep_int(&b, pt->cnt.rx_junk);
    b_sep_int(&b, pt->cnt.overruns);
    b_sep_int(&b, pt->cnt.tx_drop);
    b_sep_int(&b, pt->busy_max_us);
    if (tx_frame(pt, &b, reserve))
        pt->busy_max_us = 0; /* max over one status period */
}

void pt_note_busy(pt_t *pt, uint16_t us)
{
    if (us > pt->busy_max_us)
        pt->busy_max_us = us;
}

void pt_step(pt_t *pt, uint32_t now_ms, uint32_t missed, const pt_inputs_t *in, pt_drive_t out[2])
{
    uint8_t i, first = !pt->initialized;

    pt->now_ms = now_ms;
    pt->loop++;
    if (missed) {
        pt->cnt.overruns = (uint16_t)(pt->cnt.overruns + missed);
        pt->overrun_flag = 1;
    }
    for (i = 0; i < 2; i++) {
        pt_axis_t *a = &pt->ax[i];
        axis_measure(a, in->pot[i], first);
        if (first)
            axis_hold_here(a);
        if (in->cur_valid & (1u << i)) {
            int32_t ma = ((int32_t)in->cur[i] * PT_MA_PER_COUNT_Q16 + I32(32768)) >> 16;
            a->cur_f16 += (ma * 16 - a->cur_f16) >> 2; /* ~8 ms IIR at 500 Hz per channel */
        }
        if ((a->cur_f16 >> 4) > PT_OC_MA) {
            if (a->oc_ms < PT_OC_MS && ++a->oc_ms >= PT_OC_MS)
                a->oc = 1;
        } else {
            a->oc_ms = 0;
        }
    }
    if (first) {
        pt->initialized = 1;
        pt->last_cmd_ms = now_ms; /* watchdog counts from boot */
    }
    if (!pt->watchdog && (uint32_t)(now_ms - pt->last_cmd_ms) >= PT_WATCHDOG_MS) {
        /* link lost: stop where the reference is now and hold there */
        pt->watchdog = 1;
        for (i = 0; i < 2; i++)
            pt->ax[i].target = pt_ref_cdeg(&pt->ax[i]);
    }
    for (i = 0; i < 2; i++) {
        pt_axis_t *a = &pt->ax[i];
        if (a->oc || pt->stopped) {
            a->pwm = 0;
            a->brake = 1;
        } else {
            a->pwm = axis_control(a);
            a->brake = 0;
        }
        out[i].pwm = a->pwm;
        out[i].brake = a->brake;
    }
    if (first) {
        pt->next_tel_ms = now_ms;
        pt->next_sta_ms = now_ms + PT_STATUS_PHASE_MS;
    }
    /* schedule by comparison, not now_ms % N: a 32-bit divide is ~40 us on AVR */
    if ((int32_t)(now_ms - pt->next_tel_ms) >= 0) {
        pt->next_tel_ms += PT_TELEM_PERIOD_MS;
        if ((int32_t)(now_ms - pt->next_tel_ms) >= 0) /* after a long stall: no burst */
            pt->next_tel_ms = now_ms + PT_TELEM_PERIOD_MS;
        pt_telem_t t;
        body_t b;
        pt_get_telem(pt, &t);
        telem_body(&b, &t);
        if (tx_frame(pt, &b, 0)) {
            pt->overrun_flag = 0;
            pt->rx_err_flag = 0;
        }
    }
    if ((int32_t)(now_ms - pt->next_sta_ms) >= 0) {
        pt->next_sta_ms += PT_STATUS_PERIOD_MS;
        if ((int32_t)(now_ms - pt->next_sta_ms) >= 0)
            pt->next_sta_ms = now_ms + PT_STATUS_PERIOD_MS;
        send_status(pt, TELEM_RESERVE);
    }
}

/* ------------------------------------------------------------------ */
/* command handling                                                   */

static void handle_frame(pt_t *pt, const char *body)
{
    pt_cmd_t c;
    char name[10];
    body_t b;
    uint8_t i, mask = 0;
    int rc = pt_parse_cmd(body, &c, name, sizeof(name));

    if (rc == 0 && c.type == PT_CMD_TGT && (pt->ax[0].oc || pt->ax[1].oc))
        rc = PT_NAK_FAULT;
    if (rc) {
        pt->cnt.rx_nak++;
        pt->rx_err_flag = 1;
        send_nak(pt, name, (uint8_t)rc, 0);
        return;
    }
    pt->cnt.rx_ok++;
    pt->last_cmd_ms = pt->now_ms;
    pt->watchdog = 0;

    switch (c.type) {
    case PT_CMD_TGT:
        for (i = 0; i < 2; i++) {
            pt_axis_t *a = &pt->ax[i];
            a->target = pt_clamp_target(c.v[i], &a->clamped);
            if (a->clamped)
                mask |= (uint8_t)(1u << i);
            if (pt->stopped) { /* resume from where the brake left the head */
                a->ref_q = a->meas * I32(1024);
                a->vr_q = 0;
            }
        }
        pt->stopped = 0;
        send_ack(pt, name, mask);
        break;
    case PT_CMD_GAIN:
        axis_set_gains(&pt->ax[c.axis], (uint16_t)c.v[0], (uint16_t)c.v[1], (uint16_t)c.v[2],
                       (uint8_t)c.v[3], (uint8_t)c.v[4]);
        send_ack(pt, name, 0);
        break;
    case PT_CMD_GQ: {
        const pt_axis_t *a = &pt->ax[c.axis];
        b.n = 0;
        b_str(&b, c.axis == PT_PAN ? "PTGAIN,P" : "PTGAIN,T");
        b_sep_int(&b, a->kp);
        b_sep_int(&b, a->kd);
        b_sep_int(&b, a->kff);
        b_sep_int(&b, a->deadband);
        b_sep_int(&b, a->vmax_dps);
        tx_frame(pt, &b, 0);
        break;
    }
    case PT_CMD_STOP:
        pt->stopped = 1;
        for (i = 0; i < 2; i++)
            axis_hold_here(&pt->ax[i]);
        send_ack(pt, name, 0);
        break;
    case PT_CMD_CLR:
        for (i = 0; i < 2; i++) {
            pt_axis_t *a = &pt->ax[i];
            if (a->oc) {
                mask |= (uint8_t)(1u << i);
                a->oc = 0;
                a->oc_ms = 0;
                axis_hold_here(a);
            }
        }
        send_ack(pt, name, mask);
        break;
    case PT_CMD_PING:
        send_ack(pt, name, 0);
        break;
    case PT_CMD_VER:
        b.n = 0;
        b_str(&b, "PTVER," PT_FW_VERSION);
        b_sep_int(&b, PT_PROTO_VERSION);
        b_sep_int(&b, PT_LOOP_HZ);
        b_sep_int(&b, 1000 / PT_TELEM_PERIOD_MS);
        tx_frame(pt, &b, 0);
        break;
    case PT_CMD_LIM:
        b.n = 0;
        b_str(&b, "PTLIM");
        b_sep_int(&b, -PT_LIMIT_CDEG);
        b_sep_int(&b, PT_LIMIT_CDEG);
        b_sep_int(&b, -PT_LIMIT_CDEG);
        b_sep_int(&b, PT_LIMIT_CDEG);
        b_sep_int(&b, pt->ax[PT_PAN].vmax_dps);
        b_sep_int(&b, pt->ax[PT_TILT].vmax_dps);
        b_sep_int(&b, PT_OC_MA);
        b_sep_int(&b, PT_WATCHDOG_MS);
        tx_frame(pt, &b, 0);
        break;
    default: /* PT_CMD_STA */
        send_status(pt, 0);
        break;
    }
}

void pt_rx_byte(pt_t *pt, uint8_t c)
{
    pt_ev_t ev = pt_framer_feed(&pt->framer, c);
    switch (ev) {
    case PT_EV_FRAME:
        handle_frame(pt, pt->framer.buf);
        break;
    case PT_EV_CKSUM:
        pt->cnt.rx_cksum++;
        pt->rx_err_flag = 1;
        send_nak(pt, "?", PT_NAK_CKSUM, TELEM_RESERVE);
        break;
    case PT_EV_TRUNC:
        pt->cnt.rx_trunc++;
        pt->rx_err_flag = 1;
        send_nak(pt, "?", PT_NAK_TRUNC, TELEM_RESERVE);
        break;
    case PT_EV_LONG:
        pt->cnt.rx_long++;
        pt->rx_err_flag = 1;
        send_nak(pt, "?", PT_NAK_LONG, TELEM_RESERVE);
        break;
    case PT_EV_JUNK:
        pt->cnt.rx_junk++;
        break;
    default:
        break;
    }
}

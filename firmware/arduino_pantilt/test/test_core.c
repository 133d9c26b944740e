/* Host unit tests for the pan-tilt core. Every expectation is either
 * hand-computed (noted next to it) or taken from the shared vector file
 * that the Python codec tests use too.
 * Usage: test_core PATH/test_vectors.txt   (prints "core: N passed, M failed") */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "closed_loop.h"
#include "motor_model.h"
#include "pantilt_core.h"

static int g_pass, g_fail;
static const char *g_test = "";

#define CHECK(cond)                                                                                \
    do {                                                                                           \
        if (cond) {                                                                                \
            g_pass++;                                                                              \
        } else {                                                                                   \
            g_fail++;                                                                              \
            fprintf(stderr, "FAIL [%s] %s:%d: %s\n", g_test, __FILE__, __LINE__, #cond);          \
        }                                                                                          \
    } while (0)
#define CHECK_EQ(a, b)                                                                             \
    do {                                                                                           \
        long long a_ = (long long)(a), b_ = (long long)(b);                                        \
        if (a_ == b_) {                                                                            \
            g_pass++;                                                                              \
        } else {                                                                                   \
            g_fail++;                                                                              \
            fprintf(stderr, "FAIL [%s] %s:%d: %s == %s (%lld vs %lld)\n", g_test, __FILE__,       \
                    __LINE__, #a, #b, a_, b_);                                                     \
        }                                                                                          \
    } while (0)
#define CHECK_STR(a, b)                                                                            \
    do {                                                                                           \
        const char *a_ = (a), *b_ = (b);                                                           \
        if (strcmp(a_, b_) == 0) {                                                                 \
            g_pass++;                                                                              \
        } else {                                                                                   \
            g_fail++;                                                                              \
            fprintf(stderr, "FAIL [%s] %s:%d:\n  got  '%s'\n  want '%s'\n", g_test, __FILE__,     \
                    __LINE__, a_, b_);                                                             \
        }                                                                                          \
    } while (0)

/* ---------------------------------------------------------------- helpers */

/* flags (field 11) and loop (field 12) of the first $PTTEL frame in buf */
static int tel_fields(const char *buf, unsigned *flags, unsigned *loop)
{
    const char *p = strstr(buf, "$PTTEL,");
    int commas = 0;
    if (!p)
        return 0;
    while (*p && commas < 10)
        if (*p++ == ',')
            commas++;
    return sscanf(p, "%4x,%u", flags, loop) == 2;
}

static pt_t pt; /* one instance, re-initialised per test */

static void feed(pt_t *p, const char *s, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        pt_rx_byte(p, (uint8_t)s[i]);
}

static void send_body(pt_t *p, const char *body)
{
    char fr[128];
    size_t n = pt_frame_wrap(fr, sizeof(fr), body, strlen(body));
    feed(p, fr, n);
}

/* drain the TX queue into buf (NUL-terminated), returns length */
static size_t drain(pt_t *p, char *buf, size_t cap)
{
    size_t n = 0;
    uint8_t c;
    while (pt_tx_pop(p, &c))
        if (n + 1 < cap)
            buf[n++] = (char)c;
    buf[n] = 0;
    return n;
}

static size_t count_sub(const char *hay, const char *needle)
{
    size_t n = 0;
    const char *p = hay;
    while ((p = strstr(p, needle)) != NULL) {
        n++;
        p++;
    }
    return n;
}

static void step_at(pt_t *p, uint32_t t, uint16_t pan_c, uint16_t tilt_c, pt_drive_t out[2])
{
    pt_inputs_t in;
    in.pot[0] = pan_c;
    in.pot[1] = tilt_c;
    in.cur[0] = in.cur[1] = 0;
    in.cur_valid = 3;
    pt_step(p, t, 0, &in, out);
}

/* ------------------------------------------------------------ vector file */

static size_t unescape(const char *s, size_t n, char *out, size_t cap)
{
    size_t i, o = 0;
    for (i = 0; i < n && o + 1 < cap; i++) {
        if (s[i] == '\\' && i + 1 < n) {
            char e = s[++i];
            if (e == 'r')
                out[o++] = '\r';
            else if (e == 'n')
                out[o++] = '\n';
            else if (e == 'x' && i + 2 < n) {
                char h[3] = {s[i + 1], s[i + 2], 0};
                out[o++] = (char)strtol(h, NULL, 16);
                i += 2;
            } else
                out[o++] = e; /* \\ and \| */
        } else {
            out[o++] = s[i];
        }
    }
    out[o] = 0;
    return o;
}

/* split a vector line on unescaped '|' */
static int split_line(char *line, char **f, size_t *fl, int maxf)
{
    int nf = 0;
    char *p = line, *start = line;
    for (;; p++) {
        if (*p == '\\' && p[1]) {
            p++;
            continue;
        }
        if (*p == '|' || *p == 0 || *p == '\n') {
            if (nf < maxf) {
                f[nf] = start;
                fl[nf] = (size_t)(p - start);
                nf++;
            }
            if (*p != '|')
                break;
            start = p + 1;
        }
    }
    return nf;
}

static long kv(const char *fields, const char *key)
{
    char k[40];
    const char *p;
    snprintf(k, sizeof(k), " %s=", key);
    p = strstr(fields, k);
    if (!p) {
        fprintf(stderr, "vector: missing key %s in '%s'\n", key, fields);
        return -999999;
    }
    return strtol(p + strlen(k), NULL, 0);
}

/* Frame a byte stream and parse each complete frame; returns the number of frames, rc of the last parse. */
static int frame_and_parse(const char *stream, size_t n, pt_cmd_t *c, char *name, size_t name_cap, int *rc)
{
    pt_framer_t f;
    size_t i;
    int frames = 0;
    pt_framer_init(&f);
    for (i = 0; i < n; i++)
        if (pt_framer_feed(&f, (uint8_t)stream[i]) == PT_EV_FRAME) {
            frames++;
            *rc = pt_parse_cmd(f.buf, c, name, name_cap);
        }
    return frames;
}

static void vec_cmd(const char *stream, size_t n, const char *expect)
{
    pt_cmd_t c;
    char name[10], got[128];
    int rc = -1;
    CHECK_EQ(frame_and_parse(stream, n, &c, name, sizeof(name), &rc), 1);
    CHECK_EQ(rc, 0);
    if (rc != 0)
        return;
    switch (c.type) {
    case PT_CMD_TGT:
        snprintf(got, sizeof(got), "TGT %ld %ld", (long)c.v[0], (long)c.v[1]);
        break;
    case PT_CMD_GAIN:
        snprintf(got, sizeof(got), "GAIN %c %ld %ld %ld %ld %ld", c.axis ? 'T' : 'P', (long)c.v[0],
                 (long)c.v[1], (long)c.v[2], (long)c.v[3], (long)c.v[4]);
        break;
    case PT_CMD_GQ:
        snprintf(got, sizeof(got), "GQ %c", c.axis ? 'T' : 'P');
        break;
    default:
        snprintf(got, sizeof(got), "%s", name);
    }
    CHECK_STR(got, expect);
}

static void vec_cmdnak(const char *stream, size_t n, const char *expect)
{
    pt_cmd_t c;
    char name[10];
    int rc = 0;
    CHECK_EQ(frame_and_parse(stream, n, &c, name, sizeof(name), &rc), 1);
    CHECK_EQ(rc, atoi(expect));
}

static void vec_tel(const char *stream, const char *expect)
{
    pt_telem_t t;
    char fields[1100], out[128];
    snprintf(fields, sizeof(fields), " %s", expect);
    t.t_ms = (uint32_t)strtoul(strstr(fields, " t_ms=") + 6, NULL, 10);
    t.pan = (int32_t)kv(fields, "pan");
    t.tilt = (int32_t)kv(fields, "tilt");
    t.pan_tgt = (int32_t)kv(fields, "pan_tgt");
    t.tilt_tgt = (int32_t)kv(fields, "tilt_tgt");
    t.pan_pwm = (int16_t)kv(fields, "pan_pwm");
    t.tilt_pwm = (int16_t)kv(fields, "tilt_pwm");
    t.pan_ma = (uint16_t)kv(fields, "pan_ma");
    t.tilt_ma = (uint16_t)kv(fields, "tilt_ma");
    t.flags = (uint16_t)strtol(strstr(fields, " flags=") + 7, NULL, 16);
    t.loop = (uint16_t)kv(fields, "loop");
    CHECK(pt_fmt_telem(out, sizeof(out), &t) > 0);
    CHECK_STR(out, stream);
}

static void vec_xchg(const char *req, size_t n, const char *expect)
{
    char out[1024];
    pt_init(&pt);
    pt.now_ms = 1234;
    feed(&pt, req, n);
    drain(&pt, out, sizeof(out));
    CHECK_STR(out, expect);
}

static void vec_bad(const char *stream, size_t n, const char *expect)
{
    pt_framer_t f;
    int cnt[6] = {0};
    char fields[1100];
    size_t i;
    pt_framer_init(&f);
    for (i = 0; i < n; i++)
        cnt[pt_framer_feed(&f, (uint8_t)stream[i])]++;
    snprintf(fields, sizeof(fields), " %s", expect);
    CHECK_EQ(cnt[PT_EV_FRAME], kv(fields, "frames"));
    CHECK_EQ(cnt[PT_EV_CKSUM], kv(fields, "cksum"));
    CHECK_EQ(cnt[PT_EV_TRUNC], kv(fields, "trunc"));
    CHECK_EQ(cnt[PT_EV_LONG], kv(fields, "long"));
    CHECK_EQ(cnt[PT_EV_JUNK], kv(fields, "junk"));
}

static void test_vectors(const char *path)
{
    FILE *fp = fopen(path, "r");
    char line[2048];
    int kinds[5] = {0};
    g_test = "vectors";
    CHECK(fp != NULL);
    if (!fp)
        return;
    while (fgets(line, sizeof(line), fp)) {
        char *f[4];
        size_t fl[4];
        char stream[1024], exp[1024];
        size_t sn;
        int nf;
        if (line[0] == '#' || line[0] == '\n' || line[0] == 0)
            continue;
        nf = split_line(line, f, fl, 4);
        CHECK(nf >= 3);
        if (nf < 3)
            continue;
        sn = unescape(f[1], fl[1], stream, sizeof(stream));
        if (!strncmp(f[0], "CMD|", 4)) {
            unescape(f[2], fl[2], exp, sizeof(exp));
            vec_cmd(stream, sn, exp);
            kinds[0]++;
        } else if (!strncmp(f[0], "CMDNAK|", 7)) {
            unescape(f[2], fl[2], exp, sizeof(exp));
            vec_cmdnak(stream, sn, exp);
            kinds[1]++;
        } else if (!strncmp(f[0], "TEL|", 4)) {
            unescape(f[2], fl[2], exp, sizeof(exp));
            vec_tel(stream, exp);
            kinds[2]++;
        } else if (!strncmp(f[0], "XCHG|", 5)) {
            unescape(f[2], fl[2], exp, sizeof(exp));
            vec_xchg(stream, sn, exp);
            kinds[3]++;
        } else if (!strncmp(f[0], "BAD|", 4)) {
            unescape(f[2], fl[2], exp, sizeof(exp));
            vec_bad(stream, sn, exp);
            kinds[4]++;
        } else {
            fprintf(stderr, "vector: unknown kind in: %s", line);
            CHECK(0);
        }
    }
    fclose(fp);
    /* the file must exercise every kind */
    CHECK(kinds[0] >= 10 && kinds[1] >= 5 && kinds[2] >= 3 && kinds[3] >= 10 && kinds[4] >= 10);
}

/* ------------------------------------------------------------------ tests */

static void test_checksum(void)
{
    const char *gga = "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,";
    g_test = "checksum";
    /* 'P'^'T'^'P'^'I'^'N'^'G' = 0x50^0x54^0x50^0x49^0x4E^0x47 = 0x14 */
    CHECK_EQ(pt_checksum("PTPING", 6), 0x14);
    CHECK_EQ(pt_checksum("", 0), 0);
    /* the classic NMEA example sentence ends in *47 */
    CHECK_EQ(pt_checksum(gga, strlen(gga)), 0x47);
}

static void test_fmt_int(void)
{
    const long vals[] = {0, 7, -1, 9, 10, -10, 99, 100, 9999, 10000, 65535, 65536, -65536, 99999,
                         100000, 123456, 4000000, 2147483647L, -2147483647L - 1};
    char a[16], b[16];
    size_t i, n;
    g_test = "fmt_int";
    for (i = 0; i < sizeof(vals) / sizeof(vals[0]); i++) {
        n = pt_fmt_int(a, (int32_t)vals[i]);
        a[n] = 0;
        snprintf(b, sizeof(b), "%ld", vals[i]);
        CHECK_STR(a, b);
    }
}

static void test_counts_to_cdeg(void)
{
    g_test = "counts_to_cdeg";
    pt_init(&pt);
    /* pan: 512 + 5.00 counts/deg */
    CHECK_EQ(pt_counts_to_cdeg(&pt.ax[PT_PAN], 512), 0);
    CHECK_EQ(pt_counts_to_cdeg(&pt.ax[PT_PAN], 612), 2000);  /* +100 counts = +20 deg */
    CHECK_EQ(pt_counts_to_cdeg(&pt.ax[PT_PAN], 513), 20);    /* 1 count = 0.2 deg */
    CHECK_EQ(pt_counts_to_cdeg(&pt.ax[PT_PAN], 62), -9000);  /* -450 counts */
    /* tilt: 530 - 4.80 counts/deg (reversed pot) */
    CHECK_EQ(pt_counts_to_cdeg(&pt.ax[PT_TILT], 578), -1000); /* +48 counts = -10 deg */
    CHECK_EQ(pt_counts_to_cdeg(&pt.ax[PT_TILT], 482), 1000);
    CHECK_EQ(pt_counts_to_cdeg(&pt.ax[PT_TILT], 531), -21); /* -1/4.8 deg = -20.83 cdeg */
}

static void test_clamp(void)
{
    pt_drive_t out[2];
    char buf[512];
    uint8_t cl;
    g_test = "clamp";
    CHECK_EQ(pt_clamp_target(9000, &cl), 9000);
    CHECK_EQ(cl, 0);
    CHECK_EQ(pt_clamp_target(9001, &cl), 9000);
    CHECK_EQ(cl, 1);
    CHECK_EQ(pt_clamp_target(-12000, &cl), -9000);
    CHECK_EQ(cl, 1);
    CHECK_EQ(pt_clamp_target(-9000, &cl), -9000);
    CHECK_EQ(cl, 0);

    pt_init(&pt);
    step_at(&pt, 1, 512, 530, out);
    send_body(&pt, "PTTGT,12000,-9500");
    CHECK_EQ(pt.ax[PT_PAN].target, 9000);
    CHECK_EQ(pt.ax[PT_TILT].target, -9000);
    CHECK((pt_flags(&pt) & (PT_F_PAN_CLAMP | PT_F_TILT_CLAMP)) == (PT_F_PAN_CLAMP | PT_F_TILT_CLAMP));
    drain(&pt, buf, sizeof(buf));
    CHECK(strstr(buf, "$PTACK,TGT,3,1*") != NULL); /* info = clamp mask 0b11 */
    send_body(&pt, "PTTGT,100,-9500");
    CHECK((pt_flags(&pt) & (PT_F_PAN_CLAMP | PT_F_TILT_CLAMP)) == PT_F_TILT_CLAMP);
    send_body(&pt, "PTTGT,100,200");
    CHECK((pt_flags(&pt) & (PT_F_PAN_CLAMP | PT_F_TILT_CLAMP)) == 0);
    /* a clamped frame is still a valid command */
    CHECK_EQ(pt.cnt.rx_ok, 3);
}

/* A step with ref == target and a pot offset: pure P (+ deadband) */
static void test_pd_proportional(void)
{
    pt_drive_t out[2];
    g_test = "pd_p";
    pt_init(&pt);
    send_body(&pt, "PTGAIN,P,5000,0,0,0,180"); /* kp = 50 PWM/deg */
    step_at(&pt, 1, 512, 530, out);          /* first step: hold at 0 */
    CHECK_EQ(out[0].pwm, 0);
    CHECK_EQ(out[0].brake, 0);
    step_at(&pt, 2, 522, 530, out); /* +10 counts = +2.00 deg: e = -200 cdeg */
    CHECK_EQ(out[0].pwm, -100);     /* 50 PWM/deg * -2 deg */
    step_at(&pt, 3, 502, 530, out); /* -2.00 deg */
    CHECK_EQ(out[0].pwm, 100);

    send_body(&pt, "PTGAIN,P,5000,0,0,20,180"); /* deadband 20 */
    step_at(&pt, 4, 522, 530, out);
    CHECK_EQ(out[0].pwm, -120); /* -100 - 20 */
    step_at(&pt, 5, 513, 530, out); /* e = -20 cdeg: -10 PWM, outside hold band */
    CHECK_EQ(out[0].pwm, -30);
    step_at(&pt, 6, 512, 530, out); /* on target: no deadband kick */
    CHECK_EQ(out[0].pwm, 0);

    send_body(&pt, "PTGAIN,P,20000,0,0,0,180"); /* 200 PWM/deg * 2 deg = 400 -> saturate */
    step_at(&pt, 7, 522, 530, out);
    CHECK_EQ(out[0].pwm, -255);
    step_at(&pt, 8, 502, 530, out);
    CHECK_EQ(out[0].pwm, 255);
}

/* D acts on the measured velocity (8 ms window) */
static void test_pd_derivative(void)
{
    pt_drive_t out[2];
    uint32_t t;
    g_test = "pd_d";
    pt_init(&pt);
    send_body(&pt, "PTGAIN,P,0,1000,0,0,180"); /* kd = 1 PWM per deg/s */
    for (t = 1; t <= 10; t++)
        step_at(&pt, t, 512, 530, out);
    CHECK_EQ(out[0].pwm, 0);
    /* +1 count (0.2 deg) within the 8 ms window = 25 deg/s -> -25 PWM */
    for (t = 11; t <= 18; t++) {
        step_at(&pt, t, 513, 530, out);
        CHECK_EQ(out[0].pwm, -25);
    }
    step_at(&pt, 19, 513, 530, out); /* window no longer spans the move */
    CHECK_EQ(out[0].pwm, 0);
}

/* velocity feed-forward on the first reference step: a = 2000 deg/s^2 */
static void test_pd_feedforward(void)
{
    pt_drive_t out[2];
    g_test = "pd_ff";
    pt_init(&pt);
    send_body(&pt, "PTGAIN,P,0,0,10000,0,180"); /* kff = 10 PWM per deg/s */
    step_at(&pt, 1, 512, 530, out);
    send_body(&pt, "PTTGT,3000,0");
    step_at(&pt, 2, 512, 530, out);
    /* first tick: vr = 205 vq = 205 * 1000/1024 = 200.2 cdeg/s = 2.0 deg/s -> 20 PWM */
    CHECK_EQ(pt_ref_vel_cdeg_s(&pt.ax[0]), 200);
    CHECK_EQ(out[0].pwm, 20);
    step_at(&pt, 3, 512, 530, out); /* 4.0 deg/s */
    CHECK_EQ(out[0].pwm, 40);
}

static void test_velocity_limit(void)
{
    pt_drive_t out[2];
    uint32_t t, t_reach = 0, t_2pct = 0;
    int32_t prev = 0, vmax_seen = 0;
    int mono = 1, over = 0;
    g_test = "velocity_limit";
    pt_init(&pt);
    send_body(&pt, "PTGAIN,P,0,0,0,0,100"); /* vmax 100 deg/s, no motion needed */
    step_at(&pt, 1, 512, 530, out);
    send_body(&pt, "PTTGT,3000,0");
    for (t = 2; t < 1000; t++) {
        int32_t r, v;
        if (t % 100 == 0)
            send_body(&pt, "PTPING");
        step_at(&pt, t, 512, 530, out);
        r = pt_ref_cdeg(&pt.ax[0]);
        v = pt_ref_vel_cdeg_s(&pt.ax[0]);
        if (v > vmax_seen)
            vmax_seen = v;
        if (r < prev)
            mono = 0;
        if (r > 3000)
            over = 1;
        if (!t_2pct && r >= 3000 - 60)
            t_2pct = t;
        if (!t_reach && pt.ax[0].ref_q == 3000 * 1024)
            t_reach = t;
        prev = r;
    }
    /* 100 deg/s = 10000 cdeg/s (vmax_q = 10240 vq -> 10000 cdeg/s) */
    CHECK_EQ(vmax_seen, 10000);
    CHECK(mono);
    CHECK(!over);
    /* hand estimate: 50 ms ramp (2.5 deg) + 243 ms cruise + 32 ms*ln(3.2/0.6) tail
     * = ~350 ms to 2 %; exact arrival after the 1 deg/s tail: ~460 ms */
    CHECK(t_2pct >= 330 && t_2pct <= 380);
    CHECK(t_reach >= 420 && t_reach <= 520);
    CHECK((pt_flags(&pt) & PT_F_PAN_INPOS) == 0); /* pot still at 0 deg */
}

static void test_watchdog(void)
{
    pt_drive_t out[2];
    uint32_t t;
    char buf[4096];
    g_test = "watchdog";
    pt_init(&pt);
    for (t = 1; t <= 500; t++) {
        step_at(&pt, t, 512, 530, out);
        CHECK((pt_flags(&pt) & PT_F_WATCHDOG) == 0);
    }
    step_at(&pt, 501, 512, 530, out); /* 500 ms after the first step (t=1) */
    CHECK(pt_flags(&pt) & PT_F_WATCHDOG);

    step_at(&pt, 1000, 512, 530, out);
    send_body(&pt, "PTPING"); /* valid command at t = 1000 clears it */
    CHECK((pt_flags(&pt) & PT_F_WATCHDOG) == 0);
    for (t = 1001; t <= 1499; t++)
        step_at(&pt, t, 512, 530, out);
    CHECK((pt_flags(&pt) & PT_F_WATCHDOG) == 0);
    step_at(&pt, 1500, 512, 530, out);
    CHECK(pt_flags(&pt) & PT_F_WATCHDOG);

    /* bad frames do not feed the watchdog */
    step_at(&pt, 2000, 512, 530, out);
    send_body(&pt, "PTPING");
    feed(&pt, "$PTPING*00\r\n", 12);
    send_body(&pt, "PTNOPE");
    for (t = 2001; t <= 2500; t++)
        step_at(&pt, t, 512, 530, out);
    CHECK(pt_flags(&pt) & PT_F_WATCHDOG);

    /* while moving, the watchdog freezes the reference where it is */
    step_at(&pt, 3000, 512, 530, out);
    send_body(&pt, "PTTGT,6000,0");
    for (t = 3001; t <= 3499; t++)
        step_at(&pt, t, 512, 530, out);
    CHECK_EQ(pt.ax[0].target, 6000);
    step_at(&pt, 3500, 512, 530, out);
    CHECK(pt_flags(&pt) & PT_F_WATCHDOG);
    CHECK(pt.ax[0].target < 6000 && pt.ax[0].target > 1000);
    CHECK_EQ(pt.ax[0].target, pt_ref_cdeg(&pt.ax[0]));
    /* telemetry carries the flag (bit 6 = 0x0040) */
    drain(&pt, buf, sizeof(buf));
    for (t = 3501; t <= 3520; t++)
        step_at(&pt, t, 512, 530, out);
    drain(&pt, buf, sizeof(buf));
    {
        unsigned flags = 0, loop = 0;
        CHECK(tel_fields(buf, &flags, &loop));
        CHECK(flags & 0x0040);
    }
}

static void test_overcurrent(void)
{
    pt_drive_t out[2];
    pt_inputs_t in;
    uint32_t t, t_trip = 0;
    char buf[4096];
    g_test = "overcurrent";
    pt_init(&pt);
    in.pot[0] = 512;
    in.pot[1] = 530;
    in.cur_valid = 3;
    in.cur[1] = 0;
    /* 400 counts * 2.962 mA = 1185 mA > 1000 mA; a 50 ms burst must not trip */
    for (t = 1; t <= 400; t++) {
        in.cur[0] = (t >= 100 && t < 150) ? 400 : 0;
        if (t >= 200)
            in.cur[0] = 400;
        pt_step(&pt, t, 0, &in, out);
        if (t % 100 == 0)
            send_body(&pt, "PTPING");
        if (!t_trip && (pt_flags(&pt) & PT_F_PAN_OC))
            t_trip = t;
    }
    /* filter: 1185 * (1 - 0.75^n) > 1000 after n = 7 samples, then 100 ms */
    CHECK(t_trip >= 200 + 100 && t_trip <= 200 + 110);
    CHECK_EQ(out[0].brake, 1);
    CHECK_EQ(out[0].pwm, 0);
    CHECK_EQ(out[1].brake, 0); /* tilt unaffected */
    drain(&pt, buf, sizeof(buf));
    send_body(&pt, "PTTGT,100,0");
    drain(&pt, buf, sizeof(buf));
    CHECK(strstr(buf, "$PTNAK,TGT,7,FAULT,") != NULL);
    in.cur[0] = 0;
    for (t = 401; t <= 460; t++) /* IIR decays: 1185 mA * 0.75^60 ~ 0 */
        pt_step(&pt, t, 0, &in, out);
    send_body(&pt, "PTCLR");
    drain(&pt, buf, sizeof(buf));
    CHECK(strstr(buf, "$PTACK,CLR,1,") != NULL); /* mask: pan cleared */
    pt_step(&pt, 421, 0, &in, out);
    CHECK_EQ(out[0].brake, 0);
    CHECK((pt_flags(&pt) & PT_F_PAN_OC) == 0);
    CHECK_EQ(pt.ax[0].cur_f16 >> 4, 0);
}

static void test_stop(void)
{
    pt_drive_t out[2];
    g_test = "stop";
    pt_init(&pt);
    step_at(&pt, 1, 512, 530, out);
    send_body(&pt, "PTTGT,3000,1000");
    step_at(&pt, 2, 512, 530, out);
    CHECK(out[0].pwm > 0 && out[0].brake == 0);
    send_body(&pt, "PTSTOP");
    step_at(&pt, 3, 517, 530, out); /* head has moved 1 deg meanwhile */
    CHECK_EQ(out[0].brake, 1);
    CHECK_EQ(out[1].brake, 1);
    CHECK(pt_flags(&pt) & PT_F_STOPPED);
    send_body(&pt, "PTTGT,-1000,0");
    CHECK((pt_flags(&pt) & PT_F_STOPPED) == 0);
    CHECK_EQ(pt_ref_cdeg(&pt.ax[0]), 100); /* resumes from where it stopped */
    step_at(&pt, 4, 517, 530, out);
    CHECK(out[0].pwm < 0 && out[0].brake == 0);
}

static void test_schedule_and_counters(void)
{
    pt_drive_t out[2];
    pt_inputs_t in;
    static char buf[1 << 16];
    size_t n = 0;
    uint32_t t;
    g_test = "schedule";
    pt_init(&pt);
    memset(&in, 0, sizeof(in));
    in.pot[0] = 512;
    in.pot[1] = 530;
    for (t = 1; t <= 1000; t++) {
        pt_step(&pt, t, 0, &in, out);
        n += drain(&pt, buf + n, sizeof(buf) - n);
    }
    CHECK_EQ(count_sub(buf, "$PTTEL,"), 50);  /* 50 Hz */
    CHECK_EQ(count_sub(buf, "$PTSTA,"), 5);   /* 5 Hz */
    CHECK(strstr(buf, "$PTTEL,1,") == buf);  /* first step reports at once */
    CHECK(strstr(buf, "$PTTEL,21,") != NULL);
    CHECK(strstr(buf, "$PTSTA,11,") != NULL);
    CHECK_EQ(pt.loop, 1000);
    /* an overrun is counted and flagged once in the next telemetry */
    drain(&pt, buf, sizeof(buf));
    pt_step(&pt, 1003, 2, &in, out); /* telemetry was due at 1001: sent now */
    CHECK_EQ(pt.cnt.overruns, 2);
    drain(&pt, buf, sizeof(buf));
    CHECK(strstr(buf, "$PTTEL,1003,") == buf);
    {
        unsigned flags = 0, loop = 0;
        CHECK(tel_fields(buf, &flags, &loop));
        CHECK(flags & PT_F_OVERRUN);
        CHECK_EQ(loop, 1001); /* steps executed, not ticks */
    }
    CHECK((pt_flags(&pt) & PT_F_OVERRUN) == 0); /* cleared once reported */
    pt_step(&pt, 1004, 0, &in, out);
    drain(&pt, buf, sizeof(buf));
    CHECK_EQ(buf[0], 0); /* next telemetry at 1021, not a burst */
    /* rx error flag: set by a bad frame, cleared by the next telemetry */
    feed(&pt, "$PTPING*00\r\n", 12);
    CHECK(pt_flags(&pt) & PT_F_RX_ERROR);
    for (t = 1026; t <= 1050; t++)
        pt_step(&pt, t, 0, &in, out);
    CHECK((pt_flags(&pt) & PT_F_RX_ERROR) == 0);
}

static void test_txq_overflow(void)
{
    char buf[8192];
    int i;
    size_t n;
    g_test = "txq";
    pt_init(&pt);
    for (i = 0; i < 40; i++) /* 40 replies of ~20 B into a 255 B queue */
        send_body(&pt, "PTPING");
    CHECK(pt.cnt.tx_drop > 0);
    CHECK_EQ(pt.cnt.rx_ok, 40);
    n = drain(&pt, buf, sizeof(buf));
    /* whole frames only: what left the queue re-frames without errors */
    {
        pt_framer_t f;
        int frames = 0, errs = 0;
        size_t k;
        pt_framer_init(&f);
        for (k = 0; k < n; k++) {
            pt_ev_t e = pt_framer_feed(&f, (uint8_t)buf[k]);
            if (e == PT_EV_FRAME)
                frames++;
            else if (e != PT_EV_NONE)
                errs++;
        }
        CHECK_EQ(errs, 0);
        CHECK_EQ(frames + pt.cnt.tx_drop, 40);
    }
    /* framing NAKs keep room for telemetry: a flood of bad frames never
     * leaves less than one telemetry frame of space */
    pt_init(&pt);
    for (i = 0; i < 50; i++)
        feed(&pt, "$X*00\r\n", 7);
    CHECK(pt_tx_free(&pt) >= 96);
    CHECK_EQ(pt.cnt.rx_cksum, 50);
}

static void test_model_physics(void)
{
    axis_params_t p;
    g_test = "model";
    axis_default_params(&p, 0);
    CHECK(axis_no_load_speed_dps(&p) <= 180.0);
    CHECK(axis_no_load_speed_dps(&p) > 100.0);
    CHECK(axis_mech_tau(&p) >= 0.020);
    CHECK(p.t_static > p.t_coulomb && p.t_coulomb > 0);
    axis_default_params(&p, 1);
    CHECK(axis_no_load_speed_dps(&p) <= 180.0);
    CHECK(axis_mech_tau(&p) >= 0.020);
    /* stall: (12 - 1.8) V / 8 ohm = 1.275 A; free run at full duty reaches
     * the analytic no-load speed */
    {
        axis_state_t s;
        axis_drive_t d = {1.0, 1, 0};
        int k;
        axis_default_params(&p, 0);
        axis_init_state(&s, -95.0);
        axis_step(&p, &s, &d, 1e-4);
        CHECK(fabs(s.current - 1.275) < 1e-9);
        for (k = 0; k < 5000; k++) /* 0.5 s: ~20 time constants, ~70 deg */
            axis_step(&p, &s, &d, 1e-4);
        CHECK(fabs(s.omega * 180 / M_PI - axis_no_load_speed_dps(&p)) < 0.5);
        /* below breakaway torque the axis does not move */
        axis_init_state(&s, 0);
        d.duty = 0.05; /* 0.05 * 1.275 A * 2.52 N m/A = 0.16 N m < 0.25 N m */
        for (k = 0; k < 1000; k++)
            axis_step(&p, &s, &d, 1e-4);
        CHECK_EQ(s.omega, 0.0);
        CHECK_EQ(s.theta, 0.0);
    }
}

static void test_closed_loop(void)
{
    step_metrics_t m;
    g_test = "closed_loop";
    closed_loop_step(30.0, NULL, &m); /* firmware default gains */
    fprintf(stderr, "closed loop 30 deg: settle %.3f s, overshoot %.2f %%, sse %.3f deg (true %.3f)\n",
            m.settle_s, m.overshoot_pct, m.sse_deg, m.true_sse_deg);
    CHECK(m.settle_s <= 0.6);
    CHECK(m.overshoot_pct <= 5.0);
    CHECK(m.sse_deg <= 0.3);
    CHECK(m.true_sse_deg <= 0.3);
    CHECK(m.max_pwm <= 255);
    closed_loop_step(5.0, NULL, &m);
    CHECK(m.settle_s <= 0.6);
    CHECK(m.sse_deg <= 0.3);
}

/* A test case passes when every check in it passes; the summary counts test cases, the checks go to stderr. */
static int g_cases_pass, g_cases_fail;
static void run_case(const char *name, void (*fn)(void))
{
    int before = g_fail;
    fn();
    if (g_fail == before) {
        g_cases_pass++;
        printf("ok   %s\n", name);
    } else {
        g_cases_fail++;
        printf("FAIL %s (%d checks failed)\n", name, g_fail - before);
    }
}

static const char *g_vectors_path = "test_vectors.txt";
static void test_shared_vectors(void) { test_vectors(g_vectors_path); }

#define RUN(fn) run_case(#fn, fn)

int main(int argc, char **argv)
{
    if (argc > 1)
        g_vectors_path = argv[1];
    RUN(test_checksum);
    RUN(test_fmt_int);
    RUN(test_counts_to_cdeg);
    RUN(test_clamp);
    RUN(test_pd_proportional);
    RUN(test_pd_derivative);
    RUN(test_pd_feedforward);
    RUN(test_velocity_limit);
    RUN(test_watchdog);
    RUN(test_overcurrent);
    RUN(test_stop);
    RUN(test_schedule_and_counters);
    RUN(test_txq_overflow);
    RUN(test_model_physics);
    RUN(test_closed_loop);
    RUN(test_shared_vectors);
    fprintf(stderr, "core: %d checks passed, %d failed\n", g_pass, g_fail);
    printf("core: %d passed, %d failed\n", g_cases_pass, g_cases_fail);
    return g_fail ? 1 : 0;
}

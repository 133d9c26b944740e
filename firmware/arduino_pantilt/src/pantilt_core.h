/* Hardware-independent core of the pan-tilt firmware: framing, command
 * parsing, PD control with limits/deadband/slew, watchdog, overcurrent,
 * telemetry formatting. Plain C99, no Arduino headers, so it also builds
 * and is unit-tested on the host. */
#ifndef PANTILT_CORE_H
#define PANTILT_CORE_H

#include <stdint.h>
#include <stddef.h>
#include "pantilt_config.h"

#ifdef __cplusplus
extern "C" {
#endif

enum { PT_PAN = 0, PT_TILT = 1 };

/* Telemetry flag bits (see README). */
#define PT_F_PAN_LIMIT   0x0001u
#define PT_F_TILT_LIMIT  0x0002u
#define PT_F_PAN_CLAMP   0x0004u
#define PT_F_TILT_CLAMP  0x0008u
#define PT_F_PAN_OC      0x0010u
#define PT_F_TILT_OC     0x0020u
#define PT_F_WATCHDOG    0x0040u
#define PT_F_STOPPED     0x0080u
#define PT_F_PAN_INPOS   0x0100u
#define PT_F_TILT_INPOS  0x0200u
#define PT_F_OVERRUN     0x0400u
#define PT_F_RX_ERROR    0x0800u

/* NAK reason codes. */
enum {
    PT_NAK_CKSUM = 1,   /* checksum mismatch, bad checksum digit or illegal byte in frame */
    PT_NAK_LONG = 2,    /* frame longer than PT_MAX_FRAME */
    PT_NAK_TRUNC = 3,   /* frame ended/interrupted before a proper '*HH' CR|LF end */
    PT_NAK_UNKNOWN = 4, /* unknown sentence */
    PT_NAK_ARGS = 5,    /* wrong field count or malformed field */
    PT_NAK_RANGE = 6,   /* parameter outside accepted range */
    PT_NAK_FAULT = 7    /* refused: overcurrent latched, send CLR first */
};

/* ---- framing ------------------------------------------------------- */
typedef enum {
    PT_EV_NONE = 0,
    PT_EV_FRAME,   /* complete frame, checksum ok; body in framer->buf */
    PT_EV_CKSUM,
    PT_EV_TRUNC,
    PT_EV_LONG,
    PT_EV_JUNK     /* one byte outside any frame (not '$', CR, LF) */
} pt_ev_t;

typedef struct {
    uint8_t state;
    uint8_t len;
    uint8_t ck;
    uint8_t hh;
    char buf[PT_MAX_BODY + 1];
} pt_framer_t;

void pt_framer_init(pt_framer_t *f);
pt_ev_t pt_framer_feed(pt_framer_t *f, uint8_t c);
uint8_t pt_checksum(const char *s, size_t n);

/* ---- commands ------------------------------------------------------ */
typedef enum {
    PT_CMD_TGT = 1, PT_CMD_GAIN, PT_CMD_GQ, PT_CMD_STOP, PT_CMD_CLR,
    PT_CMD_PING, PT_CMD_VER, PT_CMD_LIM, PT_CMD_STA
} pt_cmd_type_t;

typedef struct {
    uint8_t type;     /* pt_cmd_type_t */
    uint8_t axis;     /* PT_PAN / PT_TILT for GAIN, GQ */
    int32_t v[5];     /* TGT: pan,tilt cdeg; GAIN: kp,kd,kff,deadband,vmax */
} pt_cmd_t;

/* Parse a checksum-valid body. Returns 0 and fills cmd, or a PT_NAK_* code.
 * name/name_cap receive the sentence name (without "PT") for ACK/NAK. */
int pt_parse_cmd(const char *body, pt_cmd_t *cmd, char *name, size_t name_cap);

/* ---- controller ---------------------------------------------------- */
typedef struct {
    /* configuration */
    int16_t zero_counts;
    int32_t scale_q16;      /* cdeg per count, Q16 */
    uint16_t kp, kd, kff;   /* wire units */
    uint8_t deadband;
    uint8_t vmax_dps;
    /* derived, Q16 PWM per unit: kp per cdeg; kd, kff per "vq" where
     * vq = 1/1024 cdeg per 1 ms tick (~0.00977 deg/s) */
    int32_t kp_q, kd_q, kff_q;
    int32_t vmax_q;         /* vmax in vq */
    /* state */
    int32_t target;         /* cdeg, already clamped */
    int32_t ref_q;          /* shaped reference, cdeg Q10 */
    int32_t vr_q;           /* reference velocity, vq */
    int32_t meas;           /* cdeg */
    int32_t hist[8];        /* last 8 measurements for the velocity estimate */
    uint8_t hidx;
    int32_t vel_q;          /* measured velocity, vq */
    int16_t pwm;            /* applied, -255..255, 0 while braking */
    uint8_t brake;
    int32_t cur_f16;        /* filtered current, mA x16 */
    uint16_t oc_ms;
    uint8_t clamped, oc;
} pt_axis_t;

typedef struct {
    uint16_t rx_ok, rx_cksum, rx_trunc, rx_long, rx_nak, rx_junk;
    uint16_t overruns, tx_drop;
} pt_counters_t;

#define PT_TXQ_SIZE 256   /* power of two; uint8_t indices wrap for free */

typedef struct {
    pt_axis_t ax[2];
    pt_framer_t framer;
    pt_counters_t cnt;
    uint32_t now_ms;
    uint32_t last_cmd_ms;
    uint32_t next_tel_ms, next_sta_ms;
    uint16_t loop;          /* executed control steps, wraps */
    uint16_t busy_max_us;
    uint8_t initialized, watchdog, stopped, overrun_flag, rx_err_flag;
    uint8_t txq[PT_TXQ_SIZE];
    uint8_t tx_head, tx_tail; /* head: next write; tail: next read */
} pt_t;

typedef struct {
    uint16_t pot[2];        /* ADC counts of A2 (pan), A3 (tilt) */
    uint16_t cur[2];        /* ADC counts of A0 (pan), A1 (tilt) */
    uint8_t cur_valid;      /* bit0: cur[0] fresh, bit1: cur[1] fresh */
} pt_inputs_t;

typedef struct {
    int16_t pwm;            /* -255..255; sign = DIR pin (HIGH when >= 0) */
    uint8_t brake;          /* 1: BRAKE pin HIGH, PWM pin 255 (short brake) */
} pt_drive_t;

void pt_init(pt_t *pt);
/* One control step. now_ms: tick count (1 tick = 1 ms); missed: ticks
 * skipped since the previous step (overrun). Fills out[2] and queues
 * telemetry/status frames when due. */
void pt_step(pt_t *pt, uint32_t now_ms, uint32_t missed, const pt_inputs_t *in, pt_drive_t out[2]);
/* Feed one received byte; complete frames are acted on and answered. */
void pt_rx_byte(pt_t *pt, uint8_t c);
void pt_note_busy(pt_t *pt, uint16_t us);

/* TX queue (drained by the platform into the UART). */
int pt_tx_pop(pt_t *pt, uint8_t *c);
int pt_tx_empty(const pt_t *pt);
uint16_t pt_tx_free(const pt_t *pt);

/* Flag word as sent in telemetry. */
uint16_t pt_flags(const pt_t *pt);

/* Formatting helpers (exposed for tests). Return length written (no NUL
 * counted) or 0 if it does not fit. */
size_t pt_fmt_int(char *dst, int32_t v);
size_t pt_fmt_uint(char *dst, uint32_t v);
size_t pt_frame_wrap(char *dst, size_t cap, const char *body, size_t body_len);

typedef struct {
    uint32_t t_ms;
    int32_t pan, tilt, pan_tgt, tilt_tgt;
    int16_t pan_pwm, tilt_pwm;
    uint16_t pan_ma, tilt_ma, flags, loop;
} pt_telem_t;
size_t pt_fmt_telem(char *dst, size_t cap, const pt_telem_t *t);
void pt_get_telem(const pt_t *pt, pt_telem_t *t);

/* Reference position in cdeg (rounded) and velocity in cdeg/s. */
int32_t pt_ref_cdeg(const pt_axis_t *a);
int32_t pt_ref_vel_cdeg_s(const pt_axis_t *a);
/* Angle conversion used by the controller (exposed for tests). */
int32_t pt_counts_to_cdeg(const pt_axis_t *a, uint16_t counts);
int32_t pt_clamp_target(int32_t cdeg, uint8_t *clamped);

#ifdef __cplusplus
}
#endif
#endif

"""Pan-tilt head benchmark against the real firmware in the simavr harness.

    ./apes bench head [--rtf 1.0] [--noise-mv 3]

Progress is logged (`logging`, on stderr under ./apes); the result is one JSON object. All motion
metrics are computed in simulated time from the firmware's own telemetry
(t_ms = 1 ms Timer1 ticks), so they do not depend on how fast the host runs.

The figures come with same-run baselines, so they read as ratios:
- ``settle_vs_literal_pd``: the default controller against a literal PD on the
  same harness (same kp/kd, no feed-forward, no deadband compensation, the
  fastest reference the firmware accepts: vmax 180 deg/s; the firmware's
  2000 deg/s^2 speed-up limit and 32 ms exponential approach stay, they cannot
  be switched off over the wire);
- ``settle_vs_ideal_motor``: against the fastest 30 deg move the motor model
  allows (first-order motor at full drive from rest, no braking needed);
- ``reconnect_vs_retry``: the serial link's reopen time after the device comes
  back, against its retry period.
"""

from __future__ import annotations

import logging
import math
import os
import statistics
import tempfile
import time

from . import protocol as P
from .node_params import BridgeParams
from .pty_device import PtyDevice
from .sim_harness import start_harness

FLASH_TOTAL = 32768
STEP_DEG = 30.0
BAND = 0.02 * STEP_DEG  # 2 % settling band
KEEPALIVE_MS = 100  # well inside the 500 ms watchdog
STEP_WINDOW_MS = 1600  # MCU time recorded after each step (settling, then the 1.0-1.5 s steady-state tail)
PARK_MS = 1000  # MCU time to park at 0 deg before a step

# The literal PD baseline: the default kp/kd (firmware/arduino_pantilt/README.md "Defaults"), kff 0,
# deadband 0, vmax 180 deg/s (PT_VMAX_MAX, the fastest reference $PTGAIN accepts).
LITERAL_PD = {"kp": 50.0, "kd": 1.0, "kff": 0.0, "deadband": 0, "vmax_dps": 180}

# The motor model's pan axis, from firmware/arduino_pantilt/README.md "Motor model" (computed by
# axis_no_load_speed_dps() and axis_mech_tau() in sim/motor_model.c from the parameters that
# axis_default_params() assigns; those are struct fields, not #defines, so they are not parsed here).
MOTOR_NO_LOAD_DPS = 148.0  # output speed at full duty, friction included
MOTOR_TAU_PAN_S = 0.0245  # mechanical time constant J / (Kt*Ke/R + b)

# The bridge's default reopen period.
LINK_RETRY_S = BridgeParams.retry_s


log = logging.getLogger(__name__)


class _Run:
    """Drives a HeadClient in simulated time: keepalives every KEEPALIVE_MS of
    MCU time, so the watchdog never trips whatever the real-time factor."""

    def __init__(self, link: P.HeadClient):
        self.link = link
        self.last_keep_ms: int | None = None

    def pump(self) -> None:
        self.link.poll()
        tel = self.link.telemetry
        if tel is None:
            return
        if self.last_keep_ms is None or tel.t_ms - self.last_keep_ms >= KEEPALIVE_MS:
            self.link.send(P.encode_ping())
            self.last_keep_ms = tel.t_ms

    def run_until(self, t_ms: int, wall_timeout: float = 30.0) -> None:
        deadline = time.monotonic() + wall_timeout
        while self.link.telemetry is None or self.link.telemetry.t_ms < t_ms:
            if time.monotonic() > deadline:
                raise P.LinkTimeout(f"MCU time did not reach {t_ms} ms")
            self.pump()

    def request(self, data: bytes, want: type) -> object:
        """A request whose answer must be of type `want` (a NAK raises)."""
        fr, _ = self.link.request(data)
        if not isinstance(fr, want):
            raise RuntimeError(f"{data!r} answered {fr!r}")
        self.last_keep_ms = self.link.telemetry.t_ms
        return fr

    def step(self, target_deg: float, window_ms: int = STEP_WINDOW_MS) -> tuple:
        """Command a pan step (tilt held at 0) and record `window_ms` of MCU time.
        Returns (t0_ms, telemetry list, wall seconds, MCU ms)."""
        self.link.record = []
        wall_a, sim_a = time.monotonic(), self.link.telemetry.t_ms
        ack = self.request(P.encode_target(target_deg, 0.0), P.Ack)
        assert ack.command == "TGT", ack
        self.run_until(ack.t_ms + window_ms)
        wall_b, sim_b = time.monotonic(), self.link.telemetry.t_ms
        tels = [t for _, t in self.link.record]
        self.link.record = None
        return ack.t_ms, tels, wall_b - wall_a, sim_b - sim_a

    def park(self, ms: int = PARK_MS) -> None:
        self.request(P.encode_target(0.0, 0.0), P.Ack)
        self.run_until(self.link.telemetry.t_ms + ms)


def step_metrics(samples: list, t0_ms: int, target: float, start: float = 0.0) -> dict:
    """samples: [(t_ms, angle_deg)], step commanded at t0_ms from ~start to target.
    settle_s is NaN when the last sample is still outside the band."""
    step = target - start
    if step == 0:
        raise ValueError("zero step")
    after = [(t - t0_ms, a) for t, a in samples if t >= t0_ms]
    if not after:
        raise ValueError("no samples after the step")
    last_out = 0
    for dt, a in after:
        if abs(a - target) > BAND:
            last_out = dt
    # settled from the first sample after the last excursion outside the band
    later = [dt for dt, _ in after if dt > last_out]
    settle_ms = later[0] if later else float("nan")
    peak = max(a for _, a in after) if step > 0 else min(a for _, a in after)
    overshoot = max(0.0, (peak - target) / step * 100.0)
    tail = [a for dt, a in after if 1000 <= dt < 1500]
    sse = abs(statistics.fmean(tail) - target) if tail else float("nan")
    return {"settle_s": settle_ms / 1000.0, "overshoot_pct": overshoot, "sse_deg": sse}


def ideal_motor_time(
    step_deg: float = STEP_DEG,
    band_deg: float = BAND,
    w0_dps: float = MOTOR_NO_LOAD_DPS,
    tau_s: float = MOTOR_TAU_PAN_S,
) -> float:
    """Fastest time for a first-order motor at full drive from rest to reach the settling band of a
    step: theta(t) = w0 * (t - tau * (1 - exp(-t/tau))) = step - band. A lower bound for any
    controller (it ignores braking and the reference shaping)."""
    from scipy.optimize import brentq

    goal = step_deg - band_deg
    if goal <= 0:
        return 0.0
    if tau_s <= 0:
        return goal / w0_dps

    def short(t: float) -> float:
        return w0_dps * (t + tau_s * math.expm1(-t / tau_s)) - goal

    # theta(t) > w0 * (t - tau), so theta(goal/w0 + tau) > goal: a bracket
    return brentq(short, 0.0, goal / w0_dps + tau_s, xtol=1e-12)


def baseline_figures(m: dict, m_lp: dict, ideal_s: float, window_s: float = STEP_WINDOW_MS / 1000.0) -> dict:
    """The step metrics `m` as ratios to the literal PD's `m_lp` and to the ideal motor. A literal PD
    that never settles in the recording window counts as settling at the window's end
    (literal_pd_settled false), so the ratio is then an upper bound."""
    lp_settled = not math.isnan(m_lp["settle_s"])
    lp_settle = m_lp["settle_s"] if lp_settled else window_s
    return {
        "literal_pd_settle_s": round(lp_settle, 4),
        "literal_pd_settled": lp_settled,
        "literal_pd_overshoot_pct": round(m_lp["overshoot_pct"], 4),
        "literal_pd_sse_deg": round(m_lp["sse_deg"], 4),
        "settle_vs_literal_pd": round(m["settle_s"] / lp_settle, 3),
        "ideal_motor_s": round(ideal_s, 4),
        "settle_vs_ideal_motor": round(m["settle_s"] / ideal_s, 3),
        "step_window_s": window_s,
    }


def loop_rate_hz(tels: list) -> float:
    """PD loop rate from the loop counter (mod 65536) vs MCU time."""
    steps = 0
    for a, b in zip(tels, tels[1:], strict=False):
        steps += (b.loop - a.loop) % 65536
    span_ms = tels[-1].t_ms - tels[0].t_ms
    return steps / span_ms * 1000.0 if span_ms > 0 else float("nan")


def measure_reconnect(retry_s: float = LINK_RETRY_S, trials: int = 5, timeout_s: float = 5.0) -> dict:
    """How long a SerialLink takes to deliver data again after its device comes back.

    Each trial unplugs the device, waits for the link to notice and for its first failed reopen
    attempt, then plugs the device back at once: the worst phase, the next attempt is a whole
    retry period away. The device streams (as the firmware does) until the link reads from it.
    """
    import serial

    from .link import SerialLink

    attempts: list = []

    def opener(*args, **kwargs):
        attempts.append(time.monotonic())
        return serial.Serial(*args, **kwargs)

    def until(cond, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not cond():
            if time.monotonic() > deadline:
                raise RuntimeError(f"reconnect bench: timed out waiting for {what}")
            link.read()

    times = []
    with tempfile.TemporaryDirectory(prefix="apes_reconnect_") as tmp:
        dev = PtyDevice(os.path.join(tmp, "ttyAPES"))
        link = SerialLink(dev.link_path, retry_s=retry_s, opener=opener)
        try:
            if not link.ensure_open():
                raise RuntimeError(f"reconnect bench: cannot open {dev.link_path}: {link.last_error}")
            for _ in range(trials):
                dev.unplug()
                until(lambda: not link.is_open, "the link to notice the unplug")
                n = len(attempts)
                until(lambda n=n: len(attempts) > n, "a failed reopen attempt")
                dev.plug()
                t_plug = time.monotonic()
                got = b""
                deadline = t_plug + timeout_s
                while b"hello" not in got:
                    if time.monotonic() > deadline:
                        raise RuntimeError("reconnect bench: no data after the device came back")
                    dev.send(b"hello\n")
                    got += link.read()
                times.append(time.monotonic() - t_plug)
        finally:
            link.close()
            dev.unplug()
    if link.connects != trials + 1:
        raise RuntimeError(f"reconnect bench: {link.connects} opens for {trials} reconnects")
    rec = statistics.median(times)
    return {
        "reconnect_s": round(rec, 4),
        "reconnect_max_s": round(max(times), 4),
        "retry_s": retry_s,
        "reconnect_vs_retry": round(rec / retry_s, 3),
    }


def run_head_bench(rtf: float = 1.0, n_rtt: int = 20, noise_mv: float = 0.0) -> dict:
    """30 deg pan step on the simulated head, with the default gains and then with a literal PD. noise_mv > 0:
    Gaussian noise of that sigma (mV) on the firmware's ADC inputs (pantilt_sim --noise-mv), reported as noise_mv."""
    if not (rtf >= 0 and noise_mv >= 0):
        raise ValueError(f"rtf and noise_mv must be >= 0, got {rtf} and {noise_mv}")
    extra_args = ("--noise-mv", str(noise_mv)) if noise_mv > 0 else ()
    wall0 = time.monotonic()
    with start_harness(rtf=rtf, extra_args=extra_args) as h:
        flash = h.build_info["flash_bytes"]
        log.info(f"bench: firmware flash {flash} B ({100.0 * flash / FLASH_TOTAL:.1f} %), harness on {h.pty}")
        link = P.HeadClient.open(h.pty)
        try:
            run = _Run(link)
            run.run_until(50)  # booted, telemetry flowing
            ver, _ = link.request(P.encode_version_query())
            log.info(f"bench: version {ver}")

            # command -> ACK round trip (wall clock, at this rtf). The protocol
            # has no sequence numbers, so make sure no keepalive ACK is still
            # in flight: each request is preceded by a quiet 20 ms of MCU time
            # (the requests themselves keep the watchdog fed).
            rtts = []
            for _ in range(n_rtt):
                quiet_until = link.telemetry.t_ms + 20
                while link.telemetry.t_ms < quiet_until:
                    link.poll()
                fr, rtt = link.request(P.encode_ping())
                assert isinstance(fr, P.Ack), fr
                rtts.append(rtt * 1000.0)
            run.last_keep_ms = link.telemetry.t_ms
            log.info(
                f"bench: rtt min/median/max {min(rtts):.2f}/{statistics.median(rtts):.2f}/{max(rtts):.2f} ms "
                f"over {n_rtt}"
            )

            # park at 0, then the 30 deg pan step with the firmware's default gains
            run.park(600)
            t0, tels, wall_step, sim_step = run.step(STEP_DEG)
            log.info(f"bench: step to {STEP_DEG} deg commanded at t={t0} ms")
            sta = run.request(P.encode_status_query(), P.Status)

            # the same step with a literal PD, then the gains as they were
            defaults = run.request(P.encode_gain_query("P"), P.Gains)
            run.park()
            lp = LITERAL_PD
            run.request(P.encode_gains("P", lp["kp"], lp["kd"], lp["kff"], lp["deadband"], lp["vmax_dps"]), P.Ack)
            t0_lp, tels_lp, _, _ = run.step(STEP_DEG)
            log.info(f"bench: literal PD step to {STEP_DEG} deg commanded at t={t0_lp} ms")
            d = defaults
            run.request(P.encode_gains_raw("P", d.kp, d.kd, d.kff, d.deadband, d.vmax), P.Ack)
            restored = run.request(P.encode_gain_query("P"), P.Gains)
            if restored != defaults:
                raise RuntimeError(f"gains not restored: {restored} != {defaults}")
            run.park()
        finally:
            link.close()

    m = step_metrics([(t.t_ms, t.pan_deg) for t in tels], t0, STEP_DEG)
    m_lp = step_metrics([(t.t_ms, t.pan_deg) for t in tels_lp], t0_lp, STEP_DEG)
    log.info("bench: serial link reconnect")
    rec = measure_reconnect()
    result = {
        **{k: round(v, 4) for k, v in m.items()},
        **baseline_figures(m, m_lp, ideal_motor_time()),
        "loop_hz": round(loop_rate_hz(tels), 1),
        "flash_pct": round(100.0 * flash / FLASH_TOTAL, 2),
        "serial_rtt_ms": round(statistics.median(rtts), 2),
        "serial_rtt_max_ms": round(max(rtts), 2),
        **rec,
        "peak_current_ma": max(t.pan_current_ma for t in tels),
        "tilt_hold_err_deg": round(max(abs(t.tilt_deg) for t in tels), 2),
        "loop_overruns": sta.overruns,
        "busy_max_us": sta.busy_max_us,
        "rtf_requested": rtf,
        "rtf_achieved": round(sim_step / 1000.0 / wall_step, 2),
        "ram_bytes": h.build_info.get("ram_bytes"),
        "wall_s": round(time.monotonic() - wall0, 1),
    }
    if noise_mv > 0:
        result["noise_mv"] = noise_mv
    log.info("bench: done")
    return result

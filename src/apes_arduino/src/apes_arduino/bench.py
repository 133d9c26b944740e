"""Pan-tilt head benchmark against the real firmware in the simavr harness.

    PYTHONPATH=src/apes_arduino/src python -m apes_arduino.bench [--rtf 1.0]

Progress goes to stderr; the last stdout line is the JSON result. All motion
metrics are computed in simulated time from the firmware's own telemetry
(t_ms = 1 ms Timer1 ticks), so they do not depend on how fast the host runs.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

from . import protocol as P
from .sim_harness import start_harness

FLASH_TOTAL = 32768
STEP_DEG = 30.0
BAND = 0.02 * STEP_DEG  # 2 % settling band
KEEPALIVE_MS = 100  # well inside the 500 ms watchdog


def _log(msg: str) -> None:
    print(f"bench: {msg}", file=sys.stderr, flush=True)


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


def step_metrics(samples: list, t0_ms: int, target: float) -> dict:
    """samples: [(t_ms, angle_deg)], step commanded at t0_ms from ~0 to target."""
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
    peak = max(a for _, a in after) if target > 0 else min(a for _, a in after)
    overshoot = max(0.0, (peak - target) / target * 100.0)
    tail = [a for dt, a in after if 1000 <= dt < 1500]
    sse = abs(statistics.fmean(tail) - target) if tail else float("nan")
    return {"settle_s": settle_ms / 1000.0, "overshoot_pct": overshoot, "sse_deg": sse}


def loop_rate_hz(tels: list) -> float:
    """PD loop rate from the loop counter (mod 65536) vs MCU time."""
    steps = 0
    for a, b in zip(tels, tels[1:], strict=False):
        steps += (b.loop - a.loop) % 65536
    span_ms = tels[-1].t_ms - tels[0].t_ms
    return steps / span_ms * 1000.0 if span_ms > 0 else float("nan")


def run_head_bench(rtf: float = 1.0, n_rtt: int = 20, extra_args: tuple = ()) -> dict:
    """30 deg pan step on the simulated head; extra_args go to pantilt_sim
    (e.g. ("--noise-mv", "3") for ADC noise)."""
    wall0 = time.monotonic()
    with start_harness(rtf=rtf, extra_args=extra_args) as h:
        flash = h.build_info["flash_bytes"]
        _log(f"firmware flash {flash} B ({100.0 * flash / FLASH_TOTAL:.1f} %), harness on {h.pty}")
        link = P.HeadClient.open(h.pty)
        try:
            run = _Run(link)
            run.run_until(50)  # booted, telemetry flowing
            ver, _ = link.request(P.encode_version_query())
            _log(f"version {ver}")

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
            _log(f"rtt min/median/max {min(rtts):.2f}/{statistics.median(rtts):.2f}/{max(rtts):.2f} ms over {n_rtt}")

            # park at 0, then the 30 deg pan step
            link.request(P.encode_target(0.0, 0.0))
            start = link.telemetry.t_ms
            run.run_until(start + 600)
            link.record = []
            wall_a, sim_a = time.monotonic(), link.telemetry.t_ms
            ack, _ = link.request(P.encode_target(STEP_DEG, 0.0))
            assert isinstance(ack, P.Ack) and ack.command == "TGT", ack
            t0 = ack.t_ms
            _log(f"step to {STEP_DEG} deg commanded at t={t0} ms")
            run.run_until(t0 + 1600)
            wall_b, sim_b = time.monotonic(), link.telemetry.t_ms
            sta, _ = link.request(P.encode_status_query())
            tels = [t for _, t in link.record]
        finally:
            link.close()

    m = step_metrics([(t.t_ms, t.pan_deg) for t in tels], t0, STEP_DEG)
    result = {
        **{k: round(v, 4) for k, v in m.items()},
        "loop_hz": round(loop_rate_hz(tels), 1),
        "flash_pct": round(100.0 * flash / FLASH_TOTAL, 2),
        "serial_rtt_ms": round(statistics.median(rtts), 2),
        "serial_rtt_max_ms": round(max(rtts), 2),
        "peak_current_ma": max(t.pan_current_ma for t in tels),
        "tilt_hold_err_deg": round(max(abs(t.tilt_deg) for t in tels), 2),
        "loop_overruns": sta.overruns,
        "busy_max_us": sta.busy_max_us,
        "rtf_requested": rtf,
        "rtf_achieved": round((sim_b - sim_a) / 1000.0 / (wall_b - wall_a), 2),
        "ram_bytes": h.build_info.get("ram_bytes"),
        "wall_s": round(time.monotonic() - wall0, 1),
    }
    _log("done")
    return result


def main(argv: list | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rtf", type=float, default=1.0, help="real-time factor (0 = max speed)")
    ap.add_argument("--noise-mv", type=float, default=0.0, help="ADC input noise sigma, mV")
    args = ap.parse_args(argv)
    extra = ("--noise-mv", str(args.noise_mv)) if args.noise_mv > 0 else ()
    res = run_head_bench(rtf=args.rtf, extra_args=extra)
    res["noise_mv"] = args.noise_mv
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())

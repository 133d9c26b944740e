"""The head bench's arithmetic: step metrics on hand-made samples, the ideal-motor bound, the baseline ratios,
and the serial-link reconnect figure (on a pty pair, no simulator needed)."""

import math

import pytest

from apes_arduino import bench
from apes_arduino.bench import BAND, STEP_DEG, baseline_figures, ideal_motor_time, measure_reconnect, step_metrics

T0 = 1000  # step commanded at this MCU time (ms)
# A 30 deg step sampled every 20 ms: rises, overshoots to 31 deg, is inside the 0.6 deg band from dt = 120 ms on.
RISE = [0.0, 5.0, 15.0, 25.0, 29.0, 31.0, 30.4, 30.2]


def samples(angles, hold=30.1, until_dt=1600, t0=T0):
    """(t_ms, angle) at 50 Hz from t0: `angles`, then `hold` up to dt = until_dt; one sample before the step."""
    out = [(t0 - 20, angles[0])]
    out += [(t0 + 20 * i, a) for i, a in enumerate(angles)]
    out += [(t0 + dt, hold) for dt in range(20 * len(angles), until_dt + 1, 20)]
    return out


def test_step_metrics_on_a_hand_made_step():
    m = step_metrics(samples(RISE), T0, STEP_DEG)
    # last sample outside the band is 31.0 at dt = 100 ms; the next one (dt = 120 ms) starts the settled stretch
    assert m["settle_s"] == pytest.approx(0.120)
    assert m["overshoot_pct"] == pytest.approx(1.0 / 30.0 * 100.0)  # peak 31 deg
    assert m["sse_deg"] == pytest.approx(0.1)  # mean of the 1.0-1.5 s tail, 30.1 deg


def test_a_late_excursion_restarts_the_settling_time():
    s = samples(RISE)
    s = [(t, 30.0 + 2 * BAND if t == T0 + 400 else a) for t, a in s]
    assert step_metrics(s, T0, STEP_DEG)["settle_s"] == pytest.approx(0.420)


def test_step_metrics_of_a_step_back_to_zero():
    # the same response mirrored: from 30 deg down to 0, undershooting to -1 deg
    s = [(t, 30.0 - a) for t, a in samples(RISE)]
    m = step_metrics(s, T0, 0.0, start=STEP_DEG)
    assert m["settle_s"] == pytest.approx(0.120)
    assert m["overshoot_pct"] == pytest.approx(1.0 / 30.0 * 100.0)
    assert m["sse_deg"] == pytest.approx(0.1)


def test_step_metrics_no_overshoot_and_no_samples():
    m = step_metrics(samples([0.0, 10.0, 20.0, 28.0, 29.5, 29.8], hold=30.0), T0, STEP_DEG)
    assert m["overshoot_pct"] == 0.0 and m["sse_deg"] == 0.0
    assert m["settle_s"] == pytest.approx(0.080)  # 29.5 deg at dt = 80 ms is the first sample inside the band
    with pytest.raises(ValueError):
        step_metrics([(T0 - 20, 0.0)], T0, STEP_DEG)


def test_a_response_that_never_settles_counts_as_the_whole_window():
    # a limit cycle of +-1 deg around the target up to the end of the recording
    s = samples(RISE) + [(T0 + 1620 + 20 * i, 30.0 + (1.0 if i % 2 else -1.0)) for i in range(10)]
    m_lp = step_metrics(s, T0, STEP_DEG)
    assert math.isnan(m_lp["settle_s"])
    m = step_metrics(samples(RISE), T0, STEP_DEG)
    fig = baseline_figures(m, m_lp, ideal_s=0.2, window_s=1.8)
    assert fig["literal_pd_settled"] is False
    assert fig["literal_pd_settle_s"] == 1.8
    assert fig["settle_vs_literal_pd"] == pytest.approx(0.120 / 1.8, abs=1e-3)
    assert fig["settle_vs_ideal_motor"] == pytest.approx(0.6)


def test_baseline_figures_of_a_settling_literal_pd():
    m = step_metrics(samples(RISE), T0, STEP_DEG)
    m_lp = step_metrics(samples(RISE[:5] + [32.0, 31.0, 30.5]), T0, STEP_DEG)  # settles at dt = 140 ms
    fig = baseline_figures(m, m_lp, ideal_s=0.24)
    assert fig["literal_pd_settled"] is True
    assert fig["literal_pd_settle_s"] == pytest.approx(0.140)
    assert fig["literal_pd_overshoot_pct"] == pytest.approx(2.0 / 30.0 * 100.0, abs=1e-4)
    assert fig["settle_vs_literal_pd"] == pytest.approx(0.120 / 0.140, abs=1e-3)
    assert fig["ideal_motor_s"] == 0.24 and fig["settle_vs_ideal_motor"] == pytest.approx(0.5)


def theta(t, w0=bench.MOTOR_NO_LOAD_DPS, tau=bench.MOTOR_TAU_PAN_S):
    return w0 * (t - tau * (1.0 - math.exp(-t / tau)))


def test_ideal_motor_without_inertia_is_distance_over_no_load_speed():
    assert BAND == pytest.approx(0.6)
    assert ideal_motor_time(tau_s=0.0) == pytest.approx(29.4 / 148.0)
    assert ideal_motor_time(tau_s=1e-7) == pytest.approx(29.4 / 148.0, rel=1e-5)


def test_ideal_motor_of_the_pan_axis():
    t = ideal_motor_time()
    assert theta(t) == pytest.approx(29.4, abs=1e-6)
    # by hand: the motor is at full speed long before, so t ~ 29.4/148 + tau = 0.19865 + 0.0245
    assert t == pytest.approx(29.4 / 148.0 + 0.0245, abs=1e-4)
    # more inertia, a slower bound
    assert ideal_motor_time(tau_s=0.1) > t
    assert theta(ideal_motor_time(tau_s=0.1), tau=0.1) == pytest.approx(29.4, abs=1e-6)
    assert ideal_motor_time(step_deg=0.5) == 0.0  # already inside the band


def test_reconnect_figure_on_a_pty_pair():
    r = measure_reconnect(retry_s=0.05, trials=2)
    assert r["retry_s"] == 0.05
    assert 0.0 < r["reconnect_s"] <= r["reconnect_max_s"]
    # Both figures are rounded (to 4 and 3 decimals): their ratio agrees to within the two roundings.
    assert r["reconnect_vs_retry"] == pytest.approx(r["reconnect_s"] / 0.05, abs=0.0005 + 0.00005 / 0.05)

"""The synthetic operators against hand-worked values and their stated properties."""

import math

import numpy as np
import pytest

from bimanual.errors import InputError
from bimanual.operator import BackAndForth, HumanOperator, minimum_jerk


def test_back_and_forth_hand_worked_values() -> None:
    src = BackAndForth(amplitude=0.04, period=4.0, duration=6.0)
    p = src.positions(np.array([0.0, 1.0, 2.0, 3.0, 0.5, 100.0]))
    assert p[:, 1] == pytest.approx(
        [0.0, 0.04, 0.0, -0.04, 0.04 * math.sin(math.pi / 4), 0.0], abs=1e-15
    )
    assert np.all(p[:, [0, 2]] == 0.0)
    assert src.duration_s == 6.0


@pytest.mark.parametrize("kw", [{"amplitude": -0.01}, {"period": 0.0}, {"duration": -1.0}])
def test_back_and_forth_refuses_bad_parameters(kw: dict[str, float]) -> None:
    with pytest.raises(InputError):
        BackAndForth(**kw)


def test_minimum_jerk_profile_ends_and_midpoint() -> None:
    s = np.array([0.0, 0.5, 1.0])
    assert minimum_jerk(s) == pytest.approx([0.0, 0.5, 1.0], abs=1e-15)
    h = 1e-4  # velocity and acceleration vanish at both ends (finite differences)
    for s0 in (0.0, 1.0):
        x = minimum_jerk(np.array([s0 - h, s0, s0 + h]))
        assert abs((x[2] - x[0]) / (2 * h)) < 1e-6
        assert abs((x[2] - 2 * x[1] + x[0]) / h**2) < 1e-2
    # peak speed of 10s^3-15s^4+6s^5 is 15/8 at s = 1/2 (hand-worked)
    x = minimum_jerk(np.array([0.5 - h, 0.5 + h]))
    assert (x[1] - x[0]) / (2 * h) == pytest.approx(15 / 8, rel=1e-7)


def test_human_is_deterministic_per_seed_and_differs_across_seeds() -> None:
    t = np.linspace(0.0, 20.0, 4001)
    a, b, c = HumanOperator(seed=3), HumanOperator(seed=3), HumanOperator(seed=4)
    assert np.array_equal(a.positions(t), b.positions(t))
    assert np.max(np.abs(a.positions(t) - c.positions(t))) > 1e-3


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_human_stays_in_its_box_and_reaches_its_targets(seed: int) -> None:
    op = HumanOperator(seed=seed, duration=15.0)
    t = np.linspace(0.0, 15.0, 15001)
    p = op.positions(t)
    assert np.all(np.abs(p) <= op.extent + op.tremor_amplitude + 1e-15)
    plan = op._plan
    ends = plan["starts"] + plan["lengths"]
    done = ends < op.duration
    smooth = op.positions(ends[done]) - op.tremor(ends[done])
    assert np.allclose(smooth, op.reaches()[1:][done], atol=1e-12)
    assert op.reaches().shape[0] >= 5  # 15 s holds several reaches


def test_human_tremor_is_sub_millimetre_and_in_the_8_to_12_hz_band() -> None:
    op = HumanOperator(seed=7, duration=20.0)
    rate = 1000.0
    t = np.arange(int(20.0 * rate)) / rate
    tremor = op.tremor(t)
    assert np.max(np.abs(tremor)) <= op.tremor_amplitude
    assert op.tremor_amplitude < 1e-3
    freq = np.fft.rfftfreq(t.size, 1 / rate)
    for axis in range(3):
        power = np.abs(np.fft.rfft(tremor[:, axis])) ** 2
        in_band = power[(freq >= 8.0) & (freq <= 12.0)].sum()
        assert in_band / power.sum() > 0.99


def test_human_dwells_between_reaches() -> None:
    op = HumanOperator(seed=5, duration=10.0)
    plan = op._plan
    # between the end of reach 0 and the start of reach 1 only the tremor moves
    t = np.linspace(plan["starts"][0] + plan["lengths"][0], plan["starts"][1], 50)
    smooth = op.positions(t) - op.tremor(t)
    assert np.ptp(smooth, axis=0).max() < 1e-15


@pytest.mark.parametrize(
    "kw",
    [
        {"duration": 0.0},
        {"extent": 0.0},
        {"reach_min": 2.0, "reach_max": 1.0},
        {"dwell_min": -1.0},
        {"tremor_amplitude": -1e-4},
        {"tremor_min_hz": 13.0},
        {"tremor_components": 0},
    ],
)
def test_human_refuses_bad_parameters(kw: dict[str, float]) -> None:
    with pytest.raises(InputError):
        HumanOperator(**kw)  # type: ignore[arg-type]


# ------------------------------------------------------------------------- start options

RATE_HZ = 1000.0
DT = 1.0 / RATE_HZ
#: Velocity continuity at t = 0: the first millisecond's finite-difference speed, as a
#: fraction of the motion's peak speed (the step start's jump is a fraction ~1).
CONTINUITY_TOL = 1e-3


def _today_back_and_forth(src: BackAndForth, t: np.ndarray) -> np.ndarray:
    """BackAndForth.positions as of commit 4b9e786 (before the start option), verbatim."""
    tt = np.clip(np.atleast_1d(np.asarray(t, dtype=np.float64)).ravel(), 0.0, src.duration)
    out = np.zeros((tt.size, 3))
    out[:, 1] = src.amplitude * np.sin(2.0 * math.pi * tt / src.period)
    return out


def _today_human(op: HumanOperator, t: np.ndarray) -> np.ndarray:
    """HumanOperator.positions as of commit 4b9e786 (before the start option), verbatim."""
    tt = np.clip(np.atleast_1d(np.asarray(t, dtype=np.float64)).ravel(), 0.0, op.duration)
    plan = op._plan
    out = np.zeros((tt.size, 3))
    if plan["starts"].size:
        i = np.searchsorted(plan["starts"], tt, side="right") - 1
        moving = i >= 0
        k = i[moving]
        s = np.clip((tt[moving] - plan["starts"][k]) / plan["lengths"][k], 0.0, 1.0)
        a, b = plan["points"][k], plan["points"][k + 1]
        out[moving] = a + (b - a) * minimum_jerk(s)[:, None]
    angle = 2.0 * math.pi * tt[:, None, None] * plan["freq"][None] + plan["phase"][None]
    tremor = (op.tremor_amplitude / op.tremor_components) * np.sin(angle).sum(axis=1)
    return out + tremor


def _start_speeds(src: BackAndForth | HumanOperator) -> tuple[float, float]:
    """Finite-difference speed [m/s] just before and just after t = 0, at 1 kHz."""
    p = src.positions(np.array([-DT, 0.0, DT]))
    return (
        float(np.linalg.norm(p[1] - p[0]) / DT),
        float(np.linalg.norm(p[2] - p[1]) / DT),
    )


def test_step_start_is_todays_motion_bit_for_bit() -> None:
    t = np.arange(-5, 12001) * DT
    for kw in ({}, {"start": "step"}, {"start": "step", "ramp_s": 0.3}):
        src = BackAndForth(amplitude=0.04, period=4.0, duration=10.0, **kw)  # type: ignore[arg-type]
        assert np.array_equal(src.positions(t), _today_back_and_forth(src, t))
        for seed in (0, 3):
            op = HumanOperator(seed=seed, duration=10.0, **kw)  # type: ignore[arg-type]
            assert np.array_equal(op.positions(t), _today_human(op, t))


def test_paper_step_start_jumps_to_peak_speed() -> None:
    """The paper's start: at rest before 0, 2 pi A / T = 6.28 cm/s after (A 4 cm, T 4 s)."""
    before, after = _start_speeds(BackAndForth(amplitude=0.04, period=4.0))
    assert before == 0.0
    assert after == pytest.approx(2 * math.pi * 0.04 / 4.0, rel=1e-6)


@pytest.mark.parametrize("ramp_s", [0.25, 1.0, 2.5])
def test_smooth_back_and_forth_starts_at_rest(ramp_s: float) -> None:
    """p(0) = 0; the first millisecond's speed is < 1e-3 of the peak speed 2 pi A / T.

    By hand: phi(dt) = tau s^4 (5/2 - 3 s + s^2) with s = dt / tau, so the first step moves
    A sin(2 pi phi(dt) / T) ~ (2 pi A / T) phi(dt) and its speed is the peak speed times
    phi(dt) / dt ~ (5/2) (dt / tau)^3: 2.5e-9 of the peak at tau = 1 s.
    """
    amp, period = 0.04, 4.0
    src = BackAndForth(amplitude=amp, period=period, start="smooth", ramp_s=ramp_s)
    peak = 2 * math.pi * amp / period
    assert np.array_equal(src.positions(np.array([0.0])), np.zeros((1, 3)))
    before, after = _start_speeds(src)
    assert before == 0.0
    assert after < CONTINUITY_TOL * peak
    s = DT / ramp_s
    phi = ramp_s * s**4 * (2.5 - 3 * s + s**2)
    assert after == pytest.approx(peak * phi / DT, rel=1e-9)


@pytest.mark.parametrize("ramp_s", [0.25, 1.0, 2.5])
def test_smooth_back_and_forth_is_the_step_motion_delayed_after_the_ramp(ramp_s: float) -> None:
    """For t >= tau: p_smooth(t) = p_step(t - tau / 2), exactly (same arithmetic)."""
    smooth = BackAndForth(amplitude=0.04, period=4.0, duration=10.0, start="smooth", ramp_s=ramp_s)
    step = BackAndForth(amplitude=0.04, period=4.0, duration=10.0)
    t = np.arange(0, 10001) * DT
    after = t >= ramp_s
    delayed = step.positions(t[after] - 0.5 * ramp_s)
    assert np.array_equal(smooth.positions(t[after]), delayed)


def test_smooth_back_and_forth_never_outruns_the_sine_and_is_c2_at_the_ramp_end() -> None:
    """Speed <= 2 pi A / T throughout; velocity and acceleration continuous at tau.

    At 10 kHz: the largest speed is the sine's peak (to 1e-6); across t = tau the velocity
    changes by O(a dt) and the acceleration by O(jerk dt), like anywhere else.
    """
    amp, period, tau, h = 0.04, 4.0, 1.0, 1e-4
    src = BackAndForth(amplitude=amp, period=period, duration=10.0, start="smooth", ramp_s=tau)
    t = np.arange(0, 100001) * h
    y = src.positions(t)[:, 1]
    v = np.diff(y) / h
    a = np.diff(v) / h
    omega = 2 * math.pi / period
    assert np.max(np.abs(v)) <= amp * omega * (1 + 1e-6)
    k = round(tau / h)
    assert abs(v[k] - v[k - 1]) < 2 * amp * omega**2 * h
    assert abs(a[k] - a[k - 1]) < 10 * amp * omega**3 * h
    assert np.max(np.abs(a)) < 1.2 * amp * omega**2  # measured 1.16x the sine's peak


def test_smooth_human_starts_at_the_origin_at_rest() -> None:
    """The tremor is faded in: p(0) = 0 and the first millisecond's speed < 1e-3 of the
    tremor's peak speed 2 pi f_max a; the step start jumps by a good part of it."""
    for seed in range(5):
        step = HumanOperator(seed=seed, duration=5.0)
        smooth = HumanOperator(seed=seed, duration=5.0, start="smooth", ramp_s=1.0)
        peak = 2 * math.pi * step.tremor_max_hz * step.tremor_amplitude
        assert np.array_equal(smooth.positions(np.array([0.0])), np.zeros((1, 3)))
        before, after = _start_speeds(smooth)
        assert before == 0.0 and after < CONTINUITY_TOL * peak
        assert _start_speeds(step)[1] > 0.1 * peak  # what the option removes


def test_smooth_human_is_the_step_motion_after_the_ramp() -> None:
    """Same schedule for both starts; from ramp_s on, identical positions (bit for bit)."""
    t = np.arange(0, 8001) * DT
    for seed in (1, 3):
        step = HumanOperator(seed=seed, duration=8.0)
        smooth = HumanOperator(seed=seed, duration=8.0, start="smooth", ramp_s=0.6)
        assert np.array_equal(step.reaches(), smooth.reaches())
        after = t >= 0.6
        assert np.array_equal(smooth.positions(t[after]), step.positions(t[after]))
        early = smooth.positions(t[~after]) - smooth.tremor(t[~after])
        reaches = step.positions(t[~after]) - step.tremor(t[~after])
        np.testing.assert_allclose(early, reaches, rtol=0.0, atol=1e-17)


@pytest.mark.parametrize(
    "kw", [{"start": "soft"}, {"start": "smooth", "ramp_s": 0.0}, {"ramp_s": -1.0}]
)
def test_start_options_are_checked(kw: dict[str, object]) -> None:
    with pytest.raises(InputError):
        BackAndForth(**kw)  # type: ignore[arg-type]
    with pytest.raises(InputError):
        HumanOperator(**kw)  # type: ignore[arg-type]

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

"""run_metrics' stacked evaluation equals the one that checks every statistic's samples, to
the bit: on real runs, on several recordings at once, on windows that are not consecutive rows
and on recordings with non-finite samples."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bimanual.sim import metrics as m
from bimanual.sim.tick import N_COLUMNS

ROOT = Path(__file__).resolve().parents[2]


def _checked(data: np.ndarray, dt: float, startup_s: float, period: float | None) -> dict:
    return m._checked_run_metrics(data, dt, startup_s, m.Initial.from_recording(data), period)


def _same(got: dict, want: dict) -> None:
    assert list(got) == list(want)
    assert repr(list(got.values())) == repr(list(want.values()))  # bits, NaN equal to NaN


@pytest.fixture(scope="module")
def recordings() -> tuple[np.ndarray, float]:
    """2 s of the paper scenario by three human-like operators."""
    from bimanual.experiments.comparison import human_operator
    from bimanual.sim.run import ScenarioRuns
    from bimanual.sim.scenario import load_scenario

    scenario = load_scenario(ROOT / "configs" / "paper.toml").with_overrides(
        {"time.duration_s": 2.0, "controller.name": "pd-ff"}
    )
    runs = ScenarioRuns(scenario)
    data = [runs.simulate(human_operator(scenario, k)).data for k in (1, 2, 3)]
    return np.stack(data), scenario.dt


@pytest.mark.parametrize("startup_s", [1.0, 0.0, 0.37, 5.0])
def test_stacked_recordings_equal_each_checked(recordings: tuple, startup_s: float) -> None:
    data, dt = recordings
    periods = [None, 4.0, None]
    got = m.stacked_run_metrics(data, dt, startup_s=startup_s, period_s=periods)
    for r, period in enumerate(periods):
        _same(got[r], _checked(data[r], dt, startup_s, period))
        _same(m.run_metrics(data[r], dt, startup_s=startup_s, period_s=period), got[r])


def test_a_non_finite_recording_among_others(recordings: tuple) -> None:
    data, dt = recordings
    data = data.copy()
    data[1, 1500, m._SLICES["tau"].start + 2] = np.inf
    got = m.stacked_run_metrics(data, dt)
    assert np.isnan(got[1]["steady.torque_rms_nm"]) and np.isfinite(got[0]["steady.torque_rms_nm"])
    for r in range(3):
        _same(got[r], _checked(data[r], dt, m.STARTUP_S, None))


@pytest.mark.parametrize("n", [1, 2, 3, 9, 130, 1001])
def test_unordered_instants_and_short_recordings(n: int) -> None:
    """Random instants make the windows masks, not row ranges; few rows, empty windows."""
    data = np.random.default_rng(n).normal(size=(2, n, N_COLUMNS))
    data[1, :, 0] = data[0, :, 0]  # the same instants: evaluated together
    for startup_s in (0.0, 0.2, 9.0):
        got = m.stacked_run_metrics(data, 1e-3, startup_s=startup_s, period_s=[0.5, None])
        _same(got[0], _checked(data[0], 1e-3, startup_s, 0.5))
        _same(got[1], _checked(data[1], 1e-3, startup_s, None))


def test_the_norm_of_the_3d_error_is_numpys() -> None:
    """The stacked signals sum x^2 + y^2 + z^2 in the order numpy.linalg.norm does."""
    data = np.random.default_rng(0).normal(size=(1, 5000, N_COLUMNS)) * 1e3
    signals = m._Stacked.of(data, 1e-3, np.zeros((1, 3)), np.zeros(1))
    sl = m._SLICES
    want = np.linalg.norm(data[0, :, sl["hand_f"]] - data[0, :, sl["hand_l"]], axis=1)
    np.testing.assert_array_equal(signals.scalars[0, 2], want)  # rows d, |d|, eps, phi


def test_bad_shapes_are_refused() -> None:
    with pytest.raises(ValueError, match="recordings"):
        m.stacked_run_metrics(np.zeros((3, N_COLUMNS)), 1e-3)
    with pytest.raises(ValueError, match="periods"):
        m.stacked_run_metrics(np.zeros((2, 3, N_COLUMNS)), 1e-3, period_s=[None])

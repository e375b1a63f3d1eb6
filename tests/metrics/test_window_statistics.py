"""run_metrics' compiled window values equal the numpy definitions that check every
statistic's samples, to the bit: on real runs, on random recordings of many lengths (every
branch of the pairwise sum), and the runs it does not evaluate are the definitions' own."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bimanual.metrics import descriptors
from bimanual.metrics import offline as m
from bimanual.metrics.window import pairwise_sum
from bimanual.tick.step import N_COLUMNS

ROOT = Path(__file__).resolve().parents[2]
TILT = "rms_follower_palm_tilt_rad"


def _tilt_rms(data: np.ndarray, rows: np.ndarray) -> float:
    """The palm tilt's RMS over ``rows``, numpy's (NaN if none or not finite)."""
    x = data[rows, m._SLICES["palm_tilt_f"].start]
    return float(np.sqrt(np.mean(x * x))) if x.size and np.all(np.isfinite(x)) else np.nan


def _checked(data: np.ndarray, dt: float, startup_s: float, period: float | None) -> dict:
    """The definitions: the built-ins' checked evaluation, then the palm tilt and the ball's
    slip registered by default (:mod:`bimanual.metrics.grasp`), each window's rows by
    ``t < startup_s``."""
    out = m._checked_run_metrics(data, dt, startup_s, m.Initial.from_recording(data), period)
    early = data[:, 0] < startup_s - 0.5 * dt
    for window, rows in (("all", np.ones_like(early)), ("startup", early), ("steady", ~early)):
        out[f"{window}.{TILT}"] = _tilt_rms(data, rows)
        out[f"{window}.max_ball_slip_m"] = np.nan  # the recording alone has no ball of its own
    return {name: out[name] for name in descriptors.flat_names(period is not None)}


def _same(got: dict, want: dict) -> None:
    assert list(got) == list(want)
    assert repr(list(got.values())) == repr(list(want.values()))  # bits, NaN equal to NaN


def _compiled(data: np.ndarray, dt: float, startup_s: float) -> m._WindowValues | None:
    return m._compiled_values(data, dt, startup_s, m.Initial.from_recording(data))


@pytest.fixture(scope="module")
def recordings() -> tuple[list[np.ndarray], float]:
    """2 s of the paper scenario, pd-ff and fuzzy, by human-like operators."""
    from bimanual.experiments.comparison import human_operator
    from bimanual.scenario.loading import load_scenario
    from bimanual.sim.run import simulate

    base = load_scenario(ROOT / "configs" / "paper.toml").with_overrides({"time.duration_s": 2.0})
    out = []
    for controller, seed in (("pd-ff", 1), ("pd-ff", 2), ("fuzzy-pd-ff", 3)):
        scenario = base.with_overrides({"controller.name": controller})
        out.append(simulate(scenario, human_operator(scenario, seed)).data)
    return out, base.dt


@pytest.mark.parametrize("startup_s", [1.0, 0.37, 1.9995])
@pytest.mark.parametrize("period", [None, 0.6])
def test_real_runs_equal_the_definitions(recordings: tuple, startup_s: float, period) -> None:
    data, dt = recordings
    for run in data:
        assert _compiled(run, dt, startup_s) is not None  # the compiled values were used
        _same(m.run_metrics(run, dt, startup_s=startup_s, period_s=period),
              _checked(run, dt, startup_s, period))  # fmt: skip


@pytest.mark.parametrize("n", [3, 8, 9, 17, 129, 130, 257, 1001, 4097, 20001])
def test_random_recordings_of_every_length(n: int) -> None:
    """Random values over many decades in every column, instants in order: each window a
    range of rows of a length that takes another branch of the pairwise sum."""
    rng = np.random.default_rng(n)
    data = rng.normal(size=(n, N_COLUMNS)) * 10.0 ** rng.uniform(-6, 3, size=(n, N_COLUMNS))
    data[:, 0] = np.arange(n) * 1e-3
    for startup_s in (1e-3 * n / 3, 1e-3 * (n - 1)):
        assert _compiled(data, 1e-3, startup_s) is not None
        _same(m.run_metrics(data, 1e-3, startup_s=startup_s), _checked(data, 1e-3, startup_s, None))


def test_what_is_not_compiled_is_the_definitions(recordings: tuple) -> None:
    """A non-finite sample, an empty window, instants out of order: the definitions' values."""
    run, dt = recordings[0][0].copy(), recordings[1]
    run[1500, m._SLICES["tau"].start + 2] = np.inf
    assert _compiled(run, dt, 1.0) is None
    got = m.run_metrics(run, dt)
    assert np.isnan(got["steady.torque_rms_nm"]) and np.isfinite(got["startup.torque_rms_nm"])
    _same(got, _checked(run, dt, 1.0, None))
    whole = recordings[0][1]
    assert _compiled(whole, dt, 0.0) is None  # an empty start-up window
    _same(m.run_metrics(whole, dt, startup_s=0.0), _checked(whole, dt, 0.0, None))
    shuffled = np.random.default_rng(0).permutation(whole)
    assert _compiled(shuffled, dt, 1.0) is None  # the windows are not ranges of rows
    _same(m.run_metrics(shuffled, dt), _checked(shuffled, dt, 1.0, None))


@pytest.mark.parametrize("n", [0, 1, 5, 8, 100, 128, 129, 1000, 2001, 8193, 30001])
def test_the_pairwise_sum_is_numpys(n: int) -> None:
    x = np.random.default_rng(n).normal(size=3 * n) * 1e4
    assert pairwise_sum(x[:n]) == np.add.reduce(x[:n])
    assert pairwise_sum(x[::3]) == np.add.reduce(np.ascontiguousarray(x[::3]))  # a strided view


def test_the_norm_of_the_3d_error_is_numpys() -> None:
    """The 3-D error's norm summed x^2 + y^2 + z^2 in the order numpy.linalg.norm sums it."""
    data = np.random.default_rng(0).normal(size=(5000, N_COLUMNS)) * 1e3
    data[:, 0] = np.arange(5000) * 1e-3
    sl = m._SLICES
    relative = data[:, sl["hand_f"]] - data[:, sl["hand_l"]]
    eps = np.linalg.norm(relative - relative[0], axis=1)
    got = m.run_metrics(data, 1e-3, startup_s=0.5)
    assert got["all.max_hand_to_hand_error_m"] == float(np.max(eps))
    assert got["all.mean_hand_to_hand_error_m"] == float(np.mean(eps))


def test_the_compile_stage_compiles_what_a_run_evaluates(recordings: tuple) -> None:
    # reproduce's compile stage calls compile_window_values: it must compile window_values
    # for the types a real run's metrics pass, or the runs would compile it again after it.
    from bimanual.metrics.window import window_values

    data, dt = recordings
    assert _compiled(data[0], dt, 1.0) is not None
    used = set(window_values.signatures)
    m.compile_window_values()
    assert used and set(window_values.signatures) == used

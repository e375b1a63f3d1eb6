"""The MuJoCo recording's sensed columns: the controller's readings, as the analytic tick's.

``q_meas``, ``force_meas`` and ``tau_est`` of row k are what the sensors read of row k's
state, ``q_seen`` the joints the controller saw in the tick that ends at row k
(:mod:`bimanual.backends.mujoco.closed_loop`). On 0.15 s of ``configs/icub-realistic.toml``
(every effect on) they are checked against the file's numbers by independent arithmetic:
the encoders' rounding of the recorded joints, the 10 ms F/T period, the 200 Hz controller on
state 8 ms old.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bimanual.backends.mujoco import MujocoTable, simulate_engine
from bimanual.scenario.loading import scenario_from_mapping

ROOT = Path(__file__).resolve().parents[2]
DURATION_S = 0.15


@pytest.fixture(scope="module")
def raw() -> dict[str, Any]:
    raw = tomllib.loads((ROOT / "configs" / "icub-realistic.toml").read_text())
    raw["time"]["duration_s"] = raw["operator"]["duration_s"] = DURATION_S
    return raw


@pytest.fixture(scope="module")
def res(raw: dict[str, Any], engine: MujocoTable) -> Any:
    result = simulate_engine(scenario_from_mapping(raw, "realistic"), engine)
    assert result.outcome == "completed"
    return result


def test_q_meas_is_the_encoders_reading_of_the_rows_joints(res: Any, raw: dict[str, Any]) -> None:
    q, q_meas = res["q_f"][:-1], res["q_meas"][:-1]
    ticks = np.array(raw["follower"]["sensing"]["joint_encoder_ticks_per_rev"])
    absolute = np.flatnonzero(ticks > 0)
    qj = 2 * np.pi / ticks[absolute]
    np.testing.assert_array_equal(q_meas[:, absolute], np.floor(q[:, absolute] / qj + 0.5) * qj)
    # the prosupination has no joint encoder: its motor's 2048 counts through 100:1
    qm = 2 * np.pi / raw["follower"]["sensing"]["motor_encoder_ticks_per_rev"][4]
    n = raw["follower"]["motors"]["gear_ratio"][4]
    np.testing.assert_allclose(q_meas[:, 4], np.floor(n * q[:, 4] / qm + 0.5) * qm / n, atol=1e-15)
    assert np.mean(q_meas[:, absolute] != q[:, absolute]) > 0.5  # a reading, not the joint
    assert max(np.unique(q_meas[:, i]).size for i in range(7)) > 3  # counts moved
    # the last row, which no tick's sensors read, repeats the one before
    np.testing.assert_array_equal(res["q_meas"][-1], res["q_meas"][-2])


def test_the_f_t_reading_and_the_torque_estimate_change_on_the_sensors_period(
    res: Any, raw: dict[str, Any], engine: MujocoTable
) -> None:
    period = round(raw["follower"]["sensing"]["ft_period_ms"] * 1e-3 * 1000.0)
    rows = np.arange(1, len(res["t"]) - 1)  # row 0 against the initial reading
    for name in ("force_meas", "tau_est"):
        changed = np.any(np.diff(res[name][:-1], axis=0) != 0.0, axis=1)
        assert not changed[rows % period != 0].any(), name
        assert changed[rows % period == 0].mean() > 0.9, name
    # the filtered reading follows the engine's force to within the bias and the lag
    assert np.max(np.abs(res["force_meas"][-1] - res["force"][-1])) < 1.0


def test_q_seen_is_q_meas_of_the_last_update_latency_ticks_before(
    res: Any, raw: dict[str, Any]
) -> None:
    timing = raw["follower"]["timing"]
    every = round(1000.0 / timing["controller_rate_hz"])  # 5 ticks at 1 kHz
    latency = round(timing["state_latency_ms"])  # 8 ticks
    n = len(res["t"]) - 1
    ticks = np.arange(n)  # tick j writes q_seen into row j + 1
    update = every * (ticks // every)
    seen_row = np.maximum(update - latency, 0)
    np.testing.assert_array_equal(res["q_seen"][1:], res["q_meas"][seen_row])

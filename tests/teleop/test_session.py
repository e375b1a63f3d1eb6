"""The session's tick, driven by hand (no threads): watchdog, rate limit, trace, recording."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from bimanual.errors import InputError
from bimanual.teleop.messages import DeviceCommand
from bimanual.teleop.safety import SafetyConfig
from bimanual.teleop.session import TeleopSession, gain_units

from .fakes import FakeBackend


def running_session(tmp_path: Path, **safety: float) -> tuple[TeleopSession, FakeBackend]:
    backend = FakeBackend()
    session = TeleopSession(backend, SafetyConfig(**safety), out_dir=tmp_path)
    session.control("start")
    session.tick(1)  # runs the queued start; no device yet, so nothing advances
    assert backend.t == 0.0 and session.running
    return backend, session  # type: ignore[return-value]


def command(seq: int, pos: tuple[float, float, float], age_s: float = 0.0) -> DeviceCommand:
    return DeviceCommand(seq, pos, time.monotonic_ns() - round(age_s * 1e9))


def test_a_fresh_command_drives_the_leader(tmp_path: Path) -> None:
    backend, session = running_session(tmp_path)
    session.submit(command(1, (0.0, 0.0002, 0.0)))
    session.tick(1)
    assert backend.calls[-1] == ("step", 1)
    assert np.allclose(backend.target, backend.home_left + 2.0 * np.array([0, 0.0002, 0]))
    assert session.applied_seq == 1 and len(session.latency_recv) == 1


def test_stale_command_holds_and_flags_input_lost_once_per_episode(tmp_path: Path) -> None:
    backend, session = running_session(tmp_path)
    session.submit(command(1, (0.0, 0.0, 0.0), age_s=0.15))  # older than the 100 ms timeout
    for _ in range(5):
        session.tick(1)
    assert [c for c in backend.calls if c[0] != "reset"] == [("flag_input_lost", 0)] + [
        ("hold", 1)
    ] * 5
    assert session.state()["input_lost"] and backend.events[0][0] == "input_lost"
    session.submit(command(2, (0.0, 0.0, 0.0)))  # the link is back
    session.tick(1)
    assert backend.calls[-1] == ("step", 1) and not session.state()["input_lost"]
    session.submit(command(3, (0.0, 0.0, 0.0), age_s=0.2))  # lost again: a second event
    session.tick(1)
    assert [e[0] for e in backend.events] == ["input_lost", "input_lost"]


def test_the_watchdog_timeout_is_configurable(tmp_path: Path) -> None:
    backend, session = running_session(tmp_path, timeout_s=0.5)
    session.submit(command(1, (0.0, 0.0, 0.0), age_s=0.15))
    session.tick(1)
    assert backend.calls[-1] == ("step", 1)


def test_a_jump_reaches_the_leader_rate_limited(tmp_path: Path) -> None:
    backend, session = running_session(tmp_path, max_speed_m_s=0.5)
    session.submit(command(1, (0.0, 0.04, 0.0)))  # a 4 cm jump from home
    for _ in range(10):
        session.tick(1)
    # 10 ticks at 0.5 m/s and 1 ms: 5 mm of device travel, times the fake's scale 2.
    assert backend.target[1] - backend.home_left[1] == pytest.approx(2 * 0.005)
    assert session.state()["rate_limited_ticks"] == 10


def test_an_older_seq_is_dropped_as_late(tmp_path: Path) -> None:
    _, session = running_session(tmp_path)
    assert session.submit(command(5, (0.0, 0.0, 0.0)))
    assert not session.submit(command(4, (0.0, 0.01, 0.0)))
    assert session.submit(command(0, (0.0, 0.0, 0.0)))  # a restarted device counts from 0
    assert session.drops.as_dict() == {"late": 1}


def test_record_writes_a_replayable_trace(tmp_path: Path) -> None:
    backend, session = running_session(tmp_path)
    session.control("record_start")
    session.tick(1)  # carries out the reset; the device's next message starts the trace
    rng = np.random.default_rng(3)
    path = np.cumsum(rng.uniform(-2e-4, 2e-4, (300, 3)), axis=0)
    for k, p in enumerate(path, start=1):
        session.submit(command(k, (float(p[0]), float(p[1]), float(p[2]))))
        session.tick(1)
    done = session.control("record_stop")
    session.tick(1)
    run_dir = Path(done.result(timeout=1))
    table = np.loadtxt(run_dir / "operator.csv", delimiter=",", skiprows=1)
    assert (run_dir / "operator.csv").read_text().splitlines()[0] == "t,x,y,z"
    assert table.shape == (300, 4)
    assert np.allclose(table[:, 0], np.arange(300) * 1e-3, atol=1e-12, rtol=0)
    assert np.array_equal(table[:, 1:], path)  # slow motion: the filter passed it unchanged
    meta = json.loads((run_dir / "teleop.json").read_text())
    assert meta["ticks_recorded"] == 300 and meta["safety"]["timeout_s"] == 0.1
    assert json.loads((run_dir / "summary.json").read_text())["outcome"] == "completed"
    assert backend.ticks == 301  # the tick that saved went on after saving


def test_controls(tmp_path: Path) -> None:
    backend, session = running_session(tmp_path)
    with pytest.raises(InputError, match="unknown control action"):
        session.control("explode")
    switched = session.control("controller", "fuzzy-pd-ff")
    bad = session.control("controller", "nope")
    session.tick(1)
    assert switched.result() == "fuzzy-pd-ff" and backend.controller == "fuzzy-pd-ff"
    with pytest.raises(InputError, match="unknown controller"):
        bad.result()
    session.control("pause")
    session.submit(command(1, (0.0, 0.0, 0.0)))
    session.tick(1)
    assert backend.t == 0.0  # paused: no step


def test_a_dropped_ball_pauses_the_session(tmp_path: Path) -> None:
    backend, session = running_session(tmp_path)
    session.submit(command(1, (0.0, -0.05, 0.0)))  # pull the leader away: the ball falls
    for _ in range(200):
        session.tick(1)
        if not session.running:
            break
    assert backend.outcome == "ball_dropped" and not session.running


def _drive(session: TeleopSession, ticks: int, first_seq: int = 1) -> None:
    for k in range(first_seq, first_seq + ticks):
        session.submit(command(k, (0.0, 1e-4, 0.0)))
        session.tick(1)


def test_a_reset_while_recording_saves_every_tick_and_both_controllers(tmp_path: Path) -> None:
    backend, session = running_session(tmp_path)
    session.control("record_start")
    session.tick(1)
    _drive(session, 120)
    session.control("controller", "fuzzy-pd-ff")
    _drive(session, 80, first_seq=121)
    done = session.control("reset")
    session.tick(1)
    result = done.result(timeout=1)
    run_dir = Path(result["saved"])
    meta = json.loads((run_dir / "teleop.json").read_text())
    summary = json.loads((run_dir / "summary.json").read_text())
    rows = (run_dir / "operator.csv").read_text().splitlines()
    assert meta["ticks_recorded"] == 200 and len(rows) == 1 + 200  # nothing dropped
    spans = [("pd-ff", 0.0, 0.12), ("fuzzy-pd-ff", 0.12, 0.2)]
    for where in (summary["controllers"], meta["controllers"]):
        got = [(c["name"], c["from_s"], c["to_s"]) for c in where]
        assert [g[0] for g in got] == [s[0] for s in spans]
        assert np.allclose([g[1:] for g in got], [s[1:] for s in spans], atol=1e-12)
    assert not session.recording and session.resets == 2 and backend.t == 0.0
    assert str(run_dir) in session.status()["notice"]["text"]
    assert session.limiter.output is None or session.limiter.output == session.home


def test_record_while_paused_saves_no_empty_run_and_says_so(tmp_path: Path) -> None:
    backend, session = running_session(tmp_path)
    session.control("pause")
    started = session.control("record_start")
    session.tick(1)
    assert "paused" in started.result(timeout=1)["notice"]
    session.submit(command(1, (0.0, 1e-4, 0.0)))
    session.tick(5)  # paused: no tick is recorded
    stopped = session.control("record_stop")
    session.tick(1)
    with pytest.raises(InputError, match="no tick"):
        stopped.result(timeout=1)
    reset = session.control("reset")  # and a reset of an empty recording saves nothing
    session.tick(1)
    assert reset.result(timeout=1)["saved"] is None
    assert list(tmp_path.iterdir()) == [] and session.saved == [] and backend.ticks == 0
    assert session.status()["notice"]["text"].startswith("Reset:")


@pytest.mark.parametrize(
    ("controller", "units"),
    [("pd-ff", ["N m/rad", "N m s/rad"]), ("computed-torque", ["1/s^2", "1/s"])],
)
def test_the_state_gives_the_controllers_own_gain_units(
    tmp_path: Path, controller: str, units: list[str]
) -> None:
    # computed torque's K_p, K_d multiply the inertia: accelerations per unit error
    backend, session = running_session(tmp_path)
    backend.controllers = ("pd-ff", "computed-torque")  # type: ignore[assignment]
    session.control("controller", controller)
    session.tick(1)
    assert session.state()["gain_units"] == units


def test_a_controller_not_registered_has_no_gain_units() -> None:
    assert gain_units("pd-ff-of-another-version") is None and gain_units(None) is None

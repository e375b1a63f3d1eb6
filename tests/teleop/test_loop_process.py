"""The paced loop in its own process: commands in through shared memory, the state and the
figures out, control actions over the pipe, a save from the child, and the child's end."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bimanual.errors import InputError
from bimanual.teleop.app import AppConfig, TeleopApp
from bimanual.teleop.loop_process import LoopProcess, RealtimeOptions
from bimanual.teleop.messages import DeviceCommand
from bimanual.teleop.pacing import SampleBuffer
from bimanual.teleop.safety import SafetyConfig
from bimanual.teleop.shared_state import MAILBOX_BYTES, SharedState

from .conftest import NETWORK_TIMEOUT_S, make_app
from .fakes import FakeBackend
from .test_network import run_client, write_trace

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def process_app(tmp_path: Path):  # type: ignore[no-untyped-def]
    app = make_app(tmp_path, device="network", loop="process", timeout_s=NETWORK_TIMEOUT_S)
    app.start()
    app.session.control("start").result(timeout=5)
    yield app
    app.stop()


def test_the_network_device_drives_the_leader_in_the_loop_process(
    process_app: TeleopApp, tmp_path: Path
) -> None:
    assert isinstance(process_app.loop, LoopProcess)
    table = write_trace(tmp_path / "trace.csv", 1.0, seed=21)
    summary = run_client(process_app, tmp_path / "trace.csv", "--malformed-every", "13")
    sent = summary["sent"]
    # Drops are counted where the datagrams arrive, in this process.
    assert process_app.session.drops.as_dict() == {"malformed": sent["malformed"]} != {}
    assert summary["replies"] == sent["device"]  # every good datagram got its force
    state = process_app.session.state()
    # The child stepped ~1 s of simulated time from the shared slot's commands...
    assert state["t"] > 0.9 and state["running"]
    # ...the last of them applied (the fake's leader is home + 2 x device position)...
    good = [k for k in range(1, len(table) + 1) if k % 13]
    assert process_app.session.applied_seq == good[-1]
    fake = FakeBackend()
    expected = fake.home_left + fake.scale * table[good[-1] - 1, 1:]
    assert np.allclose(state["hand_left"], expected, atol=1e-9)
    # ...and its figures are read here from the shared rings.
    latency = process_app.session.latency_stats()["send_to_command_ms"]
    assert latency["count"] > 100 and latency["median"] < 50.0
    assert process_app.loop.stats()["ticks"] > 900
    assert process_app.loop.schedule  # how the child is scheduled, reported


def test_control_actions_round_trip_and_their_errors_come_back(process_app: TeleopApp) -> None:
    session = process_app.session
    assert session.control("controller", "fuzzy-pd-ff").result(timeout=5) == "fuzzy-pd-ff"
    deadline = time.monotonic() + 5
    while session.state()["controller"] != "fuzzy-pd-ff" and time.monotonic() < deadline:
        time.sleep(0.01)
    assert session.state()["controller"] == "fuzzy-pd-ff"
    with pytest.raises(InputError, match="unknown controller 'nope'"):
        session.control("controller", "nope").result(timeout=5)
    with pytest.raises(InputError, match="unknown control action"):
        session.control("explode")
    assert session.control("pause").result(timeout=5) is False


def test_a_recording_is_saved_by_the_child_with_this_process_figures(tmp_path: Path) -> None:
    app = make_app(tmp_path, device="network", loop="process", timeout_s=NETWORK_TIMEOUT_S)
    app.start()
    try:
        app.session.control("record_start").result(timeout=5)
        app.session.control("start").result(timeout=5)
        app.session.page_stats = {"draw_hz": 30.0}
        write_trace(tmp_path / "trace.csv", 0.3, seed=22)
        run_client(app, tmp_path / "trace.csv", "--malformed-every", "50")
        app.stop_loop()  # the loop ends, the child still answers
        assert app.session.recording
        saved = Path(app.session.save())
    finally:
        app.stop()
    meta = json.loads((saved / "teleop.json").read_text())
    assert meta["page"] == {"draw_hz": 30.0}
    assert meta["status"]["drops"]["malformed"] > 0
    assert meta["ticks_recorded"] > 200 and meta["pacing"]["ticks"] > 200
    assert json.loads((saved / "summary.json").read_text())["outcome"] == "completed"


class _Failing(FakeBackend):
    def step(self, device_position: np.ndarray, n_ticks: int = 1) -> None:
        raise ValueError("the plant broke")


def test_a_failure_in_the_child_ends_the_session_with_its_reason(tmp_path: Path) -> None:
    config = AppConfig(device="network", port=0, loop="process")
    app = TeleopApp(_Failing(), config, SafetyConfig())
    app.start(duration_s=10.0)
    try:
        app.session.control("start").result(timeout=5)
        app.session.submit(DeviceCommand(1, (0.0, 0.0, 0.0), time.monotonic_ns()))
        started = time.monotonic()
        app.wait()
        assert time.monotonic() - started < 5.0  # ended by the failure, not the duration
    finally:
        app.stop()
    assert app.failure == "RuntimeError: ValueError: the plant broke"


def test_a_refused_priority_stops_the_start_and_auto_falls_back(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(*args: object) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)  # the fork inherits it
    strict = TeleopApp(
        FakeBackend(),
        AppConfig(port=0, loop="process", realtime=RealtimeOptions(priority=80)),
        SafetyConfig(),
    )
    with pytest.raises(InputError, match=r"cannot schedule the loop process \(Operation not"):
        strict.start()
    auto = TeleopApp(FakeBackend(), AppConfig(port=0, loop="process"), SafetyConfig())
    auto.start(duration_s=0.2)
    try:
        auto.wait()
    finally:
        auto.stop()
    assert isinstance(auto.loop, LoopProcess)
    assert auto.loop.schedule == "normal scheduler (SCHED_FIFO refused: Operation not permitted)"
    with pytest.raises(InputError, match=r"real-time priority must be in 0\.\.99"):
        RealtimeOptions(priority=120)
    with pytest.raises(InputError, match="cpu 4096 is not one"):
        RealtimeOptions(cpu=4096)


PARENT = """
import sys, time
sys.path.insert(0, {root!r})
from bimanual.teleop.app import AppConfig, TeleopApp
from bimanual.teleop.safety import SafetyConfig
from tests.teleop.fakes import FakeBackend
app = TeleopApp(FakeBackend(), AppConfig(port=0, loop="process"), SafetyConfig())
app.start()
print(app.loop._process.pid, flush=True)
time.sleep(60)
"""


def test_the_loop_process_dies_with_its_parent(tmp_path: Path) -> None:
    parent = subprocess.Popen(
        [sys.executable, "-c", PARENT.format(root=str(ROOT))], stdout=subprocess.PIPE, text=True
    )
    assert parent.stdout is not None
    child = int(parent.stdout.readline())
    os.kill(child, 0)  # alive
    parent.kill()  # SIGKILL: no clean-up code of the parent runs
    parent.wait()
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    pytest.fail(f"the loop process {child} outlived its parent")


def test_the_shared_slot_mailbox_and_rings_carry_what_was_written() -> None:
    shared = SharedState(max_samples=8)
    assert shared.new_command() is None and shared.state() == {}
    shared.put_command(DeviceCommand(7, (0.1, -0.2, 0.3), 123, None))
    assert shared.new_command() == DeviceCommand(7, (0.1, -0.2, 0.3), 123, None)
    assert shared.new_command() is None  # read once
    shared.put_command(DeviceCommand(8, (0.0, 0.0, 1e-3), 5, 4))
    assert shared.new_command() == DeviceCommand(8, (0.0, 0.0, 1e-3), 5, 4)
    shared.publish({"t": 1.5, "arms": [[1, 2], [3]]})
    assert shared.state() == {"t": 1.5, "arms": [[1, 2], [3]]}
    with pytest.raises(ValueError, match="published state of"):
        shared.publish({"x": "y" * MAILBOX_BYTES})
    # The shared ring keeps the same samples, in the same order, as the in-process buffer.
    ring, plain = shared.rings["lateness"], SampleBuffer(capacity=8, max_samples=8)
    for v in np.random.default_rng(3).normal(size=13):
        ring.append(float(v))
        plain.append(float(v))
    for last in (None, 1, 5, 8, 20):
        assert np.array_equal(ring.values(last), plain.values(last))
    assert ring.total == 13 and len(ring) == 8


def test_a_killed_loop_process_ends_the_session_with_a_reason(tmp_path: Path) -> None:
    app = make_app(tmp_path, device="network", loop="process")
    app.start(duration_s=30.0)
    try:
        assert isinstance(app.loop, LoopProcess) and app.loop._process is not None
        pid = app.loop._process.pid
        assert pid is not None
        os.kill(pid, 9)
        started = time.monotonic()
        app.wait()
        assert time.monotonic() - started < 5.0
    finally:
        app.stop()
    assert app.failure is not None and "the loop process ended unexpectedly" in app.failure
    with pytest.raises(InputError, match="the loop process"):
        app.session.control("start").result(timeout=5)


def test_the_loop_process_maps_the_shared_pages_at_start(tmp_path: Path) -> None:
    # A fork does not copy a shared mapping's page table: unless the child maps the pages at
    # start, its resident memory grows by the rings' size while they fill (the soak saw it).
    app = make_app(tmp_path, device="network", loop="process")
    app.start()
    try:
        assert isinstance(app.loop, LoopProcess) and app.loop._process is not None
        rollup = Path(f"/proc/{app.loop._process.pid}/smaps_rollup").read_text()
    finally:
        app.stop()
    shmem_kb = int(next(x for x in rollup.splitlines() if x.startswith("Pss_Shmem:")).split()[1])
    rings_kb = 3 * 8 * 2**20 / 1024  # three rings of 2^20 float64
    assert shmem_kb > 0.45 * rings_kb  # Pss halves a page mapped by both processes

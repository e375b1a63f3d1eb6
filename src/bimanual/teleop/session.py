"""The teleoperation session: the one owner of the backend, stepped by the paced loop's thread.

Devices (browser, gamepad, network) only :meth:`TeleopSession.submit` commands; the page only
asks for :meth:`TeleopSession.control` actions, which are queued and carried out by the loop
thread at the start of the next tick. So the backend is touched by one thread only, and the
compiled tick never has to release the GIL for the server to stay correct.

One tick, with ``n`` the number of periods due (see :mod:`bimanual.teleop.pacing`):

1. carry out the queued control actions;
2. if the session runs and a command has arrived since the reset, check its age: fresh, the
   device's stream played one period a tick (:class:`~bimanual.teleop.safety.StreamPlayout`:
   a burst spread over the periods it covers), rate-limited, drives the leader (``step``,
   over the channel if any); stale, the leader holds (``hold``) and
   the first stale tick of an episode flags ``input_lost``;
3. append the commanded device position to the trace (the replay file);
4. every ``publish_every`` ticks, publish a snapshot for the viewer and the devices.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from bimanual.errors import InputError
from bimanual.rundir import RunDir
from bimanual.teleop.backend import LiveBackend
from bimanual.teleop.channel import LiveChannel
from bimanual.teleop.messages import DeviceCommand
from bimanual.teleop.pacing import SampleBuffer
from bimanual.teleop.safety import (
    DropCounter,
    RateLimiter,
    SafetyConfig,
    StreamPlayout,
    Vec3,
    Watchdog,
)
from bimanual.teleop.trace import DeviceTrace


def is_late(last_seq: int | None, seq: int) -> bool:
    """A command not newer than the last accepted one (``last_seq``) is late; ``seq`` 0 never
    is: a device that restarts counts from 0 again."""
    return last_seq is not None and seq != 0 and seq <= last_seq


def latency_summary(
    recv: SampleBuffer, send: SampleBuffer, last: int | None = None
) -> dict[str, Any]:
    """Receipt-to-command and send-to-command latency summaries [ms]."""
    return {
        "receive_to_command_ms": recv.summary(1e3, last),
        "send_to_command_ms": send.summary(1e3, last),
    }


def gain_units(controller: str | None) -> list[str] | None:
    """The units of ``controller``'s gains ``[K_p, K_d]`` as the page labels its plots
    (:attr:`~bimanual.control.registry.ControllerSpec.gain_units`: torque per unit error,
    or acceleration per unit error for computed torque); None for a name not registered
    (a run of another version), whose gains the page then shows without a unit."""
    from bimanual.control import controller_names, get_controller

    if controller is None or controller not in controller_names():
        return None
    return list(get_controller(controller).gain_units)


ACTIONS = ("start", "pause", "reset", "controller", "record_start", "record_stop")
TERMINAL = ("ball_dropped", "ball_damaged", "diverged")
"""Outcomes after which the session pauses until a reset (``input_lost`` is recoverable)."""


@dataclass
class RecordingDir(RunDir):
    """A recording's run directory: the backend's ``summary.json`` gets :attr:`adds` (the
    recording's controllers and their spans) after its ``controller``, as it is written."""

    adds: dict[str, Any] = field(default_factory=dict)

    def write_text(self, name: str, text: str) -> Path:
        """Write text file ``name``; the summary with :attr:`adds` merged in."""
        if name == "summary.json" and self.adds:
            summary: dict[str, Any] = {}
            for key, value in json.loads(text).items():
                summary[key] = value
                if key == "controller":
                    summary.update(self.adds)
            text = json.dumps({**summary, **self.adds}, indent=2) + "\n"
        return super().write_text(name, text)


class SessionPort(Protocol):
    """What the server, the devices and the app use of a session: a :class:`TeleopSession`
    stepped in this process, or a :class:`~bimanual.teleop.loop_process.LoopProcess`
    standing for one stepped in a process of its own."""

    safety: SafetyConfig
    drops: DropCounter
    page_stats: dict[str, Any]

    def submit(self, command: DeviceCommand) -> bool:
        """Offer a validated device command; False if it was dropped."""

    def control(self, action: str, arg: Any = None) -> Future[Any]:
        """Queue a control action; the future resolves when it is done."""

    def state(self) -> dict[str, Any]:
        """The latest published state with the session's status."""

    @property
    def applied_seq(self) -> int:
        """Sequence number of the command the leader last applied."""

    @property
    def running(self) -> bool:
        """The session advances when commands arrive."""

    @property
    def recording(self) -> bool:
        """The session keeps every tick for a save."""

    def save(self) -> str:
        """Write the recording; return its run directory."""

    def latency_stats(self, last: int | None = None) -> dict[str, Any]:
        """Command latency summaries [ms]."""


class TeleopSession:
    """Glue between live commands, the safety filter, the backend and the recorder.

    Parameters
    ----------
    backend : LiveBackend
        The simulation.
    safety : SafetyConfig
        Limits on live commands.
    publish_every : int
        Publish a snapshot every this many control periods.
    out_dir : Path or None
        Where recordings go (one run directory per recording).
    home : tuple of float
        Device position [m] the rate limiter starts from after a reset.
    channel : LiveChannel or None
        The channel model between device and simulation (``teleop --channel``): the
        device's positions reach the leader through its ``up`` link, the published
        rendered force the device through its ``down`` link. None: no channel.
    """

    def __init__(
        self,
        backend: LiveBackend,
        safety: SafetyConfig,
        *,
        publish_every: int = 16,
        out_dir: Path | None = None,
        home: Vec3 = (0.0, 0.0, 0.0),
        channel: LiveChannel | None = None,
    ) -> None:
        self.backend = backend
        self.channel = channel
        self.safety = safety
        self.publish_every = max(1, publish_every)
        self.out_dir = out_dir
        self.home = home
        self.drops = DropCounter()
        self.latency_recv = SampleBuffer()
        self.latency_send = SampleBuffer()
        self.trace = DeviceTrace(backend.dt)
        self.watchdog = Watchdog(safety.timeout_s)
        self.limiter = RateLimiter(safety.max_speed_m_s, backend.dt)
        self.limiter.reset(home)
        #: The device's stream one period a tick (a sender's burst spread, not jumped).
        self.playout = StreamPlayout(safety.catch_up, safety.timeout_s / backend.dt)
        self.running = False
        self.recording = False
        self.saved: list[str] = []
        #: Resets so far (the page re-centres its pad when this changes).
        self.resets = 0
        #: The session's last word to every page: ``{"id": n, "text": ...}`` (what a Reset,
        #: a Record or a save did), so that no action changes the session silently.
        self.notice: dict[str, Any] = {"id": 0, "text": ""}
        #: The controllers of the recording: ``(name, start_s)`` in the order they ran.
        self._spans: list[tuple[str, float]] = []
        self.page_stats: dict[str, Any] = {}
        #: Drops counted by another process (the server's, when this session runs in the
        #: loop process): a save writes them with this session's own.
        self.remote_drops: dict[str, int] = {}
        self._actions: queue.SimpleQueue[tuple[str, Any, Future[Any]]] = queue.SimpleQueue()
        self._latest: DeviceCommand | None = None
        self._slot_lock = threading.Lock()
        self._applied_seq = -1
        self._flagged_episodes = 0
        self._since_publish = 0
        self.timing: Callable[[], dict[str, Any]] = dict
        #: Called with :meth:`state` at each publish (the loop process's shared mailbox).
        self.published: Callable[[dict[str, Any]], None] | None = None
        self._snapshot: dict[str, Any] = backend.snapshot()

    # --- any thread -------------------------------------------------------------------------

    def submit(self, command: DeviceCommand) -> bool:
        """Offer a validated command; an older ``seq`` than the latest is dropped (``late``).

        ``seq`` 0 is always accepted: a device that restarts counts from 0 again.
        """
        with self._slot_lock:
            if is_late(None if self._latest is None else self._latest.seq, command.seq):
                self.drops.add("late")
                return False
            self._latest = command
        return True

    def control(self, action: str, arg: Any = None) -> Future[Any]:
        """Queue a control action for the loop thread; the future resolves when it is done."""
        if action not in ACTIONS:
            raise InputError(f"unknown control action {action!r}; known: {', '.join(ACTIONS)}")
        done: Future[Any] = Future()
        self._actions.put((action, arg, done))
        return done

    def state(self) -> dict[str, Any]:
        """The latest published snapshot, merged with the session's own status."""
        return {**self._snapshot, **self.status()}

    @property
    def applied_seq(self) -> int:
        """Sequence number of the command the leader last applied (-1 before any)."""
        return self._applied_seq

    def status(self) -> dict[str, Any]:
        """Running, recording, input-lost flags and the drop counts."""
        return {
            "running": self.running,
            "recording": self.recording,
            "input_lost": self.watchdog.lost,
            "waiting_for_device": self._latest is None,
            "controllers": list(self.backend.controllers),
            "gain_units": gain_units(self.backend.controller),
            "drops": self.drops.as_dict(),
            "rate_limited_ticks": self.limiter.limited_ticks,
            "input_lost_episodes": self.watchdog.episodes,
            # the newest recording and a count, not the list: the state goes into a 64 kB
            # mailbox and to every page at 60 Hz, and must not grow with the session
            "last_saved": self.saved[-1] if self.saved else None,
            "saved_count": len(self.saved),
            "recorded_ticks": len(self.trace) if self.recording else 0,
            "resets": self.resets,
            "control_period_s": self.backend.dt,
            "notice": self.notice,
            "device_command": list(self.limiter.output or self.home),
            "workspace_half_m": self.safety.workspace_half_m,
            "timeout_s": self.safety.timeout_s,
        }

    def latency_stats(self, last: int | None = None) -> dict[str, Any]:
        """Latency [ms] from receipt (and from the sender's stamp) to the leader's command
        (over the newest ``last`` commands if given)."""
        return latency_summary(self.latency_recv, self.latency_send, last)

    # --- loop thread ------------------------------------------------------------------------

    def tick(self, n_ticks: int) -> None:
        """Advance the session by ``n_ticks`` control periods (called by the paced loop)."""
        self.run_actions()
        if self.running:
            self._advance(n_ticks)
        self._since_publish += n_ticks
        if self._since_publish >= self.publish_every:
            self.publish()

    def publish(self) -> None:
        """Take a snapshot for the viewer; pause when the task has ended badly."""
        self._since_publish = 0
        snap = self.backend.snapshot()
        if self.channel is not None:  # the force reaches the device over the channel
            down = self.channel.down
            down.send(self.channel.tick, snap.get("rendered_force_device_n"))
            held = down.receive(self.channel.tick)
            snap["rendered_force_device_n"] = [0.0, 0.0, 0.0] if held is None else held
        self._snapshot = snap
        if self.running and snap.get("outcome") in TERMINAL:
            self.running = False
        if self.published is not None:
            self.published(self.state())

    def _advance(self, n_ticks: int) -> None:
        with self._slot_lock:
            command = self._latest
        if command is None:
            return  # no device yet: simulated time waits for the operator
        now = time.monotonic_ns()
        fresh = self.watchdog.check((now - command.recv_ns) * 1e-9)
        if fresh:
            before = self.limiter.output or self.home
            played = self.playout.update(command.seq, command.position, n_ticks)
            position = self.limiter.update(played, n_ticks)
            received = self._over_channel(before, position, n_ticks)
            if received is None:  # nothing arrived over the channel yet
                self.backend.hold(n_ticks)
            else:
                self.backend.step(np.asarray(received), n_ticks)
            if command.seq != self._applied_seq and self.playout.caught_up:
                self._note_latency(command, time.monotonic_ns())
        else:
            if self.watchdog.episodes != self._flagged_episodes:
                self.backend.flag_input_lost()  # once per lost episode, at its first tick
                self._flagged_episodes = self.watchdog.episodes
            self.backend.hold(n_ticks)
            position = self.limiter.output or self.home
            if self.channel is not None:
                self.channel.tick += n_ticks
        if self.recording:  # unrecorded ticks leave no trace: memory stays flat
            self.trace.extend(position, n_ticks)

    def _over_channel(self, before: Vec3, position: Vec3, n_ticks: int) -> Any:
        """The device's position as the simulation receives it for the ticks from now: one
        packet a period over the channel's ``up`` link, the newest arrived by the last of
        the ``n_ticks`` (None before any; a packet ``D`` ticks late moves the leader ``D``
        ticks after it was sent); without a channel, the position itself.

        Periods caught up after a stall send the move from ``before`` to ``position``
        spread evenly over them, one packet each, as the device made it,

        .. math:: p_{T+j} = p_b + \\frac{j + 1}{n} (p - p_b), \\quad j = 0, \\dots, n - 1,

        and the backend spreads what arrived the same way: one packet for the ``n`` periods
        arrived, ``D`` ticks on, as a jump of ``n`` periods' move in one tick (about 1 mm
        for the leader's target), and the ball fell within a second of a loaded session.
        """
        channel = self.channel
        if channel is None:
            return position
        start, end = np.asarray(before, dtype=float), np.asarray(position, dtype=float)
        for j in range(1, n_ticks):
            channel.up.send(channel.tick, tuple(start + (j / n_ticks) * (end - start)))
            channel.tick += 1
        channel.up.send(channel.tick, position)  # the last exactly, whatever the rounding
        received = channel.up.receive(channel.tick)
        channel.tick += 1
        return received

    def _note_latency(self, command: DeviceCommand, applied_ns: int) -> None:
        self._applied_seq = command.seq
        self.latency_recv.append((applied_ns - command.recv_ns) * 1e-9)
        if command.send_ns is not None:
            self.latency_send.append((applied_ns - command.send_ns) * 1e-9)

    def run_actions(self) -> None:
        """Carry out the queued control actions (the loop thread's, or after the loop)."""
        while True:
            try:
                action, arg, done = self._actions.get_nowait()
            except queue.Empty:
                return
            try:
                done.set_result(self._handlers()[action](arg))
            except Exception as exc:  # reported to the caller, never kills the loop
                done.set_exception(exc)

    def _handlers(self) -> dict[str, Callable[[Any], Any]]:
        return {
            "start": lambda _: self._set_running(True),
            "pause": lambda _: self._set_running(False),
            "reset": lambda _: self.reset(),
            "controller": self._set_controller,
            "record_start": lambda _: self._record_start(),
            "record_stop": lambda _: self._record_stop(),
        }

    def _set_running(self, running: bool) -> bool:
        self.running = running
        return running

    def _set_controller(self, name: Any) -> str:
        """Switch the follower's controller. During a recording the recording goes on: the
        arms' state carries over, so nothing is lost, and its summary names each controller
        with its time span (:meth:`controller_spans`)."""
        if name not in self.backend.controllers:
            raise InputError(f"unknown controller {name!r}")
        before = self.backend.controller
        self.backend.set_controller(name)
        self.publish()
        if self.recording and name != before:
            t = len(self.trace) * self.backend.dt
            self._spans.append((str(name), t))
            self._tell(
                f"controller {name} from t = {t:.3f} s: the recording goes on, its summary "
                f"names {before} and {name} with their time spans"
            )
        return str(name)

    def _tell(self, text: str) -> None:
        """Set the notice every page shows (a new ``id`` each time)."""
        self.notice = {"id": int(self.notice["id"]) + 1, "text": text}

    def controller_spans(self) -> list[dict[str, Any]]:
        """The recording's controllers in the order they ran, each with its span [s] from
        the recording's start: ``[{"name", "from_s", "to_s"}, ...]``."""
        end = len(self.trace) * self.backend.dt
        ends = [t for _, t in self._spans[1:]] + [end]
        return [
            {"name": name, "from_s": t0, "to_s": t1}
            for (name, t0), t1 in zip(self._spans, ends, strict=True)
        ]

    def reset(self) -> dict[str, Any]:
        """Back to the scenario's initial state; the trace and the device slot start over.

        A recording in progress is ended first: saved if it holds a tick (a reset never
        drops what was recorded), ended unsaved if it holds none (no empty run). The device
        starts again from ``home`` and ``resets`` counts one more (the page re-centres its
        pad on it). Returns ``{"saved": run directory or None, "notice": what was done}``.
        """
        saved = self._end_recording()
        self._reset_state()
        text = "Reset: back to the start, the device re-centred"
        if saved is not None:
            text += f"; the recording was saved first: {saved}"
        self._tell(text)
        self.publish()
        return {"saved": saved, "notice": text}

    def _end_recording(self) -> str | None:
        """Save a recording in progress; None if there is none or it holds no tick (then it
        ends unsaved)."""
        if not self.recording:
            return None
        if len(self.trace) == 0:
            self.recording = self.backend.recording = False
            return None
        return self.save()

    def _reset_state(self) -> None:
        self.backend.reset()
        self.trace.clear()
        self.limiter.reset(self.home)
        self.playout.reset()
        self.watchdog.reset()
        if self.channel is not None:
            self.channel.reset()
        with self._slot_lock:
            self._latest = None
        self._applied_seq = -1
        self.resets += 1

    def _record_start(self) -> dict[str, Any]:
        """Reset and record from the scenario's initial state, so that replaying the
        recording offline reproduces the session from its first tick; say so."""
        if self.recording:
            raise InputError("already recording (Stop recording first)")
        self._reset_state()
        self.recording = True
        self.backend.recording = True  # the backend keeps every tick until the save
        self._spans = [(self.backend.controller, 0.0)]
        text = "Record: the session was reset to the start, the device re-centred; "
        text += (
            "recording from t = 0"
            if self.running
            else "paused: nothing is recorded until Start (a recording of no tick is not saved)"
        )
        self._tell(text)
        self.publish()
        return {"saved": None, "notice": text}

    def _record_stop(self) -> str:
        try:
            run_dir = self.save()
        except InputError as exc:
            self._tell(f"Stop recording: {exc}")
            raise
        return run_dir

    def save(self) -> str:
        """Write the run directory, the device trace and ``teleop.json``; return the path.

        The trace and ``teleop.json`` first, then the backend's recording with its summary
        last, each file renamed into place when whole (:class:`~bimanual.rundir.RunDir`).

        Raises
        ------
        InputError
            When nothing is being recorded (a ``record_stop`` without a ``record_start``
            used to save an empty run marked ``completed`` each time), when the recording
            holds no tick (it ends, unsaved), or without ``out_dir``.
        """
        if not self.recording:
            raise InputError("not recording: nothing to save (start a recording first)")
        if len(self.trace) == 0:  # recording, but no tick ran (no device, or not started)
            self.recording = self.backend.recording = False
            raise InputError("the recording holds no tick: nothing saved")
        if self.out_dir is None:
            raise InputError("no output directory: start teleop with --out DIR to record")
        stamp = time.strftime("%Y%m%d-%H%M%S")
        run = RecordingDir.open(self.out_dir / f"teleop-{stamp}-{len(self.saved):03d}")
        assert isinstance(run, RecordingDir)
        run.adds = {"controllers": self.controller_spans()}
        run.write("operator.csv", self.trace.write_csv)
        meta = {
            "run_id": run.run_id,
            "safety": asdict(self.safety),
            "control_period_s": self.backend.dt,
            "ticks_recorded": len(self.trace),
            "controllers": run.adds["controllers"],
            "status": {**self.status(), "drops": self.drops.plus(self.remote_drops)},
            "latency": self.latency_stats(),
            "page": self.page_stats,
            "pacing": self.timing(),
        }
        run.write_text("teleop.json", json.dumps(meta, indent=2))
        run_dir = self.backend.save(run)
        self.recording = False
        self.backend.recording = False
        self.saved.append(str(run_dir))
        return str(run_dir)
